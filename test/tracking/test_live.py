"""Tests of zone_group_ros.tracking.live: state before the first keyframe, late keyframe flag, coasting."""

from __future__ import annotations

import pytest

from zone_group_ros.tracking.config import GroupSource, TrackedFrame, TrackedGroup
from zone_group_ros.tracking.live import STATE_KEYFRAME_LATE, STATE_NO_KEYFRAME_YET, STATE_OK, LiveOutput
from zone_group_ros.types import Box, Group


def tg(gid: int, x: float, source: GroupSource = GroupSource.TRACKED, vx: float = 30.0) -> TrackedGroup:
    return TrackedGroup(Group(gid, Box(x, 50.0, 20.0, 40.0), (1, 2), 0), source, 3, 0.1, (vx, 0.0))


def frame(i: int, groups: tuple[TrackedGroup, ...] = (), keyframe: bool = False,
          lost: tuple[int, ...] = ()) -> TrackedFrame:
    return TrackedFrame(stamp=i / 30.0, index=i, keyframe=keyframe, method='kmeans' if groups else '',
                        groups=groups, lost_ids=lost, image_width=320, image_height=240)


def test_no_keyframe_yet_then_ok_with_keyframe_age() -> None:
    live = LiveOutput()
    out = live.process(frame(0))
    assert out.state == STATE_NO_KEYFRAME_YET and out.keyframe_age == 0.0
    out = live.process(frame(1, (tg(0, 10.0, GroupSource.DETECTED),), keyframe=True))
    assert out.state == STATE_OK and out.keyframe_age == 0.0 and out.reanchored
    out = live.process(frame(4, (tg(0, 11.0),)), late=True)
    assert out.state == STATE_KEYFRAME_LATE and out.keyframe_age == pytest.approx(3 / 30.0)


def test_groups_applied_after_their_keyframe_went_out_flag_the_next_frame() -> None:
    live = LiveOutput()
    live.process(frame(0))
    live.applied(0.0, [])  # keyframe 0 was published before its groups came; nothing returned for it
    out = live.process(frame(3, (tg(0, 10.0),)))
    assert out.frame.keyframe and [g.source for g in out.frame.groups] == [GroupSource.DETECTED]
    assert out.keyframe_age == pytest.approx(0.1) and out.reanchored and live.late_keyframes_flagged == 1
    out = live.process(frame(4, (tg(0, 11.0),)))
    assert not out.frame.keyframe and out.frame.groups[0].source is GroupSource.TRACKED


def test_groups_applied_on_time_flag_nothing_more() -> None:
    live = LiveOutput()
    kf = frame(0, (tg(0, 10.0, GroupSource.DETECTED),), keyframe=True)
    live.applied(0.0, [kf])
    live.process(kf)
    assert not live.process(frame(1, (tg(0, 11.0),))).frame.keyframe


def test_lost_group_is_coasted_with_its_velocity_up_to_the_limit() -> None:
    live = LiveOutput(max_coast_frames=2)
    live.process(frame(0, (tg(0, 10.0, GroupSource.DETECTED), tg(1, 100.0, GroupSource.DETECTED)), keyframe=True))
    out = live.process(frame(1, (tg(0, 11.0),), lost=(1,)))
    coasted = [g for g in out.frame.groups if g.group.id == 1]
    assert coasted and coasted[0].source is GroupSource.COASTED and out.coasted_frames == {1: 1}
    assert coasted[0].group.box.x == pytest.approx(100.0 + 30.0 / 30.0) and out.frame.lost_ids == ()
    out = live.process(frame(2, (tg(0, 12.0),)))
    assert out.coasted_frames == {1: 2}
    out = live.process(frame(3, (tg(0, 13.0),)))
    assert [g.group.id for g in out.frame.groups] == [0] and out.coasted_frames == {}
    assert live.coasted_groups == 2


def test_keyframe_ends_coasting_and_no_coasting_when_off() -> None:
    live = LiveOutput(max_coast_frames=5)
    live.process(frame(0, (tg(0, 10.0, GroupSource.DETECTED), tg(1, 100.0, GroupSource.DETECTED)), keyframe=True))
    live.process(frame(1, (tg(0, 11.0),)))
    out = live.process(frame(10, (tg(0, 20.0, GroupSource.DETECTED),), keyframe=True))
    assert [g.group.id for g in out.frame.groups] == [0]
    off = LiveOutput(max_coast_frames=0)
    off.process(frame(0, (tg(0, 10.0, GroupSource.DETECTED), tg(1, 100.0, GroupSource.DETECTED)), keyframe=True))
    assert [g.group.id for g in off.process(frame(1, (tg(0, 11.0),))).frame.groups] == [0]


def test_overload_coasting_counts_consecutive_frames_and_leaving_the_image_stops() -> None:
    live = LiveOutput(max_coast_frames=50)
    live.process(frame(0, (tg(0, 10.0, GroupSource.DETECTED),), keyframe=True))
    live.process(frame(1, (tg(0, 10.0, GroupSource.COASTED),)))
    assert live.process(frame(2, (tg(0, 10.0, GroupSource.COASTED),))).coasted_frames == {0: 2}
    assert live.process(frame(3, (tg(0, 11.0),))).coasted_frames == {}
    fast = LiveOutput()
    fast.process(frame(0, (tg(0, 300.0, GroupSource.DETECTED, vx=3000.0),), keyframe=True))
    assert fast.process(frame(5)).frame.groups == ()
    with pytest.raises(ValueError, match='max_coast_frames'):
        LiveOutput(-1)
