"""zone_group_ros.settings.files: parameter files the demo and the benchmarks write (ROS-free)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from zone_group_ros.errors import ConfigError
from zone_group_ros.settings.files import parse_overrides, write_params


def test_overrides_read_values_as_yaml_and_group_them_by_node() -> None:
    got = parse_overrides(['tracker_node.max_latency=0.1', 'tracker_node.tracker=flow',
                           'grouping_node.temporal=true', 'detector_node.topic=a=b'])
    assert got == {'tracker_node': {'max_latency': 0.1, 'tracker': 'flow'},
                   'grouping_node': {'temporal': True}, 'detector_node': {'topic': 'a=b'}}


@pytest.mark.parametrize('item', ['tracker_node', 'max_latency=0.1', '.max_latency=0.1', 'tracker_node.=1',
                                  'tracker_node.max_latency', 'tracker_node.x=[1'])
def test_a_malformed_override_is_a_config_error_naming_it(item: str) -> None:
    with pytest.raises(ConfigError, match='--set'):
        parse_overrides([item])


@given(st.lists(st.text(max_size=30), max_size=4))
def test_any_text_parses_or_raises_config_error(items: list[str]) -> None:
    try:
        got = parse_overrides(items)
    except ConfigError:
        return
    assert all(isinstance(params, dict) for params in got.values())


def test_overrides_land_in_the_written_file(tmp_path: Path) -> None:
    base = tmp_path / 'base.yaml'
    base.write_text(yaml.safe_dump({'tracker_node': {'ros__parameters': {'max_latency': 0.5, 'tracker': 'kcf'}}}))
    out = write_params(base, tmp_path / 'out.yaml', parse_overrides(['tracker_node.max_latency=0.1']))
    assert yaml.safe_load(out.read_text())['tracker_node']['ros__parameters'] == {'max_latency': 0.1,
                                                                                   'tracker': 'kcf'}


def test_an_override_for_a_node_that_is_not_there_is_refused() -> None:
    nodes = ('detector_node', 'tracker_node')
    assert parse_overrides(['tracker_node.max_latency=0.1'], nodes) == {'tracker_node': {'max_latency': 0.1}}
    with pytest.raises(ConfigError, match=r"no node 'trackr_node' \(the nodes: detector_node, tracker_node\)"):
        parse_overrides(['trackr_node.max_latency=0.1'], nodes)
