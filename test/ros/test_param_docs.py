"""docs/parameters.md is what the nodes declare (regenerate: python -m zone_group_ros.ros.param_docs > docs/parameters.md)."""

from __future__ import annotations

from conftest import REPO

from zone_group_ros.ros.param_docs import render


def test_parameter_docs_are_up_to_date() -> None:
    assert (REPO / 'docs' / 'parameters.md').read_text() == render(), \
        'docs/parameters.md is stale: python -m zone_group_ros.ros.param_docs > docs/parameters.md'


def test_every_node_parameter_is_documented() -> None:
    text = render()
    from zone_group_ros.ros import detector_node, tracker_node

    for name in [*detector_node.PARAMETERS, *tracker_node.PARAMETERS]:
        assert f'| `{name}` |' in text
