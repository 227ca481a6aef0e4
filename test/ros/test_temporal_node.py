"""The grouping node with method temporal, in its own process over DDS: track ids and velocities on the published
pedestrians, group ids that persist across messages (GroupArray.persistent_ids), resets by a jump back in time
(with a warning) and by the ``reset`` parameter. ROS_DOMAIN_ID 75 belongs to these tests."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import VENV_BIN, Processes, ros_env

rclpy = pytest.importorskip('rclpy')

from test_grouping_node import Driver, array, pedestrian, tracked_driver  # noqa: E402
from zone_group_msgs.msg import PedestrianArray  # noqa: E402

DOMAIN = 75  # this file uses 75
CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'mot17.yaml'


@pytest.fixture(scope='module')
def node_process() -> Iterator[subprocess.Popen[str]]:
    procs = Processes()
    try:
        yield procs.start([str(VENV_BIN / 'grouping_node'), '--ros-args', '--params-file', str(CONFIG),
                           '-p', 'method:=temporal'], ros_env(DOMAIN))
    finally:
        procs.stop_all()


@pytest.fixture(scope='module')
def driver(node_process: subprocess.Popen[str]) -> Iterator[tuple[Driver, dict[int, PedestrianArray]]]:
    with tracked_driver(DOMAIN, 'temporal_test_driver') as driven:
        yield driven


def scene(i: int, flip: bool) -> PedestrianArray:
    """A pair walking right at 50 px/s together and a loner walking left, one message per second; the
    detection indices (ids) are shuffled by ``flip``, as a detector's would be."""
    a, b, c = (300 + 50 * i, 900, 80), (400 + 50 * i, 905, 80), (1700 - 30 * i, 700, 40)
    people = [c, b, a] if flip else [a, b, c]
    return array(i, [pedestrian(k, x, y, w) for k, (x, y, w) in enumerate(people)])


def test_track_ids_velocities_and_persistent_group_ids(driver: tuple[Driver, dict[int, PedestrianArray]]) -> None:
    drv, tracked = driver
    pair_ids, loner_ids = set(), set()
    for i in range(1, 9):
        out = drv.exchange(scene(i, flip=i % 2 == 0))
        drv.spin_until(lambda out=out: out.header.stamp.sec in tracked, 'the tracked pedestrians')
        peds = tracked.pop(out.header.stamp.sec)
        assert out.method == 'temporal' and out.persistent_ids is True
        by_x = sorted(peds.pedestrians, key=lambda p: p.box.x)
        a, b, c = by_x[0], by_x[1], by_x[2]   # at these steps a < b < c in x
        assert {a.track_id, b.track_id, c.track_id} == {0, 1, 2}
        if i >= 2:
            assert (a.velocity_x, a.velocity_y) == pytest.approx((50.0, 0.0))
            assert c.velocity_x == pytest.approx(-30.0)
        if i >= 3:
            group_of = {m: g.id for g in out.groups for m in g.member_ids}
            assert group_of[a.id] == group_of[b.id] != group_of[c.id]
            pair_ids.add(group_of[a.id])
            loner_ids.add(group_of[c.id])
    assert len(pair_ids) == 1 and len(loner_ids) == 1


def test_a_jump_back_in_time_and_the_reset_parameter_reset_the_state(
        driver: tuple[Driver, dict[int, PedestrianArray]], node_process: subprocess.Popen[str]) -> None:
    drv, tracked = driver
    out = drv.exchange(scene(2, flip=False))          # stamp 2 after 8: a replay restarting
    drv.spin_until(lambda: 2 in {s - 1700000000 for s in tracked}, 'the tracked pedestrians')
    peds = tracked.pop(1700000002)
    first_ids = sorted(p.track_id for p in peds.pedestrians)
    assert first_ids == [0, 1, 2]                     # the association restarted
    old_groups = {g.id for g in out.groups}
    (ok,) = drv.set_parameters(reset=True)
    assert ok.successful  # type: ignore[attr-defined]
    out = drv.exchange(scene(3, flip=False))
    assert out.persistent_ids and not ({g.id for g in out.groups} & old_groups)  # ids are never reused
    node_process.send_signal(2)
    _, err = node_process.communicate(timeout=30)
    assert node_process.returncode == 0, err
    assert 'stamp went back from 1700000008.123 to 1700000002.123 s' in err
