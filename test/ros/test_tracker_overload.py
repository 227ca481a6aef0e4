"""The tracker node under overload and bad input (issues 10 and 13).

In-process tests drive the node's real callback functions (``_on_image``, ``_on_keyframe_groups``,
``_on_pedestrians``) at camera rate with a deliberately slow fake visual tracker swapped in, and record what it
publishes; one test runs the node as its own process and reads its ``/diagnostics`` over DDS.
This file uses ROS_DOMAIN_IDs 200-203.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
from conftest import VENV_BIN, Processes, ros_env

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import CompressedImage, Image  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from zone_group_msgs.msg import Group as GroupMsg  # noqa: E402
from zone_group_msgs.msg import GroupArray, ImageBox, Pedestrian, PedestrianArray  # noqa: E402

from zone_group_ros.ros.tracker_node import TrackerNode, tracking_config  # noqa: E402
from zone_group_ros.sensors.images import encode_compressed  # noqa: E402
from zone_group_ros.tracking.group_tracker import GroupTracker  # noqa: E402
from zone_group_ros.types import Box  # noqa: E402

DOMAIN = 60  # this file uses 60-63
W, H = 160, 120
FPS = 30.0


def header(t: float) -> Header:
    h = Header(frame_id='cam')
    h.stamp.sec, h.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9)) % 1_000_000_000
    return h


def sec(h: Header) -> float:
    return h.stamp.sec + h.stamp.nanosec * 1e-9


def image(t: float) -> Image:
    img = np.random.default_rng(int(t * 1000) % 7).integers(0, 255, (H, W, 3)).astype(np.uint8)
    msg = Image(header=header(t), height=H, width=W, encoding='bgr8', is_bigendian=0, step=W * 3)
    msg.data = img.tobytes()
    return msg


def groups(t: float) -> GroupArray:
    boxes = [(10.0, 20.0, 30.0, 60.0), (90.0, 30.0, 40.0, 50.0)]
    return GroupArray(header=header(t), method='z-dbscan', keyframe=True, image_width=W, image_height=H, groups=[
        GroupMsg(id=j, box=ImageBox(x=x, y=y, width=w, height=h), member_ids=[j], zone=0)
        for j, (x, y, w, h) in enumerate(boxes)])


class Slow:
    """A visual tracker that takes ``delay`` seconds per update (sleeping releases the GIL like OpenCV)."""

    def __init__(self, delay: float) -> None:
        self.delay = delay
        self.box = Box(0, 0, 1, 1)

    def init(self, img: np.ndarray, box: Box) -> None:
        self.box = box

    def update(self, img: np.ndarray) -> Box | None:
        time.sleep(self.delay)
        return self.box


class Running:
    """A TrackerNode in this process on its own domain, with its publisher recorded."""

    def __init__(self, domain: int, params: dict[str, str], delay: float | None = None) -> None:
        args = ['--ros-args'] + [a for k, v in params.items() for a in ('-p', f'{k}:={v}')]
        rclpy.init(args=args, domain_id=domain)
        self.node = TrackerNode()
        if delay is not None:
            self.node._tracker.close()
            self.node._tracker = GroupTracker(tracking_config(self.node._values), lambda b, s: Slow(delay))
        self.out: list[tuple[GroupArray, float]] = []
        self.node._pub.publish = lambda msg: self.out.append((msg, time.monotonic()))  # type: ignore[method-assign]

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown()


@pytest.fixture
def running() -> Iterator[Callable[..., Running]]:
    made: list[Running] = []

    def make(params: dict[str, str], delay: float | None = None) -> Running:
        r = Running(DOMAIN, params, delay)
        made.append(r)
        return r
    yield make
    for r in made:
        r.close()


def play(r: Running, n: int, groups_late: float = 0.3, interval: int = 10) -> dict[float, float]:
    """n images at FPS through the real callbacks, each keyframe's groups ``groups_late`` s later; send times."""
    sent: dict[float, float] = {}
    due: list[tuple[float, float]] = []
    start = time.monotonic()
    for i in range(n):
        while time.monotonic() < start + i / FPS:
            time.sleep(0.001)
        t = 100.0 + i / FPS
        for when, kt in [d for d in due if d[0] <= time.monotonic()]:
            r.node._on_keyframe_groups(groups(kt))
            due.remove((when, kt))
        sent[round(t, 6)] = time.monotonic()
        r.node._on_image(image(t))
        if i % interval == 0:
            due.append((time.monotonic() + groups_late, t))
    assert r.node.wait_idle(30.0)
    r.node.finish()
    return sent


