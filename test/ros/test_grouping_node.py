"""The grouping node in its own process over DDS: one GroupArray per PedestrianArray, right groups and header.

The test plays the detector: it publishes PedestrianArrays on /pedestrians and listens on /keyframe_groups, and
changes parameters through the node's set_parameters service. ROS_DOMAIN_ID 110-129 belong to these tests.
"""

from __future__ import annotations

import contextlib
import math
import subprocess
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from conftest import VENV_BIN, Processes, ros_env

rclpy = pytest.importorskip('rclpy')

from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from zone_group_msgs.msg import GroupArray, ImageBox, PedestrianArray  # noqa: E402
from zone_group_msgs.msg import Pedestrian as PedestrianMsg  # noqa: E402

DOMAIN = 110
TIMEOUT = 60.0
CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'mot17.yaml'
# The Fig. 7 situation (see test_clustering): (id, foot x, foot y, box width); boxes are w x 2.5w.
FIG7 = [(10, 400, 1000, 100), (11, 520, 1000, 100), (12, 460, 900, 40), (13, 1400, 900, 40), (14, 1440, 900, 40),
        (15, 1000, 700, 20), (16, 1020, 700, 20)]


def pedestrian(pid: int, foot_x: float, foot_y: float, w: float, cls: str = '1') -> PedestrianMsg:
    w, h = float(w), 2.5 * w
    return PedestrianMsg(id=pid, box=ImageBox(x=foot_x - w / 2, y=foot_y - h, width=w, height=h), score=1.0,
                         class_name=cls, visibility=1.0)


def header(i: int) -> Header:
    h = Header(frame_id=f'camera_optical_{i}')
    h.stamp.sec, h.stamp.nanosec = 1700000000 + i, 123456789
    return h


def array(i: int, pedestrians: list[PedestrianMsg], width: int = 1920, height: int = 1080) -> PedestrianArray:
    return PedestrianArray(header=header(i), image_width=width, image_height=height, pedestrians=pedestrians)


@dataclass
class Driver:
    node: object
    executor: object
    pub: object
    received: dict[int, GroupArray] = field(default_factory=dict)

    def spin_until(self, done: Callable[[], bool], what: str) -> None:
        deadline = time.monotonic() + TIMEOUT
        while not done():
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {TIMEOUT} s waiting for {what}')
            self.executor.spin_once(timeout_sec=0.05)  # type: ignore[attr-defined]

    def exchange(self, msg: PedestrianArray) -> GroupArray:
        """Publish one array and wait for the GroupArray with its stamp."""
        sec = msg.header.stamp.sec
        self.pub.publish(msg)  # type: ignore[attr-defined]
        self.spin_until(lambda: sec in self.received, f'the groups of stamp {sec}')
        return self.received.pop(sec)

    def set_parameters(self, **values: object) -> list[object]:
        client = self.node.create_client(SetParameters, '/grouping_node/set_parameters')  # type: ignore[attr-defined]
        self.spin_until(client.service_is_ready, 'the set_parameters service')
        request = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        future = client.call_async(request)
        self.spin_until(future.done, 'the set_parameters answer')
        self.node.destroy_client(client)  # type: ignore[attr-defined]
        return list(future.result().results)


