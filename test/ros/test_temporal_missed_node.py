"""The grouping node with method temporal over DDS, tracks through misses (issue 20): a pair member the detector
misses stays in its group on /keyframe_groups (member_ids and predicted_member_ids) and is published on
/tracked_pedestrians with ``predicted`` set, ``missed_keyframes`` counted and its predicted box.
ROS_DOMAIN_ID 116 belongs to these tests."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import VENV_BIN, Processes, ros_env

rclpy = pytest.importorskip('rclpy')

from test_grouping_node import Driver, array, pedestrian, tracked_driver  # noqa: E402
from zone_group_msgs.msg import PedestrianArray  # noqa: E402

DOMAIN = 116  # this file uses 116
CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'mot17.yaml'


@pytest.fixture(scope='module')
def driver() -> Iterator[tuple[Driver, dict[int, PedestrianArray]]]:
    procs = Processes()
    procs.start([str(VENV_BIN / 'grouping_node'), '--ros-args', '--params-file', str(CONFIG),
                 '-p', 'method:=temporal', '-p', 'assoc_keep_missed:=2'], ros_env(DOMAIN))
    try:
        with tracked_driver(DOMAIN, 'temporal_missed_driver') as driven:
            yield driven
    finally:
        procs.stop_all()


def scene(i: int, miss_b: bool) -> PedestrianArray:
    """A pair walking right at 50 px/s (ids 0 and 1) and a loner walking left (id 2), one message per second."""
    people = [(0, 300 + 50 * i, 900, 80), (1, 400 + 50 * i, 905, 80), (2, 1700 - 30 * i, 700, 40)]
    return array(i, [pedestrian(k, x, y, w) for k, x, y, w in people if not (miss_b and k == 1)])


def test_a_missed_pair_member_is_kept_predicted(driver: tuple[Driver, dict[int, PedestrianArray]]) -> None:
    drv, tracked = driver
    for i in range(1, 8):
        out = drv.exchange(scene(i, miss_b=i in (5, 6)))
        drv.spin_until(lambda out=out: out.header.stamp.sec in tracked, 'the tracked pedestrians')
        peds = tracked.pop(out.header.stamp.sec)
        group_of = {m: g for g in out.groups for m in g.member_ids}
        if i < 3:
            continue
        if i in (5, 6):
            (pred,) = [p for p in peds.pedestrians if p.predicted]
            assert pred.id == 1 and pred.score == 0.0 and pred.missed_keyframes == i - 4
            assert pred.velocity_x == pytest.approx(50.0)
            foot_x = pred.box.x + pred.box.width / 2
            assert foot_x == pytest.approx(400 + 50 * i, abs=1e-3)   # predicted, not the last box
            assert list(group_of[0].predicted_member_ids) == [1]
            assert sorted(group_of[0].member_ids) == [0, 1]
        else:
            assert not any(p.predicted or p.missed_keyframes for p in peds.pedestrians)
            assert all(not g.predicted_member_ids for g in out.groups)
            assert group_of[0].id == group_of[1].id != group_of[2].id
        assert list(group_of[2].predicted_member_ids) == []
