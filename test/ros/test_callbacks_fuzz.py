"""Property-based tests of every message callback of the grouping and detector nodes (issue 13).

The real nodes are built in this process (rclpy on a private ROS_DOMAIN_ID: this file owns 230) and their
real subscription callbacks (the guarded ones rclpy calls) are fed random and mutated messages by hypothesis.
Invariants: no exception escapes; each input is handled *by design* (answered, dropped with a count), not by the
last-resort guard (``callback_errors`` stays 0); and right after any input, a valid message gets its correct
answer. The node's publisher is wrapped so that the test sees what it publishes. Garbage CDR never reaches a
callback (the middleware drops a sample it cannot deserialize, see docs/robustness.md), so messages here are
well-formed objects with hostile *values*.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from sensor_msgs.msg import CompressedImage, Image  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from zone_group_msgs.msg import ImageBox, PedestrianArray  # noqa: E402
from zone_group_msgs.msg import Pedestrian as PedestrianMsg  # noqa: E402

from zone_group_ros.sensors.images import SUPPORTED_ENCODINGS, encode_compressed  # noqa: E402

DOMAIN = 230  # this file uses 230 (Fast DDS refuses ids above 232)
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))

# ---------------------------------------------------------------------------------------------------- helpers


class Capture:
    """Stands in for a node's publisher: records what is published, then publishes it for real."""

    def __init__(self, real: Any) -> None:
        self.real = real
        self.messages: list[Any] = []

    def publish(self, msg: Any) -> None:
        self.messages.append(msg)
        self.real.publish(msg)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.real, name)


def callback(node: Any, topic: str) -> Any:
    """The callback rclpy runs for ``topic`` (the guarded wrapper the node registered)."""
    for sub in node.subscriptions:
        if sub.topic_name == topic:
            return sub.callback
    raise AssertionError(f'{node.get_name()} subscribes no {topic}')


@pytest.fixture
def ros(request: pytest.FixtureRequest) -> Iterator[None]:
    """The default rclpy context on this file's domain, with the node parameters the test names."""
    args = ['--ros-args', *[a for p in getattr(request, 'param', []) for a in ('-p', p)]]
    rclpy.init(args=['test', *args], domain_id=DOMAIN)
    try:
        yield
    finally:
        rclpy.try_shutdown()


def header(sec: int, nanosec: int = 0, frame_id: str = 'camera') -> Header:
    h = Header(frame_id=frame_id)
    h.stamp.sec, h.stamp.nanosec = sec, nanosec
    return h


# Values that break arithmetic: NaN, inf, overflowing sums, subnormals, the 2**52 bound and its neighbours.
HOSTILE = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 2.0 ** 52, -(2.0 ** 52), 2.0 ** 53,
                           5e-324, 0.0, -0.0, -1.0, 1.0, 0.5])
FLOAT64 = st.one_of(HOSTILE, st.floats(allow_nan=True, allow_infinity=True))
FLOAT32 = st.floats(width=32, allow_nan=True, allow_infinity=True)
INT64 = st.integers(-2 ** 63, 2 ** 63 - 1)
UINT32 = st.one_of(st.integers(0, 2 ** 32 - 1), st.integers(0, 4000))
TEXT = st.text(max_size=12)


@st.composite
def pedestrian_msgs(draw: st.DrawFn) -> PedestrianMsg:
    kind = draw(st.sampled_from(['plausible', 'plausible', 'hostile', 'huge']))
    if kind == 'plausible':
        box = ImageBox(x=draw(st.floats(-100, 2000)), y=draw(st.floats(-100, 1200)),
                       width=draw(st.floats(1, 300)), height=draw(st.floats(1, 600)))
    elif kind == 'hostile':
        box = ImageBox(x=draw(FLOAT64), y=draw(FLOAT64), width=draw(FLOAT64), height=draw(FLOAT64))
    else:  # finite fields whose sums, squares or means overflow (y = h = 1e308), or just beyond the bound
        big = st.floats(1e300, 1.7e308) | st.sampled_from([1e308, 2.0 ** 52, 2.0 ** 53, 1e200])
        box = ImageBox(x=draw(big | st.floats(-1.7e308, -1e300) | st.floats(0, 2000)), y=draw(big | st.floats(0, 1000)),
                       width=draw(big | st.floats(1, 300)), height=draw(big | st.floats(1, 600)))
    return PedestrianMsg(id=draw(INT64), box=box, score=draw(FLOAT32),
                         class_name=draw(st.sampled_from(['person', '1', '-1', 'Pedestrian', 'car']) | TEXT),
                         visibility=draw(FLOAT32), track_id=draw(INT64), velocity_x=draw(FLOAT64),
                         velocity_y=draw(FLOAT64))