@pytest.mark.parametrize('policy', ['coast', 'drop'])
def test_a_slow_tracker_answers_or_counts_every_image_with_bounded_latency(running: Any, policy: str) -> None:
    # 2 groups x 50 ms per update on 2 threads: ~50 ms per tracked frame, over the 33 ms of a 30 fps camera
    r = running({'tracker': 'kcf', 'max_latency': '0.1', 'overload_policy': policy, 'threads': '2',
                 'keyframe_interval': '10', 'scale': '1.0'}, delay=0.05)
    n = 90
    sent = play(r, n)
    stamps = [round(sec(m.header), 6) for m, _ in r.out]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)  # in order, at most one each
    c = r.node.counts
    assert c.received == n and c.published == len(r.out) and c.callback_errors == 0
    assert c.published + c.skipped_overload + c.dropped_images == n
    lat = np.array([t - sent[round(sec(m.header), 6)] for m, t in r.out])
    assert np.percentile(lat, 95) < 0.25 and lat.max() < 0.5, lat
    coasted = sum(1 for m, _ in r.out if any(g.source == GroupMsg.SOURCE_COASTED for g in m.groups))
    if policy == 'coast':
        assert c.skipped_overload == 0 and coasted > 0 and r.node._tracker.stats.coasted_frames >= coasted
    else:
        assert c.skipped_overload > 0 and coasted == 0


def test_without_a_latency_budget_the_slow_tracker_falls_behind(running: Any) -> None:
    """The same input with max_latency 0 (the paper's hold-back, nothing shed): latency grows with the bag."""
    r = running({'tracker': 'kcf', 'max_latency': '0.0', 'threads': '2', 'keyframe_interval': '10',
                 'scale': '1.0'}, delay=0.05)
    sent = play(r, 90)
    assert len(r.out) == 90
    lat = [t - sent[round(sec(m.header), 6)] for m, t in r.out]
    assert max(lat[-10:]) > 0.5


def test_a_stamp_far_in_the_future_then_normal_ones_resets_and_answers_them(running: Any) -> None:
    r = running({'tracker': 'kcf', 'keyframe_interval': '0'})
    r.node._on_image(image(10.0))
    r.node._on_image(image(2147483647.0))
    for i in range(5):  # a camera clock reset or play --loop: back in time, then forward again
        r.node._on_image(image(11.0 + 0.1 * i))
    assert r.node.wait_idle(10.0)
    assert len(r.out) == 7 and r.node.counts.time_resets == 1 and r.node.counts.dropped_images == 0


# ---------------------------------------------------------------------------------------------- property-based

_floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -1.0, 319.5, 1e308]))
_stamps = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 999_999_999))


def _hdr(s: tuple[int, int]) -> Header:
    h = Header(frame_id='cam')
    h.stamp.sec, h.stamp.nanosec = s
    return h


@st.composite
def bad_messages(draw: Any) -> Any:
    kind = draw(st.sampled_from(['image', 'compressed', 'groups', 'pedestrians']))
    hdr = _hdr(draw(_stamps))
    if kind == 'image':
        w, h = draw(st.integers(0, 6)), draw(st.integers(0, 6))
        enc = draw(st.sampled_from(['bgr8', 'rgb8', 'mono8', 'mono16', 'bgra8', 'yuv422', '']))
        step = draw(st.integers(0, 30))
        data = draw(st.binary(max_size=200))
        return Image(header=hdr, width=w, height=h, encoding=enc, step=step, data=data)
    if kind == 'compressed':
        jpeg = encode_compressed(np.full((8, 8, 3), 128, np.uint8), 'jpeg')
        data = bytearray(draw(st.one_of(st.binary(max_size=100), st.just(jpeg))))
        for pos, val in draw(st.lists(st.tuples(st.integers(0, 400), st.integers(0, 255)), max_size=5)):
            if data:
                data[pos % len(data)] = val
        return CompressedImage(header=hdr, format=draw(st.sampled_from(['jpeg', 'png', '', 'compressedDepth'])),
                               data=bytes(data))
    boxes = draw(st.lists(st.tuples(_floats, _floats, _floats, _floats), max_size=4))
    if kind == 'groups':
        return GroupArray(header=hdr, method='x', groups=[
            GroupMsg(id=draw(st.integers(-5, 5)), box=ImageBox(x=x, y=y, width=w, height=h),
                     member_ids=draw(st.lists(st.integers(-3, 5), max_size=4)), zone=draw(st.integers(-2, 9)))
            for x, y, w, h in boxes])
    return PedestrianArray(header=hdr, pedestrians=[
        Pedestrian(id=j, box=ImageBox(x=x, y=y, width=w, height=h)) for j, (x, y, w, h) in enumerate(boxes)])


_EXAMPLES: list[int] = []


