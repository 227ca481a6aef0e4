"""Render docs/parameters.md from the nodes' own parameter tables, so the documentation cannot drift.

``python -m zone_group_ros.ros.param_docs > docs/parameters.md``; ``test/test_param_docs.py`` fails when the file is
out of date.
"""

from __future__ import annotations

from typing import Any


def _tables() -> list[tuple[str, str, list[tuple[str, Any, str]]]]:
    from zone_group_ros.grouping.groups import GroupingParams
    from zone_group_ros.ros import detector_node, grouping_node, tracker_node
    from zone_group_ros.ros import ground as ground_ros
    from zone_group_ros.ros.tools import bag_player_node, recorder

    grouping = [(n, v, grouping_node.GROUPING_DESCRIPTIONS[n]) for n, v in GroupingParams().to_dict().items()]
    grouping += [(n, v, d) for n, (v, d) in grouping_node.NODE_PARAMETERS.items()]
    ground = [(n, v, d) for n, (v, d) in ground_ros.PARAMETERS.items()]
    grouping += ground
    player = [(n, v, d) for n, (v, d) in bag_player_node.PARAMETERS.items()]
    player += [('topics', [], bag_player_node.TOPICS_DESCRIPTION),
               ('wait_topics', [], bag_player_node.WAIT_TOPICS_DESCRIPTION)]
    return [
        ('detector_node', 'images in, `/pedestrians` (zone_group_msgs/PedestrianArray) out on every keyframe, '
         '`/diagnostics`', [(n, v, d) for n, (v, d) in detector_node.PARAMETERS.items()]),
        ('grouping_node', '`/pedestrians` in, `/keyframe_groups` (zone_group_msgs/GroupArray) out, one for one, '
         '`/diagnostics`', grouping),
        ('tracker_node', 'images and `/keyframe_groups` in, `/pedestrian_groups` (GroupArray) out for every image, '
         'optional `/pedestrian_groups/debug_image`',
         [(n, v, d) for n, (v, d) in tracker_node.PARAMETERS.items()] + ground),
        ('bag_player (`bag_player_node`, `zone-group play`)', 'a bag\'s serialized messages out at recorded timing',
         player),
        ('bag_recorder (`zone-group record`)', 'subscribed topics to an MCAP bag',
         [(n, v, d) for n, (v, d) in recorder.PARAMETERS.items()]),
    ]


def _value(v: Any) -> str:
    if isinstance(v, str):
        return f"`'{v}'`" if v else "`''`"
    return f'`{v!r}`'.replace('|', '\\|')


def render() -> str:
    """The Markdown page."""
    out = ['# Node parameters', '',
           'Generated from the nodes\' parameter tables by `python -m zone_group_ros.ros.param_docs`; do not edit by hand.',
           'Set them with `--ros-args -p name:=value` or a parameter file in the `/node_name: ros__parameters:` '
           'form (see `config/`). Invalid values are refused with a reason, at start-up and at run time; '
           'parameters marked "read at start-up" cannot be changed while the node runs.', '',
           'A parameter whose default is a double (`1.0`) also takes an integer (`eps_ratio: 2`, `-p rate:=2`): '
           'the nodes declare their doubles with dynamic typing and convert. Every double must be finite: NaN '
           'and inf are refused by name. A bad `--params-file` (missing, not UTF-8, YAML syntax, not in the '
           '`/node: ros__parameters:` form, no section for the node, a parameter the node does not have in its '
           'own section) or a value of the wrong type ends the node at start-up with one '
           '`<node>: error: ...` line and exit status 1.', '']
    for node, what, rows in _tables():
        out += [f'## {node}', '', what + '.', '', '| parameter | default | meaning |', '|---|---|---|']
        out += [f'| `{n}` | {_value(v)} | {d.replace("|", "/")} |' for n, v, d in rows]
        out.append('')
    return '\n'.join(out)


if __name__ == '__main__':
    print(render(), end='')
