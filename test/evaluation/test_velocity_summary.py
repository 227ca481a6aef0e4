"""Tests of zone_group_ros.evaluation.velocity: the velocity block of summary.json against a known walk."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

from zone_group_ros.bags.writer import BagWriter
from zone_group_ros.evaluation.velocity import velocity_summary
from zone_group_ros.types import Box, Frame, Pedestrian

rclpy = pytest.importorskip('rclpy')
from rclpy.serialization import serialize_message  # noqa: E402
from zone_group_msgs.msg import Group, GroupArray, ImageBox  # noqa: E402

F, CX, CY, FPS = 500.0, 480.0, 270.0, 10.0


def person_box(x: float, z: float) -> Box:
    """The box of a 1.7 m person standing at (x right, z forward) before a level camera 1.5 m high."""
    u, v, h = CX + F * x / z, CY + F * 1.5 / z, F * 1.7 / z
    return Box(u - 0.25 * F / z, v - h, 0.5 * F / z, h)


def test_valid_velocities_are_scored_against_the_true_walk(tmp_path: Path) -> None:
    calib = tmp_path / 'calib.txt'
    calib.write_text(f'P2: {F} 0 {CX} 0 0 {F} {CY} 0 0 0 1 0\n')
    frames = range(20)
    walk = {f: (-2.0 + 1.0 * f / FPS, 10.0) for f in frames}  # 1 m/s to the right, 10 m away
    seq = SimpleNamespace(boxes={f: Frame(f, [Pedestrian(7, person_box(*walk[f]))], 960, 540) for f in frames},
                          frame_rate=FPS, first_frame=0, calib_path=calib, width=960, height=540)
    labels = {f: {7: 0} for f in frames}
    record = tmp_path / 'record'
    with BagWriter(record) as bag:
        bag.add_topic('/pedestrian_groups', 'zone_group_msgs/msg/GroupArray')
        for f in frames:
            b = person_box(*walk[f])
            g = Group(id=3, box=ImageBox(x=b.x, y=b.y, width=b.w, height=b.h), member_ids=[7])
            g.ground.valid = True
            if f >= 5:  # valid from frame 5: the truth on 5-14, 8 m/s (implausible) on 15-19
                g.ground.velocity_valid = True
                g.ground.velocity.x = 1.0 if f < 15 else 8.0 if f < 19 else float('nan')  # 19: not a number
                g.ground.velocity.z = 0.3 if f < 13 else 0.0  # off by 0.3 m/s in range on 8 of the 15
            # lost_group_ids not empty: rosbags 0.11.9 cannot read an rclpy GroupArray whose groups are followed by
            # an empty uint64[] (Fast CDR pads the empty sequence to 8 bytes, rosbags does not)
            msg = GroupArray(groups=[g], lost_group_ids=[99])
            msg.header.stamp.sec, msg.header.stamp.nanosec = int(f / FPS), int(round((f / FPS % 1) * 1e9))
            bag.write('/pedestrian_groups', int(f / FPS * 1e9), serialize_message(msg))
    v = velocity_summary(seq, labels, record)
    assert v['published'] == 20 and v['valid'] == 15 and v['frac_valid'] == 0.75
    assert v['max_valid_mps'] == 8.0 and v['valid_not_finite'] == 1   # the NaN is counted, not the fastest
    # truth needs 3 frames around each: all 15 valid ones are matched; the 10 right ones are within 0.5 m/s
    assert v['matched_to_truth'] == 15 and v['frac_within_0_5_mps'] == pytest.approx(10 / 15, abs=1e-4)
    # over the finite ones: lateral errors ten 0 and four 7 m/s; range errors eight 0.3 and six 0
    assert v['median_error_lateral_mps'] == 0.0 and v['median_error_range_mps'] == pytest.approx(0.3)


def test_no_camera_no_figures(tmp_path: Path) -> None:
    seq = SimpleNamespace(boxes={}, frame_rate=FPS, first_frame=0, calib_path=None, width=960, height=540)
    empty = velocity_summary(seq, {}, tmp_path / 'none')
    assert empty['frac_valid'] is None and empty['median_error_range_mps'] is None
