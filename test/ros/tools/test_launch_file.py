"""launch/pipeline.launch.py on a ROS install with launch_ros (skipped here, where launch is not available)."""

from __future__ import annotations

import importlib.util

import pytest
from conftest import REPO


def test_launch_file_describes_the_four_nodes() -> None:
    if importlib.util.find_spec('launch_ros') is None:
        pytest.skip('launch_ros is not installed (no ROS 2 launch wheels on PyPI); runs on a full ROS install')
    spec = importlib.util.spec_from_file_location('pipeline_launch', REPO / 'launch' / 'pipeline.launch.py')
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    from launch_ros.actions import Node

    names = sorted(e.node_executable for e in description.entities if isinstance(e, Node))
    assert names == ['detector_node', 'grouping_node', 'markers_node', 'tracker_node']
    assert 'namespace' in [e.name for e in description.entities if hasattr(e, 'default_value')]


def test_launch_file_is_valid_python() -> None:
    source = (REPO / 'launch' / 'pipeline.launch.py').read_text()
    compile(source, 'pipeline.launch.py', 'exec')
    assert 'generate_launch_description' in source
    assert "DeclareLaunchArgument('namespace'" in source and 'namespace=namespace' in source  # one per camera
