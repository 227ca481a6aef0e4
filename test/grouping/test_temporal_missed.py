"""Tracks through misses (issue 20): a followed pedestrian the detector misses stays in its group for
``assoc_keep_missed`` keyframes, predicted from its velocity and flagged; off at 0; the parameter is checked."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.errors import ConfigError
from zone_group_ros.grouping.association import AssociationParams, Associator
from zone_group_ros.grouping.groups import GroupingParams
from zone_group_ros.grouping.temporal import TemporalGrouper
from zone_group_ros.types import Box, Frame, Pedestrian

H = 100.0
DT = 0.5
PARAMS = GroupingParams(method='temporal', horizon_ratio=0.0, pedestrian_classes=(), assoc_keep_missed=2)


def ped(pid: int, foot_x: float, foot_y: float, h: float = H) -> Pedestrian:
    return Pedestrian(pid, Box(foot_x - 0.2 * h, foot_y - h, 0.4 * h, h))


def trio(k: int, missing: tuple[int, ...] = ()) -> Frame:
    """Three people walking side by side at 40 px/s to the right (ids 1, 2, 3), one far away alone (id 9)."""
    x = 300.0 + 20.0 * k
    peds = [ped(pid, x + 45.0 * (pid - 1), 600.0) for pid in (1, 2, 3) if pid not in missing]
    peds.append(ped(9, 1700.0 - 10.0 * k, 900.0))
    return Frame(k, peds, 1920, 1080)


def test_a_missed_track_is_predicted_from_its_velocity_for_keep_missed_keyframes() -> None:
    assoc = Associator(AssociationParams(keep_missed=2))
    for k in range(3):
        assoc.update([ped(5, 100.0 + 30.0 * k, 500.0), ped(6, 900.0, 500.0 + 10.0 * k)], k * DT)
    assert assoc.missed(2 * DT).track_ids.size == 0        # nobody missed yet
    expected_ids = None
    for k, want in ((3, 1), (4, 2), (5, None)):
        assoc.update([ped(6, 900.0, 500.0 + 10.0 * k)], k * DT)
        missed = assoc.missed(k * DT)
        if want is None:                                    # beyond keep_missed: no longer reported
            assert missed.track_ids.size == 0
            continue
        assert missed.missed_keyframes.tolist() == [want]
        expected_ids = expected_ids or missed.track_ids.tolist()
        assert missed.track_ids.tolist() == expected_ids
        (p,) = missed.pedestrians
        assert p.id == 5 and p.score == 0.0
        assert p.box.foot == pytest.approx((100.0 + 30.0 * k, 500.0))   # 60 px/s kept over the miss
        assert p.box.h == pytest.approx(H)
        np.testing.assert_allclose(missed.velocities, [[60.0, 0.0]])


def test_a_track_seen_once_is_not_followed_and_zero_turns_it_off() -> None:
    for keep, seen_twice in ((2, False), (0, True)):
        assoc = Associator(AssociationParams(keep_missed=keep))
        assoc.update([ped(5, 100.0, 500.0)], 0.0)
        if seen_twice:
            assoc.update([ped(5, 130.0, 500.0)], DT)
        assoc.update([], 2 * DT)
        assert assoc.missed(2 * DT).track_ids.size == 0


def test_a_missed_member_stays_in_its_group_and_keeps_the_group_id() -> None:
    grouper = TemporalGrouper(PARAMS)
    results = [grouper.update(trio(k), k * DT) for k in range(6)]
    before = results[-1].grouping
    gid = before.label_map()[1]
    assert before.label_map()[2] == gid == before.label_map()[3]
    missed = grouper.update(trio(6, missing=(2,)), 6 * DT)
    groups = {g.id: g for g in missed.grouping.groups}
    assert set(groups[gid].member_ids) == {1, 2, 3}
    assert missed.predicted_members == {gid: (2,)}
    assert missed.missed.missed_keyframes.tolist() == [1]
    assert 2 not in missed.grouping.label_map()          # the detections alone are what was seen
    assert missed.missed.pedestrians[0].box.foot[0] == pytest.approx(300.0 + 20.0 * 6 + 45.0, abs=1.0)
    back = grouper.update(trio(7), 7 * DT)
    assert back.grouping.label_map()[2] == gid and back.predicted_members == {}
    # the lone walker is never given a predicted companion
    assert all(9 not in g.member_ids or len(g.member_ids) == 1 for g in missed.grouping.groups)


def test_without_keep_missed_the_member_drops_out() -> None:
    grouper = TemporalGrouper(replace(PARAMS, assoc_keep_missed=0))
    for k in range(6):
        grouper.update(trio(k), k * DT)
    missed = grouper.update(trio(6, missing=(2,)), 6 * DT)
    assert missed.predicted_members == {} and missed.missed.track_ids.size == 0
    assert all(2 not in g.member_ids for g in missed.grouping.groups)


def test_a_track_that_walks_out_of_the_image_is_not_kept() -> None:
    grouper = TemporalGrouper(PARAMS)
    for k in range(6):   # the pair's right member reaches x = 1915 at k = 5, walking 40 px/s to the right
        grouper.update(Frame(k, [ped(1, 1770.0 + 20.0 * k, 600.0), ped(2, 1815.0 + 20.0 * k, 600.0)],
                             1920, 1080), k * DT)
    gone = grouper.update(Frame(6, [ped(1, 1770.0 + 20.0 * 6, 600.0)], 1920, 1080), 6 * DT)
    assert gone.missed.track_ids.size == 0 and gone.predicted_members == {}
    inside = TemporalGrouper(PARAMS)   # the same scene 600 px further left: kept
    for k in range(6):
        inside.update(Frame(k, [ped(1, 1170.0 + 20.0 * k, 600.0), ped(2, 1215.0 + 20.0 * k, 600.0)], 1920, 1080),
                      k * DT)
    kept = inside.update(Frame(6, [ped(1, 1170.0 + 20.0 * 6, 600.0)], 1920, 1080), 6 * DT)
    assert kept.missed.track_ids.size == 1


def test_a_prediction_never_takes_the_id_of_a_detection() -> None:
    grouper = TemporalGrouper(PARAMS)
    for k in range(6):
        grouper.update(trio(k), k * DT)
    # person 2 is missed and a new detection far away carries id 2 (a detector numbering per image)
    f = trio(6, missing=(2,))
    f.pedestrians.append(ped(2, 1000.0, 300.0))
    result = grouper.update(f, 6 * DT)
    (pred,) = result.missed.pedestrians
    assert pred.id == -1 - int(result.missed.track_ids[0])
    ids = [m for g in result.grouping.groups for m in g.member_ids]
    assert len(ids) == len(set(ids))


@given(st.one_of(st.integers(max_value=-1), st.integers(min_value=1001), st.floats(), st.booleans()))
@settings(max_examples=30, deadline=None)
def test_keep_missed_is_checked(value: object) -> None:
    with pytest.raises(ConfigError, match='assoc_keep_missed'):
        GroupingParams.from_mapping({'assoc_keep_missed': value})
