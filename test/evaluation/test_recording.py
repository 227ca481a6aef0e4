"""Tests of zone_group_ros.evaluation.recording.read_frames: a recording made by another publisher (any
``keyframe_age_sec``, stamps far in the future) is read, never raised on."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from zone_group_ros.bags.writer import BagWriter
from zone_group_ros.evaluation.recording import read_recording

rclpy = pytest.importorskip('rclpy')
from rclpy.serialization import serialize_message  # noqa: E402
from zone_group_msgs.msg import Group, GroupArray, ImageBox  # noqa: E402

FPS = 10.0


def _record(path: Path, age: float, sec: int) -> None:
    with BagWriter(path) as bag:
        bag.add_topic('/pedestrian_groups', 'zone_group_msgs/msg/GroupArray')
        bag.add_topic('/pedestrians', 'zone_group_msgs/msg/PedestrianArray')  # the recorder's topics, this one empty
        g = Group(id=3, box=ImageBox(x=1.0, y=2.0, width=3.0, height=4.0), member_ids=[7])
        # lost_group_ids not empty: rosbags cannot read an empty uint64[] after the groups (see test_velocity_summary)
        msg = GroupArray(groups=[g], lost_group_ids=[99], keyframe_age_sec=age)
        msg.header.stamp.sec = sec
        bag.write('/pedestrian_groups', 1, serialize_message(msg))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(age=st.floats(allow_nan=True, allow_infinity=True), sec=st.integers(0, 2**31 - 1))
@example(age=1e300, sec=1700000000)  # finite, but not in nanoseconds: overflowed read_frames
@example(age=-2.5, sec=0)
def test_any_keyframe_age_and_stamp_is_read(age: float, sec: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        _record(Path(tmp) / 'rec', age, sec)
        outputs, detections, methods = read_recording(Path(tmp) / 'rec', FPS, 1)
    assert len(outputs) == 1 and not detections and not methods
    frame = outputs[0]
    assert frame.frame == 1 + round(sec * FPS)
    # the keyframe a frame carries is the frame of its stamp less the age, when that is a time at all
    if math.isfinite(age) and abs(age) < 1e9:
        assert frame.ref_frame is not None and abs(frame.ref_frame - (1 + round((sec - age) * FPS))) <= 1
    elif not math.isfinite(age):
        assert frame.ref_frame is None
