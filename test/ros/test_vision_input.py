"""vision_msgs input: any detector's ``vision_msgs/Detection2DArray`` feeds the grouping node (``input_format:
vision_msgs``) or is forwarded by the detector node at keyframe rate (``backend: vision_msgs``).

The conversion (ros/conversions.py ``detections_to_msg``) is checked with Hypothesis, bad values included; the
nodes run in their own processes over DDS, in a namespace (``-r __ns:=/cam5``) with the shipped config, whose
``/**/<node>:`` sections serve them there. This file owns ROS_DOMAIN_ID 21 and 22.
"""

from __future__ import annotations

import math
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import VENV_BIN, Processes, ros_env

rclpy = pytest.importorskip('rclpy')
vision = pytest.importorskip('vision_msgs.msg', reason='vision_msgs is built by make setup when absent')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from zone_group_msgs.msg import GroupArray, PedestrianArray  # noqa: E402

from zone_group_ros.ros.conversions import detections_to_msg  # noqa: E402

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'mot17.yaml'
TIMEOUT = 60.0
# test_grouping_node's Fig. 7 scene: (id, foot x, foot y, box width), boxes w x 2.5w; z-dbscan groups it as below
FIG7 = [(10, 400, 1000, 100), (11, 520, 1000, 100), (12, 460, 900, 40), (13, 1400, 900, 40), (14, 1440, 900, 40),
        (15, 1000, 700, 20), (16, 1020, 700, 20)]
FIG7_GROUPS = [(10, 11), (12,), (13, 14), (15, 16)]
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def detection(pid: int | str, cx: float, cy: float, w: float, h: float,
              hypotheses: list[tuple[str, float]]) -> Any:
    det = vision.Detection2D(id=str(pid))
    det.bbox.center.position.x, det.bbox.center.position.y = float(cx), float(cy)
    det.bbox.size_x, det.bbox.size_y = float(w), float(h)
    for class_id, score in hypotheses:
        hyp = vision.ObjectHypothesisWithPose()
        hyp.hypothesis.class_id, hyp.hypothesis.score = class_id, float(score)
        det.results.append(hyp)
    return det


def fig7_detection(pid: int, foot_x: float, foot_y: float, w: float) -> Any:
    h = 2.5 * w
    return detection(pid, foot_x, foot_y - h / 2, w, h, [('car', 0.95), ('1', 0.9)])  # the pedestrian class wins


def header(i: int) -> Header:
    h = Header(frame_id='camera_optical')
    h.stamp.sec, h.stamp.nanosec = 1700000000 + i, 5000
    return h


# --- the conversion ------------------------------------------------------------------------------------------

FLOATS = st.one_of(st.floats(-1e4, 1e4), st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -1.0]))
DETECTIONS = st.lists(st.tuples(
    st.one_of(st.integers(0, 10**6), st.sampled_from(['', 'abc', '-3', '99999999999999999999'])),
    FLOATS, FLOATS, FLOATS, FLOATS,
    st.lists(st.tuples(st.sampled_from(['person', '1', 'car', '0', '']), FLOATS), max_size=3)), max_size=12)


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(DETECTIONS, st.sampled_from([('person', '1'), ('person',), ()]))
def test_conversion_keeps_valid_detections_and_names_every_other(rows: list[Any], classes: tuple[str, ...]) -> None:
    msg = vision.Detection2DArray(header=header(1), detections=[detection(*row) for row in rows])
    out, problems = detections_to_msg(msg, classes, 640, 480)
    assert len(out.pedestrians) + len(problems) == len(rows)  # each detection kept or named, never silently lost
    assert out.header == msg.header and (out.image_width, out.image_height) == (640, 480)
    assert all(p.startswith('detection ') for p in problems)
    kept = iter(out.pedestrians)
    for index, (_, cx, cy, w, h, hyps) in enumerate(rows):
        known = [s for c, s in hyps if not classes or c in classes]
        valid = bool(known) and all(math.isfinite(v) for v in (cx, cy, w, h)) and w > 0 and h > 0
        best = max(known, key=lambda s: s if math.isfinite(s) else -math.inf) if known else math.nan
        if not valid or not math.isfinite(best):
            continue
        ped = next(kept)
        assert (ped.box.x + ped.box.width / 2, ped.box.y + ped.box.height / 2) == pytest.approx((cx, cy))
        assert (ped.box.width, ped.box.height) == (w, h) and ped.score == pytest.approx(best, rel=1e-6)
        assert not classes or ped.class_name in classes
        ident = str(rows[index][0])
        assert ped.id == (int(ident) if ident.isdigit() and int(ident) < 2**63 else index)
    assert next(kept, None) is None


def test_conversion_reasons_are_one_clear_line_each() -> None:
    msg = vision.Detection2DArray(detections=[
        detection(1, math.nan, 10, 5, 5, [('person', 0.9)]), detection(2, 10, 10, -5, 5, [('person', 0.9)]),
        detection(3, 10, 10, 5, 5, [('car', 0.9)]), detection(4, 10, 10, 5, 5, [])])
    out, problems = detections_to_msg(msg, ('person',))
    assert out.pedestrians == []
    assert problems == [
        'detection 0: non-finite bbox or score (center nan, 10.0, size 5.0 x 5.0, score 0.9)',
        'detection 1: bbox size must be > 0, got -5.0 x 5.0',
        'detection 2: no hypothesis of class person (classes: car)',
        'detection 3: no hypothesis of class person (classes: none)']


# --- the nodes over DDS ----------------------------------------------------------------------------------------

