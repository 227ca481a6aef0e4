"""One guard for every callback (issue 17 item 3): in each node a message whose handling raises is counted in that
node's own ``/diagnostics``, read over DDS, and the node goes on with the next message.

Each node is built in this process (rclpy on ROS_DOMAIN_ID 231: this file owns 231) next to a test node that
publishes over DDS and listens to ``/diagnostics``; both spin on one executor. The failure is a bug planted in
the code the callback calls (a RuntimeError for messages marked bad), so the message itself travels over DDS
and reaches the real, guarded subscription.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from zone_group_msgs.msg import Group as GroupMsg  # noqa: E402
from zone_group_msgs.msg import GroupArray, ImageBox, PedestrianArray  # noqa: E402
from zone_group_msgs.msg import Pedestrian as PedestrianMsg  # noqa: E402

DOMAIN = 231  # this file uses 231
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
BAD_SEC = 13  # messages stamped with this second are the bad ones


def header(sec: int) -> Header:
    h = Header(frame_id='camera')
    h.stamp.sec = sec
    return h


class Bench:
    """The node under test and a test node on one executor; the test node publishes and collects /diagnostics."""

    def __init__(self, node: Any) -> None:
        self.node = node
        self.own = rclpy.create_node('guard_test')
        self.diagnostics: list[DiagnosticArray] = []
        self.own.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append, 50)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(node)
        self.executor.add_node(self.own)

    def spin_until(self, cond: Callable[[], bool], timeout: float = 30.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not cond():
            self.executor.spin_once(timeout_sec=0.05)
        return cond()

    def send(self, msg_type: type, topic: str, msgs: list[Any], qos: Any = RELIABLE) -> None:
        pub = self.own.create_publisher(msg_type, topic, qos)
        assert self.spin_until(lambda: pub.get_subscription_count() >= 1), f'no subscriber on {topic}'
        for msg in msgs:
            pub.publish(msg)

    def values(self, status_name: str) -> dict[str, str]:
        """The latest /diagnostics values of ``status_name`` (empty before the first)."""
        for array in reversed(self.diagnostics):
            for status in array.status:
                if status.name == status_name:
                    return {kv.key: kv.value for kv in status.values}
        return {}

    def level(self, status_name: str) -> bytes:
        """The level of the latest /diagnostics status ``status_name``."""
        for array in reversed(self.diagnostics):
            for status in array.status:
                if status.name == status_name:
                    return bytes(status.level)
        raise AssertionError(f'no /diagnostics from {status_name}')

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.own.destroy_node()
        self.node.destroy_node()


@pytest.fixture
def bench(request: pytest.FixtureRequest) -> Iterator[Callable[[Callable[[], Any]], Bench]]:
    """Build a Bench around the node the test makes (after rclpy.init with the test's parameters)."""
    made: list[Bench] = []
    params = getattr(request, 'param', [])
    rclpy.init(args=['test', '--ros-args', *[a for p in ['diagnostics_period:=0.2', *params] for a in ('-p', p)]],
               domain_id=DOMAIN)

    def make(factory: Callable[[], Any]) -> Bench:
        made.append(Bench(factory()))
        return made[-1]
    try:
        yield make
    finally:
        for b in made:
            b.close()
        rclpy.try_shutdown()


def raising_for_bad(real: Callable[..., Any], stamp_of: Callable[..., int]) -> Callable[..., Any]:
    """``real``, but raising RuntimeError('planted bug') for a message stamped BAD_SEC."""
    def fn(*args: Any, **kwargs: Any) -> Any:
        if stamp_of(*args, **kwargs) == BAD_SEC:
            raise RuntimeError('planted bug')
        return real(*args, **kwargs)
    return fn


def people(sec: int) -> PedestrianArray:
    boxes = [(270.0, 850.0), (350.0, 850.0), (1470.0, 850.0)]
    return PedestrianArray(header=header(sec), image_width=1920, image_height=1080, pedestrians=[
        PedestrianMsg(id=i, box=ImageBox(x=x, y=y, width=60.0, height=150.0), score=1.0, class_name='person',
                      visibility=1.0) for i, (x, y) in enumerate(boxes, start=1)])


def groups(sec: int) -> GroupArray:
    return GroupArray(header=header(sec), method='z-dbscan', keyframe=True, image_width=160, image_height=120,
                      groups=[GroupMsg(id=1, box=ImageBox(x=10.0, y=20.0, width=30.0, height=60.0), member_ids=[1])])


def image(sec: int) -> Image:
    msg = Image(header=header(sec), height=120, width=160, encoding='bgr8', is_bigendian=0, step=160 * 3)
    msg.data = np.full((120, 160, 3), 90, np.uint8).tobytes()
    return msg


# ---------------------------------------------------------------------------------------------------- the nodes


def test_grouping_node_counts_a_failing_message_in_its_diagnostics(bench: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    import zone_group_ros.ros.grouping_node as module

    monkeypatch.setattr(module, 'frame_from_msg', raising_for_bad(module.frame_from_msg,
                                                                  lambda msg, **k: msg.header.stamp.sec))
    b = bench(module.GroupingNode)
    out: list[GroupArray] = []
    b.own.create_subscription(GroupArray, '/keyframe_groups', out.append, 10)
    b.send(PedestrianArray, '/pedestrians', [people(BAD_SEC), people(14)], qos=10)
    assert b.spin_until(lambda: b.values('/grouping_node: grouping').get('messages_in') == '2'), b.values(
        '/grouping_node: grouping')
    values = b.values('/grouping_node: grouping')
    assert values['callback_errors'] == '1' and values['callback_errors.pedestrians'] == '1', sorted(values.items())
    assert b.spin_until(lambda: [m.header.stamp.sec for m in out] == [BAD_SEC, 14])  # answered, then goes on
    assert out[0].groups == [] and len(out[1].groups) == 2


def test_the_camera_info_callback_counts_in_the_nodes_diagnostics(bench: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    """ros/ground.py's CameraInfo callback counts in the node it is attached to (here the grouping node)."""
    import zone_group_ros.ros.grouping_node as module
    from zone_group_ros.geometry.camera import CameraModel

    real = CameraModel.from_camera_info
    monkeypatch.setattr(CameraModel, 'from_camera_info', classmethod(raising_for_bad(
        lambda cls, info, *a: real(info, *a), lambda cls, info, *a: info.header.stamp.sec)))
    b = bench(module.GroupingNode)
    info = CameraInfo(header=header(BAD_SEC), width=1920, height=1080,
                      k=[1000.0, 0.0, 960.0, 0.0, 1000.0, 540.0, 0.0, 0.0, 1.0])
    b.send(CameraInfo, '/camera/camera_info', [info], qos=10)
    name = '/grouping_node: grouping'
    assert b.spin_until(lambda: b.values(name).get('callback_errors.camera_info') == '1'), b.values(name)
    assert b.values(name)['bad_camera_infos'] == '1'  # and the CameraInfo counts as a bad one


def test_failing_ground_positions_are_counted_and_the_message_still_goes_out(bench: Any,
                                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """ros/ground.py's ground computations: a bug there costs the ground points of that message, not the message."""
    import zone_group_ros.ros.ground as ground
    import zone_group_ros.ros.grouping_node as module

    def broken(*args: Any, **kwargs: Any) -> Any:
        raise RuntimeError('planted bug')

    monkeypatch.setattr(ground, 'locate_boxes', broken)
    b = bench(module.GroupingNode)
    out: list[GroupArray] = []
    b.own.create_subscription(GroupArray, '/keyframe_groups', out.append, 10)
    info = CameraInfo(header=header(1), width=1920, height=1080,
                      k=[1000.0, 0.0, 960.0, 0.0, 1000.0, 540.0, 0.0, 0.0, 1.0])
    b.send(CameraInfo, '/camera/camera_info', [info], qos=10)
    name = '/grouping_node: grouping'
    assert b.spin_until(lambda: bool(b.values(name))), 'no /diagnostics'
    b.send(PedestrianArray, '/pedestrians', [people(14)], qos=10)
    assert b.spin_until(lambda: b.values(name).get('callback_errors.ground_positions') == '1'), b.values(name)
    assert b.spin_until(lambda: [m.header.stamp.sec for m in out] == [14])
    assert len(out[0].groups) == 2 and not any(g.ground.valid for g in out[0].groups)
    assert b.values(name)['bad_camera_infos'] == '0'


@pytest.mark.parametrize('bench', [['backend:=ground_truth', 'keyframe_interval:=1']], indirect=True)
def test_detector_node_counts_a_failing_image_in_its_diagnostics(bench: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    import zone_group_ros.ros.detector_node as module

    # the ground_truth backend needs an image's size only: every image goes through check_image_msg
    monkeypatch.setattr(module, 'check_image_msg', raising_for_bad(module.check_image_msg,
                                                                   lambda msg, *a: msg.header.stamp.sec))
    b = bench(module.DetectorNode)
    b.send(Image, '/camera/image_raw', [image(BAD_SEC), image(14)])
    name = '/detector_node: detection'
    assert b.spin_until(lambda: b.values(name).get('frames') == '1' and 'callback_errors.image' in b.values(name)), \
        b.values(name)
    assert b.values(name)['callback_errors.image'] == '1' and b.values(name)['callback_errors'] == '1'


@pytest.mark.parametrize('bench', [['keyframe_interval:=0', 'tracker:=kcf']], indirect=True)
def test_tracker_node_counts_a_failing_message_in_its_worker_and_goes_on(bench: Any,
                                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """The tracker's callbacks only queue; the worker handles the message, and its guard counts the failure."""
    import zone_group_ros.ros.tracker_node as module

    monkeypatch.setattr(module, 'groups_from_msg', raising_for_bad(module.groups_from_msg,
                                                                   lambda msg: msg.header.stamp.sec))
    b = bench(module.TrackerNode)
    out: list[GroupArray] = []
    b.own.create_subscription(GroupArray, '/pedestrian_groups', out.append, RELIABLE)
    b.send(GroupArray, '/keyframe_groups', [groups(BAD_SEC)])
    name = '/tracker_node: tracking'
    assert b.spin_until(lambda: b.values(name).get('callback_errors.worker') == '1'), b.values(name)
    assert b.values(name)['callback_errors'] == '1' and b.level(name) == bytes(DiagnosticStatus.WARN)
    b.send(Image, '/camera/image_raw', [image(20)], qos=10)  # the worker goes on: the next image is answered
    assert b.spin_until(lambda: [m.header.stamp.sec for m in out] == [20]), [m.header.stamp.sec for m in out]


def test_markers_node_counts_a_failing_message_in_its_diagnostics(bench: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    import zone_group_ros.ros.markers_node as module

    monkeypatch.setattr(module, 'group_markers', raising_for_bad(module.group_markers,
                                                                 lambda msg, *a: msg.header.stamp.sec))
    b = bench(module.MarkersNode)
    drawn: list[Any] = []
    from visualization_msgs.msg import ImageMarker, MarkerArray

    b.own.create_subscription(ImageMarker, '/pedestrian_groups/image_markers', drawn.append, 100)
    b.own.create_subscription(MarkerArray, '/pedestrian_groups/markers', lambda _: None, 10)
    # it draws for subscribers only (the failing group_markers runs for the MarkerArray's)
    assert b.spin_until(lambda: b.node._image_pub.get_subscription_count() >= 1
                        and b.node._markers_pub.get_subscription_count() >= 1)
    b.send(GroupArray, '/pedestrian_groups', [groups(BAD_SEC), groups(14)], qos=10)
    name = '/markers_node: markers'
    assert b.spin_until(lambda: b.values(name).get('messages_in') == '2'), b.values(name)
    values = b.values(name)
    assert values['callback_errors.groups'] == '1' and values['messages_drawn'] == '1'
    assert b.spin_until(lambda: [m.header.stamp.sec for m in drawn] == [14])