@st.composite
def pedestrian_arrays(draw: st.DrawFn) -> PedestrianArray:
    return PedestrianArray(header=header(draw(st.integers(-2 ** 31, 2 ** 31 - 1)), draw(st.integers(0, 2 ** 32 - 1)),
                                         draw(TEXT)),
                           image_width=draw(UINT32), image_height=draw(UINT32),
                           pedestrians=draw(st.lists(pedestrian_msgs(), max_size=12)),
                           ground_frame_id=draw(TEXT))


def two_groups(sec: int) -> PedestrianArray:
    """A valid message with a known answer: two pairs far apart at the bottom of a 1920x1080 image."""
    feet = [(1, 300.0), (2, 380.0), (3, 1500.0), (4, 1580.0)]
    people = [PedestrianMsg(id=i, box=ImageBox(x=x - 30, y=850.0, width=60.0, height=150.0), score=1.0,
                            class_name='person', visibility=1.0) for i, x in feet]
    return PedestrianArray(header=header(sec, 5), image_width=1920, image_height=1080, pedestrians=people)


# ---------------------------------------------------------------------------------------------- grouping node


@pytest.fixture
def grouping(ros: None) -> Iterator[Any]:
    from zone_group_ros.ros.grouping_node import GroupingNode

    node = GroupingNode()
    node._pub = Capture(node._pub)
    try:
        yield node
    finally:
        node.destroy_node()


@pytest.mark.parametrize('method', ['z-dbscan', 'z-kmeans', 'kmeans', 'dbscan', 'grid'])
def test_grouping_callback_survives_any_pedestrian_array(grouping: Any, method: str) -> None:
    from rclpy.parameter import Parameter

    assert grouping.set_parameters([Parameter('method', value=method)])[0].successful
    on_pedestrians = callback(grouping, '/pedestrians')
    sent = [0]

    @SETTINGS
    @given(pedestrian_arrays())
    def check(msg: PedestrianArray) -> None:
        before = len(grouping._pub.messages)
        on_pedestrians(msg)
        sent[0] += 1
        assert grouping.callback_errors.total == 0, grouping.callback_errors.values()
        assert len(grouping._pub.messages) == before + 1  # one answer per input, even for garbage
        out = grouping._pub.messages[-1]
        assert out.header == msg.header
        kept = {p.id for p in msg.pedestrians}
        assert all(set(g.member_ids) <= kept for g in out.groups)
        assert all(math.isfinite(v) for g in out.groups for v in (g.box.x, g.box.y, g.box.width, g.box.height))
        on_pedestrians(two_groups(77))  # the next valid message gets its right answer
        answer = grouping._pub.messages[-1]
        assert answer.header.stamp.sec == 77
        assert sorted(tuple(g.member_ids) for g in answer.groups) == [(1, 2), (3, 4)] or method in (
            'kmeans', 'grid', 'z-kmeans')  # these may split the pairs differently; they must still answer
        assert sorted(m for g in answer.groups for m in g.member_ids) == [1, 2, 3, 4]

    check()
    assert grouping.messages_in == 2 * sent[0]


def test_overflowing_boxes_are_dropped_and_counted(grouping: Any) -> None:
    """Issue 13 item 1: each field finite, their sums not (y = h = 1e308; x = 1e308 with a huge width)."""
    on_pedestrians = callback(grouping, '/pedestrians')
    msg = two_groups(5)
    msg.pedestrians.append(PedestrianMsg(id=9, box=ImageBox(x=100.0, y=1e308, width=10.0, height=1e308),
                                         class_name='person', score=1.0))
    msg.pedestrians.append(PedestrianMsg(id=10, box=ImageBox(x=1.7e308, y=900.0, width=1.7e308, height=50.0),
                                         class_name='person', score=1.0))
    for method in ('z-dbscan', 'kmeans'):
        grouping._params = grouping._params.__class__.from_mapping({'method': method})
        on_pedestrians(msg)
        out = grouping._pub.messages[-1]
        assert sorted(m for g in out.groups for m in g.member_ids) == [1, 2, 3, 4]
    assert grouping.dropped_pedestrians == 4
    assert grouping.callback_errors.total == 0


