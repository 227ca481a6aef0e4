"""The core, the evaluation and the bag modules import without rclpy or ROS message packages."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import zone_group_ros.core


def test_core_and_offline_modules_do_not_load_rclpy() -> None:
    modules = [f'zone_group_ros.core.{m.name}' for m in pkgutil.iter_modules(zone_group_ros.core.__path__)]
    modules += ['zone_group_ros.evaluation', 'zone_group_ros.report', 'zone_group_ros.bench_pipeline',
                'zone_group_ros.bench_grouping', 'zone_group_ros.bench_tracking', 'zone_group_ros.bags.convert',
                'zone_group_ros.bags.reader', 'zone_group_ros.bags.writer']
    code = ('import importlib, sys\n'
            f'for m in {modules!r}: importlib.import_module(m)\n'
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'sensor_msgs', 'std_msgs', 'zone_group_msgs', 'builtin_interfaces'))\n"
            'print(bad)\n')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == '[]', f'ROS modules loaded by the core: {result.stdout}'
    assert len(modules) > 15
