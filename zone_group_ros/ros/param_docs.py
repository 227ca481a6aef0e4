"""Render docs/parameters.md from the nodes' own parameter specs, so the documentation cannot drift.

``python -m zone_group_ros.ros.param_docs > docs/parameters.md``; ``test/ros/test_param_docs.py`` fails when the file is
out of date.
"""

from __future__ import annotations

from typing import Any

from zone_group_ros.settings.spec import ParamSpec, ParamTable


def tables() -> list[tuple[str, str, ParamTable]]:
    """(heading, what the node does, every parameter it declares) for each node, as documented."""
    from zone_group_ros.geometry.parameters import GROUND_PARAMETERS
    from zone_group_ros.ros import detector_node, fusion_node, grouping_node, markers_node, tracker_node
    from zone_group_ros.ros.tools import bag_player_node, recorder

    return [
        ('detector_node', 'images in, `pedestrians` (zone_group_msgs/PedestrianArray) out on every keyframe, '
         '`/diagnostics`', detector_node.PARAMETERS),
        ('grouping_node', '`pedestrians` in, `keyframe_groups` (zone_group_msgs/GroupArray) out, one for one, '
         '`/diagnostics`', grouping_node.PARAMETERS + GROUND_PARAMETERS),
        ('tracker_node', 'images and `keyframe_groups` in, `pedestrian_groups` (GroupArray) out for every image, '
         'optional `pedestrian_groups/debug_image`', tracker_node.PARAMETERS + GROUND_PARAMETERS),
        ('markers_node', '`pedestrian_groups` in, RViz markers and Foxglove image overlays out',
         markers_node.PARAMETERS),
        ('fusion_node', '`<camera>/pedestrian_groups` of N pipelines and `/tf`, `/tf_static` in, '
         '`/pedestrian_groups_fused` (GroupArray in the vehicle frame) and its markers out, one per time step',
         fusion_node.PARAMETERS),
        ('bag_player (`bag_player_node`, `zone-group play`)', 'a bag\'s serialized messages out at recorded timing',
         bag_player_node.PARAMETERS),
        ('bag_recorder (`zone-group record`)', 'subscribed topics to an MCAP bag', recorder.PARAMETERS),
    ]


def _value(v: Any) -> str:
    if isinstance(v, tuple):
        v = list(v)
    if isinstance(v, str):
        return f"`'{v}'`" if v else "`''`"
    return f'`{v!r}`'.replace('|', '\\|')


def _range(spec: ParamSpec) -> str:
    text = spec.interval()
    if not text:
        return 'unbounded' if spec.kind in ('int', 'double') else ''
    if spec.is_array:
        text = f'each {text}'
    if spec.length is not None:
        text += f', {spec.length} elements'
    return text.replace('|', '/')


def render() -> str:
    """The Markdown page."""
    out = ['# Node parameters', '',
           'Generated from the nodes\' parameter specs by `python -m zone_group_ros.ros.param_docs`; do not edit by '
           'hand. Each component declares its parameters once, beside its code (`zone_group_ros/settings/spec.py` says '
           'how); a node\'s table is the component tables it uses plus its own topics, QoS and periods.',
           'Set them with `--ros-args -p name:=value` or a parameter file in the `/**/node_name: ros__parameters:` '
           'form (see `config/`; `/**/node_name:` serves the node in any namespace, `/cam1/node_name:` one of them, '
           '`/**:` every node). Invalid values are refused with a reason, at start-up and at run time; '
           'parameters marked read-only ("read at start-up") cannot be changed while the node runs.', '',
           'Ranges: `[a, b]` includes both ends, `(a, b]` excludes a; a client sees them through '
           '`describe_parameters` as `floating_point_range` / `integer_range` (closed; the node refuses an '
           'excluded end itself) and as `additional_constraints` text. A parameter whose default is a double '
           '(`1.0`) also takes an integer (`eps_ratio: 2`, `-p rate:=2`): the nodes declare their doubles with '
           'dynamic typing and convert. Every double must be finite: NaN and inf are refused by name. A bad '
           '`--params-file` (missing, not UTF-8, YAML syntax, not in the `/node: ros__parameters:` form, no '
           'section for the node, a parameter the node does not have in its own section) or a value of the wrong '
           'type or out of range ends the node at start-up with one `<node>: error: ...` line and exit status 1.',
           '',
           'Names: every topic default is relative (`pedestrians`, `camera/image_raw`, ...), so that `-r '
           '__ns:=/cam1` (or `zone-group launch --namespace cam1`, or `namespace:=cam1` of the launch file) puts a '
           'whole pipeline under `/cam1`, and `-r pedestrians:=/my_detector/persons` remaps as usual. `/diagnostics` '
           'stays global; its status names carry the node\'s full name (`/cam1/tracker_node: tracking`).', '',
           'QoS: every pipeline publisher and subscription (the camera, `pedestrians`, `keyframe_groups`, '
           '`pedestrian_groups`, the markers) takes ROS\'s QoS override parameters (rclpy `QoSOverridingOptions`, '
           'read at start-up, not listed below): `qos_overrides.<topic>.<publisher|subscription>.<policy>` with '
           'policy `history` (keep_last / keep_all), `depth` or `reliability` (reliable / best_effort), the topic '
           'being the full name, e.g. `-p qos_overrides./pedestrian_groups.publisher.reliability:=best_effort` or, '
           'in a parameter file, `qos_overrides: {/cam1/pedestrians: {subscription: {depth: 50}}}`.',
           '']
    for node, what, table in tables():
        out += [f'## {node}', '', what + '.', '',
                '| parameter | type | default | range | read-only | meaning |', '|---|---|---|---|---|---|']
        out += [f'| `{s.name}` | {s.kind} | {_value(s.default)} | {_range(s)} | {"yes" if s.read_only else ""} | '
                f'{s.description.replace("|", "/")} |' for s in table.values()]
        out.append('')
    return '\n'.join(out)


if __name__ == '__main__':
    print(render(), end='')
