"""Every package outside ``ros/`` imports without rclpy or a ROS message package (the stages are ROS-free).

The CLI modules that start nodes (``demo``) import rclpy only inside ``run``; importing them is ROS-free too.
"""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import zone_group_ros

ROS_PACKAGES = ('rclpy', 'sensor_msgs', 'std_msgs', 'zone_group_msgs', 'builtin_interfaces', 'visualization_msgs',
                'diagnostic_msgs', 'lifecycle_msgs')


def non_ros_modules() -> list[str]:
    """Every module of the package except those under ``zone_group_ros.ros``."""
    return sorted(m.name for m in pkgutil.walk_packages(zone_group_ros.__path__, 'zone_group_ros.')
                  if not m.name.startswith('zone_group_ros.ros'))


def test_every_package_outside_ros_is_found() -> None:
    packages = {name.split('.')[1] for name in non_ros_modules()}
    assert {'grouping', 'detection', 'tracking', 'datasets', 'evaluation', 'bags', 'cli', 'bench'} <= packages


def test_modules_outside_ros_do_not_load_rclpy() -> None:
    modules = non_ros_modules()
    code = ('import importlib, sys\n'
            f'for m in {modules!r}: importlib.import_module(m)\n'
            f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {ROS_PACKAGES!r})\n"
            'print(bad)\n')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == '[]', f'ROS modules loaded outside zone_group_ros.ros: {result.stdout}'
    assert len(modules) > 40


def test_no_source_file_over_600_lines() -> None:
    from pathlib import Path
    too_long = {str(p): n for p in Path(zone_group_ros.__path__[0]).rglob('*.py')
                if (n := len(p.read_text().splitlines())) > 600}
    assert not too_long, too_long


def test_top_level_holds_only_the_shared_base() -> None:
    """Every module belongs in the package of its pipeline stage; only the shared base stays at the top."""
    top = sorted(m.name for m in pkgutil.iter_modules(zone_group_ros.__path__) if not m.ispkg)
    assert top == ['errors', 'types'], top
