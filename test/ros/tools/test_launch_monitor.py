"""The launcher's monitor node: every subscription callback goes through the node guard, so a message it cannot
read is counted (``monitor_callback_errors`` in the ``--stats`` summary) and the next one is still timed.

The monitor is built in this process on a private domain (this file owns ROS_DOMAIN_ID 152) and its
real, guarded subscription callbacks (the ones rclpy calls) are fed directly.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterator
from types import SimpleNamespace
from typing import Any

import pytest

DOMAIN_ID = 152


@pytest.fixture
def monitor() -> Iterator[Any]:
    os.environ['ROS_DOMAIN_ID'] = str(DOMAIN_ID)
    import rclpy

    from zone_group_ros.ros.tools.launcher import PipelineStats, _Monitor

    rclpy.init()
    args = argparse.Namespace(image_topic='/camera/image_raw')
    mon = _Monitor(args, pipe=None, stats=PipelineStats())  # type: ignore[arg-type]
    try:
        yield mon
    finally:
        mon.node.destroy_node()
        rclpy.try_shutdown()


def _callback(mon: Any, topic: str) -> Any:
    return next(s.callback for s in mon.node.subscriptions if s.topic_name == topic)


def test_a_message_the_monitor_cannot_read_is_counted_and_the_next_one_is_timed(monitor: Any) -> None:
    on_groups = _callback(monitor, '/pedestrian_groups')
    on_groups(SimpleNamespace(header=None))  # no stamp: the callback raises inside, the guard counts it
    assert monitor.callback_errors.total == 1
    assert monitor.callback_errors.values()['callback_errors.pedestrian_groups'] == '1'
    stamp = SimpleNamespace(sec=3, nanosec=5)
    on_groups(SimpleNamespace(header=SimpleNamespace(stamp=stamp)))
    assert monitor.stats.groups_count == 1
    assert list(monitor.stats.groups) == [3 * 10**9 + 5]
    _callback(monitor, '/diagnostics')(SimpleNamespace(status=[None]))
    assert monitor.callback_errors.total == 2