class Driver:
    """This process's end: publishes, collects by stamp, spins until something arrived."""

    def __init__(self, domain: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('vision_test_driver', context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.received: dict[str, dict[int, Any]] = {}
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 50)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            self.diagnostics[s.name] = {kv.key: kv.value for kv in s.values}

    def listen(self, msg_type: Any, topic: str) -> None:
        box = self.received.setdefault(topic, {})
        self.node.create_subscription(msg_type, topic, lambda m: box.__setitem__(m.header.stamp.sec, m), RELIABLE)

    def spin_until(self, done: Callable[[], bool], what: str) -> None:
        deadline = time.monotonic() + TIMEOUT
        while not done():
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {TIMEOUT} s waiting for {what}')
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def grouping() -> Iterator[tuple[Driver, subprocess.Popen[str]]]:
    procs = Processes()
    proc = procs.start([str(VENV_BIN / 'grouping_node'), '--ros-args', '-r', '__ns:=/cam5', '--params-file',
                        str(CONFIG), '-p', 'input_format:=vision_msgs', '-p',
                        'qos_overrides./cam5/tracked_pedestrians.publisher.reliability:=best_effort'], ros_env(21))
    driver = Driver(21)
    try:
        yield driver, proc
    finally:
        driver.close()
        procs.stop_all()


def test_grouping_node_groups_a_detection2darray_per_message(grouping: tuple[Driver, subprocess.Popen[str]]) -> None:
    driver, proc = grouping
    pub = driver.node.create_publisher(vision.Detection2DArray, '/cam5/pedestrians', RELIABLE)
    driver.listen(GroupArray, '/cam5/keyframe_groups')
    driver.spin_until(lambda: pub.get_subscription_count() >= 1
                      and driver.node.count_publishers('/cam5/keyframe_groups') >= 1, 'the namespaced grouping node')
    scene = [fig7_detection(*p) for p in FIG7]
    bad = [detection(30, math.nan, 500, 40, 100, [('1', 0.9)]), detection(31, 700, 500, -40, 100, [('1', 0.9)]),
           detection(32, 900, 900, 40, 100, [('car', 0.99)])]
    inputs = {1: scene, 2: scene + bad, 3: []}
    for i, dets in inputs.items():
        pub.publish(vision.Detection2DArray(header=header(i), detections=dets))
    out = driver.received['/cam5/keyframe_groups']
    driver.spin_until(lambda: len(out) == len(inputs), 'one keyframe_groups message per Detection2DArray')
    for i in (1, 2):
        assert [tuple(g.member_ids) for g in out[1700000000 + i].groups] == FIG7_GROUPS  # the bad ones left out
        assert out[1700000000 + i].keyframe and out[1700000000 + i].header.frame_id == 'camera_optical'
        assert (out[1700000000 + i].image_width, out[1700000000 + i].image_height) == (1920, 1080)  # the config's
    assert out[1700000003].groups == []
    name = '/cam5/grouping_node: grouping'  # the node's full name
    driver.spin_until(lambda: driver.diagnostics.get(name, {}).get('messages_out') == '3', name)
    assert driver.diagnostics[name]['dropped_detections'] == '3'
    assert driver.diagnostics[name]['input_format'] == 'vision_msgs'
    info = driver.node.get_publishers_info_by_topic('/cam5/tracked_pedestrians')
    assert [i.qos_profile.reliability for i in info] == [ReliabilityPolicy.BEST_EFFORT]  # the QoS override
    assert proc.poll() is None


def test_detector_node_forwards_detections_at_keyframe_rate(processes: Processes) -> None:
    processes.start([str(VENV_BIN / 'detector_node'), '--ros-args', '-r', '__ns:=/cam6', '--params-file',
                     str(CONFIG), '-p', 'backend:=vision_msgs', '-p', 'input_type:=raw', '-p',
                     'keyframe_interval:=2', '-p', 'qos_reliability:=reliable', '-p', 'classes:=[person]'],
                    ros_env(22))
    driver = Driver(22)
    try:
        images = driver.node.create_publisher(Image, '/cam6/camera/image_raw', RELIABLE)
        dets = driver.node.create_publisher(vision.Detection2DArray, '/cam6/detections', RELIABLE)
        driver.listen(PedestrianArray, '/cam6/pedestrians')
        driver.spin_until(lambda: images.get_subscription_count() >= 1 and dets.get_subscription_count() >= 1
                          and driver.node.count_publishers('/cam6/pedestrians') >= 1, 'the namespaced detector')
        pixels = np.zeros((48, 64, 3), np.uint8).tobytes()
        for i in range(4):
            dets.publish(vision.Detection2DArray(header=header(i), detections=[
                detection(i, 20, 20, 8, 16, [('person', 0.8)]), detection(9, 40, 20, 8, 16, [('dog', 0.8)])]))
            images.publish(Image(header=header(i), height=48, width=64, encoding='bgr8', step=64 * 3, data=pixels))
        out = driver.received['/cam6/pedestrians']
        driver.spin_until(lambda: len(out) == 2, 'the two keyframes')
        assert sorted(out) == [1700000000, 1700000002]  # images 0 and 2: the keyframes
        for msg in out.values():
            assert [(p.class_name, p.box.x, p.box.width, p.score) for p in msg.pedestrians] == [
                ('person', 16.0, 8.0, pytest.approx(0.8))]
            assert (msg.image_width, msg.image_height) == (64, 48)
        name = '/cam6/detector_node: detection'
        driver.spin_until(lambda: driver.diagnostics.get(name, {}).get('keyframes_published') == '2', name)
        assert int(driver.diagnostics[name]['dropped_detections']) >= 2  # the dog of each keyframe array
        assert sorted(out) == [1700000000, 1700000002]  # still only the keyframes
    finally:
        driver.close()