@contextlib.contextmanager
def tracked_driver(domain: int, name: str) -> Iterator[tuple[Driver, dict[int, PedestrianArray]]]:
    """A driver node that publishes on /pedestrians and keeps /keyframe_groups (in ``Driver.received``) and
    /tracked_pedestrians (the dict it yields beside the driver), both by stamp second, once a grouping node on
    ``domain`` matches all three topics (the temporal tests' driver)."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node(name, context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    pub = node.create_publisher(PedestrianArray, '/pedestrians', 10)
    drv = Driver(node, executor, pub)
    tracked: dict[int, PedestrianArray] = {}
    node.create_subscription(GroupArray, '/keyframe_groups', lambda m: drv.received.__setitem__(m.header.stamp.sec, m),
                             10)
    node.create_subscription(PedestrianArray, '/tracked_pedestrians',
                             lambda m: tracked.__setitem__(m.header.stamp.sec, m), 10)
    try:
        drv.spin_until(lambda: pub.get_subscription_count() >= 1 and node.count_publishers('/keyframe_groups') >= 1
                       and node.count_publishers('/tracked_pedestrians') >= 1, 'the grouping node to match')
        # This writer can see the node's reader before that reader has matched this writer, and a message sent
        # then is dropped (seen once under make test's load: the first exchange waited 60 s): an empty array,
        # stamped before every test's, is repeated until the node answers it.
        warm = array(-1000, [])
        deadline = time.monotonic() + TIMEOUT
        while warm.header.stamp.sec not in drv.received:
            assert time.monotonic() < deadline, f'the grouping node answered no message in {TIMEOUT} s'
            pub.publish(warm)
            end = time.monotonic() + 0.5
            while time.monotonic() < end and warm.header.stamp.sec not in drv.received:
                executor.spin_once(timeout_sec=0.05)
        drv.received.clear()
        tracked.clear()
        yield drv, tracked
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.fixture(scope='module')
def node_process() -> Iterator[subprocess.Popen[str]]:
    procs = Processes()
    try:
        yield procs.start([str(VENV_BIN / 'grouping_node'), '--ros-args', '--params-file', str(CONFIG)],
                          ros_env(DOMAIN))
    finally:
        procs.stop_all()


@pytest.fixture(scope='module')
def driver(node_process: subprocess.Popen[str]) -> Iterator[Driver]:
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    node = rclpy.create_node('grouping_test_driver', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    pub = node.create_publisher(PedestrianArray, '/pedestrians', 10)
    drv = Driver(node, executor, pub)
    node.create_subscription(GroupArray, '/keyframe_groups', lambda m: drv.received.__setitem__(m.header.stamp.sec, m),
                             10)
    try:
        drv.spin_until(lambda: pub.get_subscription_count() >= 1 and node.count_publishers('/keyframe_groups') >= 1,
                       'the grouping node to match')
        yield drv
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def members(msg: GroupArray) -> list[tuple[int, ...]]:
    return [tuple(g.member_ids) for g in msg.groups]


def test_groups_and_header(driver: Driver) -> None:
    far = pedestrian(20, 900, 400, 10)   # foot line above the horizon (540): filtered
    car = pedestrian(21, 1700, 1000, 80, cls='3')  # not a pedestrian class
    out = driver.exchange(array(1, [pedestrian(*p) for p in FIG7] + [far, car]))
    assert (out.header.stamp.sec, out.header.stamp.nanosec, out.header.frame_id) == (1700000001, 123456789,
                                                                                      'camera_optical_1')
    assert out.method == 'z-dbscan' and out.keyframe is True
    assert (out.image_width, out.image_height) == (1920, 1080)
    assert members(out) == [(10, 11), (12,), (13, 14), (15, 16)]
    assert [g.id for g in out.groups] == [0, 1, 2, 3]
    assert [g.zone for g in out.groups] == [0, 1, 1, 2]
    box = out.groups[0].box
    assert (box.x, box.y, box.width, box.height) == (350.0, 750.0, 220.0, 250.0)
    assert all(g.source == g.SOURCE_DETECTED for g in out.groups)


def test_empty_and_single_inputs(driver: Driver) -> None:
    empty = driver.exchange(array(2, []))
    assert empty.groups == [] and empty.header.frame_id == 'camera_optical_2' and empty.method == 'z-dbscan'
    only_far = driver.exchange(array(3, [pedestrian(20, 900, 400, 10)]))
    assert only_far.groups == []
    single = driver.exchange(array(4, [pedestrian(5, 300, 900, 50)]))
    assert members(single) == [(5,)]


def test_malformed_pedestrians_are_dropped_and_the_node_keeps_running(driver: Driver) -> None:
    bad = [pedestrian(30, 700, 900, 40), pedestrian(31, 800, 900, 40)]
    bad[0].box.x = math.nan
    bad[1].box.width = -4.0
    out = driver.exchange(array(5, [*bad, pedestrian(32, 1500, 1000, 60)]))
    assert members(out) == [(32,)]
    # Image size unknown in the message: the config's 1920x1080 stands in.
    sized = driver.exchange(array(6, [pedestrian(*p) for p in FIG7], width=0, height=0))
    assert members(sized) == [(10, 11), (12,), (13, 14), (15, 16)]
    assert (sized.image_width, sized.image_height) == (1920, 1080)


def test_overflowing_boxes_are_dropped_and_the_node_goes_on(driver: Driver) -> None:
    """Issue 13 item 1: fields finite, sums not (y = h = 1e308; x = w = 1.7e308): the process died with an
    IndexError in graph_components (z-dbscan, this config) before; now the boxes are dropped and counted."""
    bad = [pedestrian(40, 700, 900, 40), pedestrian(41, 800, 900, 40)]
    bad[0].box.y, bad[0].box.height = 1e308, 1e308
    bad[1].box.x, bad[1].box.width = 1.7e308, 1.7e308
    out = driver.exchange(array(20, [*bad, *[pedestrian(*p) for p in FIG7]]))
    assert members(out) == [(10, 11), (12,), (13, 14), (15, 16)]
    again = driver.exchange(array(21, [pedestrian(5, 300, 900, 50)]))  # still alive, still grouping
    assert members(again) == [(5,)]


def test_parameters_change_and_bad_values_are_refused(driver: Driver) -> None:
    (ok,) = driver.set_parameters(method='dbscan')
    assert ok.successful  # type: ignore[attr-defined]
    out = driver.exchange(array(7, [pedestrian(*p) for p in FIG7]))
    assert out.method == 'dbscan'
    assert members(out) == [(10, 11, 12), (13, 14), (15, 16)]
    assert [g.zone for g in out.groups] == [-1, -1, -1]

    (bad,) = driver.set_parameters(eps_ratio=-1.0)
    # the descriptor's floating_point_range [0, 1e6] refuses it first (rclpy's reason)
    assert not bad.successful and bad.reason.startswith('Parameter eps_ratio out of range')  # type: ignore[attr-defined]
    (open_end,) = driver.set_parameters(eps_ratio=0.0)  # inside rclpy's closed range, refused by the spec
    assert open_end.reason == 'eps_ratio must be in (0, 1e6], got 0.0'  # type: ignore[attr-defined]
    (bad_method,) = driver.set_parameters(method='optics')
    assert not bad_method.successful  # type: ignore[attr-defined]
    assert bad_method.reason.startswith("method must be one of kmeans, dbscan")  # type: ignore[attr-defined]
    (window,) = driver.set_parameters(kmeans_k_min=9)
    assert window.reason == 'kmeans_k_max (8) must not be below kmeans_k_min (9)'  # type: ignore[attr-defined]

    # Several at once, validated together: grid with one cell groups everybody.
    results = driver.set_parameters(method='grid', grid_columns=1, grid_rows=1)
    assert all(r.successful for r in results)  # type: ignore[attr-defined]
    out = driver.exchange(array(8, [pedestrian(*p) for p in FIG7]))
    assert out.method == 'grid' and members(out) == [(10, 11, 12, 13, 14, 15, 16)]


def test_warnings_were_logged(driver: Driver, node_process: subprocess.Popen[str]) -> None:
    node_process.send_signal(2)
    _, err = node_process.communicate(timeout=30)
    assert node_process.returncode == 0, err
    assert 'dropped 2 malformed pedestrian(s) of a message (2 so far): frame 5, row 0 (id 30): x is nan' in err