def test_an_unexpected_error_is_counted_reported_and_the_node_goes_on(grouping: Any,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """The guard: a bug in the grouping (here a RuntimeError) is logged and counted, the input still gets an
    (empty) answer, /diagnostics says so, and the next message is grouped normally."""
    import zone_group_ros.ros.grouping_node as module

    on_pedestrians = callback(grouping, '/pedestrians')
    real = module.group_frame
    monkeypatch.setattr(module, 'group_frame', lambda *a, **k: (_ for _ in ()).throw(RuntimeError('boom')))
    on_pedestrians(two_groups(1))  # must not raise
    assert grouping.callback_errors.values()['callback_errors.pedestrians'] == '1'
    assert grouping._pub.messages[-1].groups == [] and grouping._pub.messages[-1].header.stamp.sec == 1
    grouping._diag_pub = Capture(grouping._diag_pub)
    grouping._report()
    reports = grouping._diag_pub.messages
    status = reports[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert values['callback_errors'] == '1' and status.level == status.WARN
    monkeypatch.setattr(module, 'group_frame', real)
    on_pedestrians(two_groups(2))
    assert len(grouping._pub.messages[-1].groups) == 2


@pytest.mark.parametrize('ros', [['image_width:=0', 'image_height:=0']], indirect=True)
def test_grouping_without_an_image_size_answers_empty(grouping: Any) -> None:
    """grid and the far-away filter need the image size: unknown in message and parameters -> an empty
    answer with a warning, counted as failed, never an exception."""
    on_pedestrians = callback(grouping, '/pedestrians')
    msg = two_groups(3)
    msg.image_width = msg.image_height = 0
    on_pedestrians(msg)
    assert grouping._pub.messages[-1].groups == [] and grouping.failed_messages == 1
    assert grouping.callback_errors.total == 0


# ---------------------------------------------------------------------------------------------- detector node


@pytest.fixture
def detector(ros: None) -> Iterator[Any]:
    from zone_group_ros.ros.detector_node import DetectorNode

    node = DetectorNode()
    node._pub = Capture(node._pub)
    try:
        yield node
    finally:
        node.destroy_node()


def valid_image(sec: int) -> Image:
    img = Image(header=header(sec, 1), height=4, width=6, encoding='bgr8', step=18, is_bigendian=0)
    img.data = bytes(range(72))
    return img


def truth(sec: int) -> PedestrianArray:
    msg = two_groups(sec)
    msg.header = header(sec, 1)
    return msg


@st.composite
def raw_images(draw: st.DrawFn) -> Image:
    encoding = draw(st.sampled_from(SUPPORTED_ENCODINGS) | st.sampled_from(['', 'yuv422', 'bgr16', '32FC1']) | TEXT)
    width, height = draw(st.integers(0, 12) | UINT32), draw(st.integers(0, 12) | UINT32)
    msg = Image(header=header(draw(st.integers(0, 1000))), width=width, height=height, encoding=encoding,
                step=draw(st.integers(0, 60) | UINT32), is_bigendian=draw(st.integers(0, 255)))
    if draw(st.booleans()) and width * height <= 144:  # the right length for the declared step, mostly
        msg.step = msg.step if msg.step <= 60 else width * 3
        msg.data = draw(st.binary(min_size=msg.step * height, max_size=msg.step * height))
    else:
        msg.data = draw(st.binary(max_size=300))
    return msg


JPEG = encode_compressed(np.full((16, 24, 3), 90, np.uint8), 'jpeg')
PNG = encode_compressed(np.full((16, 24, 3), 90, np.uint8), 'png')


@st.composite
def compressed_images(draw: st.DrawFn) -> CompressedImage:
    base = bytearray(draw(st.sampled_from([JPEG, PNG, b''])))
    for _ in range(draw(st.integers(0, 6))):  # mutate: flip, cut, insert
        kind = draw(st.sampled_from(['flip', 'cut', 'insert']))
        at = draw(st.integers(0, max(0, len(base) - 1)))
        if kind == 'flip' and base:
            base[at] ^= 1 << draw(st.integers(0, 7))
        elif kind == 'cut':
            base = base[:at]
        else:
            base[at:at] = draw(st.binary(max_size=8))
    data = bytes(base) if draw(st.booleans()) else draw(st.binary(max_size=200))
    fmt = draw(st.sampled_from(['jpeg', 'png', 'rgb8; jpeg compressed bgr8', '16UC1; compressedDepth', '']) | TEXT)
    return CompressedImage(header=header(draw(st.integers(0, 1000))), format=fmt, data=data)


DETECTOR_GT = ['backend:=ground_truth', 'keyframe_interval:=1', 'ground_truth_wait:=5.0']


@pytest.mark.parametrize('ros', [DETECTOR_GT], indirect=True)
def test_detector_image_callback_survives_any_raw_image(detector: Any) -> None:
    on_image = callback(detector, '/camera/image_raw')
    on_truth = callback(detector, '/ground_truth/pedestrians')
    sec = [5000]

    @SETTINGS
    @given(raw_images())
    def check(msg: Image) -> None:
        frames, dropped = detector._frames, detector._dropped
        on_image(msg)
        assert detector.callback_errors.total == 0, detector.callback_errors.values()
        assert (detector._frames - frames) + (detector._dropped - dropped) == 1  # a frame, or a counted drop
        sec[0] += 1
        before = len(detector._pub.messages)
        on_truth(truth(sec[0]))
        on_image(valid_image(sec[0]))  # the next valid keyframe is answered with its truth
        out = detector._pub.messages[before:]
        assert [m.header.stamp.sec for m in out] == [sec[0]]
        assert (out[0].image_width, out[0].image_height) == (6, 4) and len(out[0].pedestrians) == 4

    check()


@pytest.mark.parametrize('ros', [[*DETECTOR_GT, 'input_type:=compressed']], indirect=True)
def test_detector_image_callback_survives_any_compressed_image(detector: Any) -> None:
    on_image = callback(detector, '/camera/image_raw/compressed')
    on_truth = callback(detector, '/ground_truth/pedestrians')
    sec = [6000]

    @SETTINGS
    @given(compressed_images())
    def check(msg: CompressedImage) -> None:
        frames, dropped, errors = detector._frames, detector._dropped, detector.callback_errors.total
        on_image(msg)
        # cv2.imdecode raising (not returning None) on hostile headers is issue 13 item 5, fixed in images.py by
        # the tracker's helper; until then the guard catches it: counted either way, never lost.
        handled = (detector._frames - frames) + (detector._dropped - dropped)
        assert handled + (detector.callback_errors.total - errors) == 1
        sec[0] += 1
        before = len(detector._pub.messages)
        on_truth(truth(sec[0]))
        good = CompressedImage(header=header(sec[0], 1), format='jpeg', data=JPEG)
        on_image(good)
        assert [m.header.stamp.sec for m in detector._pub.messages[before:]] == [sec[0]]

    check()


@pytest.mark.parametrize('ros', [DETECTOR_GT], indirect=True)
def test_detector_truth_callback_survives_any_pedestrian_array(detector: Any) -> None:
    on_image = callback(detector, '/camera/image_raw')
    on_truth = callback(detector, '/ground_truth/pedestrians')
    sec = [7000]

    @SETTINGS
    @given(pedestrian_arrays())
    def check(msg: PedestrianArray) -> None:
        on_truth(msg)
        assert detector.callback_errors.total == 0, detector.callback_errors.values()
        sec[0] += 1
        before = len(detector._pub.messages)
        on_image(valid_image(sec[0]))
        on_truth(truth(sec[0]))
        assert [m.header.stamp.sec for m in detector._pub.messages[before:]][-1:] == [sec[0]]

    check()


@pytest.mark.parametrize('ros', [['backend:=hog', 'keyframe_interval:=1']], indirect=True)
def test_detector_worker_survives_a_failing_detection(detector: Any) -> None:
    """The detection thread used to die on any exception but a ZoneGroupError (all detection stopped)."""
    on_image = callback(detector, '/camera/image_raw')
    real = detector._detector.detect
    calls = [0]

    def flaky(image: np.ndarray) -> Any:
        calls[0] += 1
        if calls[0] == 1:
            raise RuntimeError('a bug in a backend')
        return real(image)

    detector._detector.detect = flaky
    on_image(valid_image(1))
    deadline = time.monotonic() + 30
    while detector.callback_errors.total == 0 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert detector.callback_errors.values()['callback_errors.detection'] == '1'
    on_image(valid_image(2))
    while not detector._pub.messages and time.monotonic() < deadline:
        time.sleep(0.02)
    assert [m.header.stamp.sec for m in detector._pub.messages] == [2]
    assert detector._detect_failures == 1