@pytest.fixture(scope='module')
def fuzz_node() -> Iterator[Running]:
    r = Running(DOMAIN + 1, {'tracker': 'kcf', 'keyframe_interval': '3', 'track_individuals': 'true',
                             'max_latency': '0.0', 'keyframe_wait_timeout': '0.0', 'buffer_size': '4'})
    yield r
    r.close()


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(msgs=st.lists(bad_messages(), min_size=1, max_size=4), valid_at=st.floats(1.0, 3e9))
def test_random_and_mutated_messages_never_escape_and_the_next_image_is_answered(
        fuzz_node: Running, msgs: list[Any], valid_at: float) -> None:
    node = fuzz_node.node
    callbacks = {Image: node._on_image, CompressedImage: node._on_image, GroupArray: node._on_keyframe_groups,
                 PedestrianArray: node._on_pedestrians}
    for msg in msgs:
        callbacks[type(msg)](msg)  # an exception here escapes the callback: the test fails
    _EXAMPLES.append(1)  # a stamp of its own: an equal stamp is a duplicate (refused), earlier a reset
    stamp = round(valid_at, 3) + 1e-4 * (len(_EXAMPLES) % 7 + 1)
    node._on_keyframe_groups(groups(stamp))  # groups for the valid image (before it: kept until it comes)
    assert node.wait_idle(10.0)
    before = len(fuzz_node.out)
    node._on_image(image(stamp))
    assert node.wait_idle(10.0)
    node._publish(node._tracker.release_pending())
    answered = [m for m, _ in fuzz_node.out[before:] if math.isclose(sec(m.header), stamp, abs_tol=1e-6)]
    assert len(answered) == 1
    assert node.counts.callback_errors == 0


# ---------------------------------------------------------------------------------------------- over DDS

def test_the_tracker_reports_counts_and_lag_on_diagnostics(processes: Processes) -> None:
    proc = processes.start(
        [str(VENV_BIN / 'tracker_node'), '--ros-args', '-p', 'qos_reliability:=reliable', '-p', 'tracker:=kcf',
         '-p', 'keyframe_interval:=0', '-p', 'diagnostics_period:=0.3'], ros_env(DOMAIN + 2))
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN + 2)
    own = rclpy.create_node('tracker_diag_test', context=context)
    ex = rclpy.executors.SingleThreadedExecutor(context=context)
    ex.add_node(own)
    try:
        reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        pub = own.create_publisher(Image, '/camera/image_raw', reliable)
        received: list[GroupArray] = []
        diags: list[DiagnosticArray] = []
        own.create_subscription(GroupArray, '/pedestrian_groups', received.append, reliable)
        own.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)

        def spin_until(cond: Callable[[], bool], timeout: float) -> bool:
            end = time.monotonic() + timeout
            while time.monotonic() < end and not cond():
                ex.spin_once(timeout_sec=0.05)
            return cond()

        assert spin_until(lambda: pub.get_subscription_count() >= 1 and bool(diags), 60.0), 'node not up'
        time.sleep(0.5)
        for i in range(6):
            msg = image(100.0 + 0.1 * i)
            if i == 2:
                msg.data = msg.data[:-5]  # undecodable: counted as skipped
            pub.publish(msg)
        pub.publish(image(50.0))  # back in time: reset, answered

        def last() -> dict[str, str]:
            status = [s for s in diags[-1].status if s.name == '/tracker_node: tracking']
            return {kv.key: kv.value for kv in status[0].values} if status else {}

        assert spin_until(lambda: last().get('images_received') == '7' and last().get('published_frames') == '6',
                          30.0), last()
        values = last()
        assert values['skipped_frames'] == '1' and values['dropped_images'] == '1'
        assert values['time_resets'] == '1' and values['callback_errors'] == '0'
        assert float(values['lag_ms']) >= 0.0 and float(values['latency_ms_p95']) >= 0.0
        assert len(received) == 6
        status = next(s for s in diags[-1].status if s.name == '/tracker_node: tracking')
        assert status.level == DiagnosticStatus.WARN and 'skipped_frames 1' in status.message  # with the reason
    finally:
        ex.shutdown()
        own.destroy_node()
        rclpy.try_shutdown(context=context)
    assert proc.poll() is None


@pytest.mark.parametrize('param, value', [('max_latency', 'nan'), ('max_latency', 'inf'),
                                          ('keyframe_wait_timeout', 'nan'), ('diagnostics_period', '0.0'),
                                          ('scale', 'nan'), ('overload_policy', 'later'), ('max_queue', '0'),
                                          ('catchup_frames', '-1'), ('member_weight', 'inf')])
def test_bad_parameters_are_refused_at_start_up(processes: Processes, param: str, value: str) -> None:
    proc = processes.start([str(VENV_BIN / 'tracker_node'), '--ros-args', '-p', f'{param}:={value}'],
                           ros_env(DOMAIN + 3))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1 and f'tracker_node: error: {param}' in err, err
