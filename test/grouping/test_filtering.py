"""Validation and object filtering (paper Section III.B) on hand-built frames."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.errors import InvalidBoxError, MissingImageSizeError
from zone_group_ros.grouping.filtering import (
    FilterRules,
    _all_valid,
    box_problem,
    filter_frame,
    keep_mask,
    split_valid,
    validate_frame,
)
from zone_group_ros.types import MAX_COORDINATE, Box, Frame, Pedestrian


def ped(pid: int, y2: float = 900.0, cls: str = 'person', score: float = 1.0, vis: float = -1.0,
        w: float = 40.0, h: float = 100.0) -> Pedestrian:
    return Pedestrian(pid, Box(100.0, y2 - h, w, h), score=score, class_name=cls, visibility=vis)


@pytest.mark.parametrize('box,reason', [
    (Box(math.nan, 0, 10, 10), 'x is nan'),
    (Box(0, math.inf, 10, 10), 'y is inf'),
    (Box(0, 0, -math.inf, 10), 'width is -inf'),
    (Box(0, 0, 0.0, 10), 'width 0.0 is not positive'),
    (Box(0, 0, 10, -2.0), 'height -2.0 is not positive'),
])
def test_box_problem_names_the_field(box: Box, reason: str) -> None:
    assert box_problem(Pedestrian(1, box)) == reason


def test_validate_frame_names_frame_row_and_id() -> None:
    frame = Frame(7, [ped(3), Pedestrian(17, Box(0, 0, 0.0, 5))])
    with pytest.raises(InvalidBoxError, match=r'^frame 7, row 1 \(id 17\): width 0.0 is not positive$'):
        validate_frame(frame)


_EDGES = (0.0, -0.0, 1e-300, -1.0, 5.0, MAX_COORDINATE, -MAX_COORDINATE, MAX_COORDINATE / 2, MAX_COORDINATE * 0.75,
          math.nextafter(MAX_COORDINATE, math.inf), 1e308, math.inf, -math.inf, math.nan)
_FIELD = st.one_of(st.sampled_from(_EDGES), st.floats(allow_nan=True, allow_infinity=True),
                   st.integers(-2 ** 60, 2 ** 60))


@settings(max_examples=400, deadline=None)
@given(st.lists(st.tuples(_FIELD, _FIELD, _FIELD, _FIELD), min_size=0, max_size=4))
def test_array_check_agrees_with_box_problem(fields: list[tuple[float, float, float, float]]) -> None:
    """The array test of validate_frame says 'all valid' exactly when Box.problem finds nothing in any box, on
    edge values (the 2**52 limit and its sums, inf, nan, huge ints): the message still comes from the method."""
    pedestrians = [Pedestrian(i, Box(*f)) for i, f in enumerate(fields)]
    assert _all_valid(pedestrians) == all(p.box.problem() is None for p in pedestrians)


def test_split_valid_keeps_good_rows_and_reports_bad_ones() -> None:
    frame = Frame(2, [ped(1), Pedestrian(2, Box(math.nan, 0, 1, 1)), ped(3)], 640, 480)
    kept, problems = split_valid(frame)
    assert kept.ids() == [1, 3]
    assert (kept.image_width, kept.image_height) == (640, 480)
    assert problems == ['frame 2, row 1 (id 2): x is nan']


def test_class_filter_is_exact_and_covers_coco_mot_kitti() -> None:
    # KITTI's 'Person' is a sitting person: it must not pass as COCO's 'person'.
    peds = [ped(1, cls='person'), ped(2, cls='Pedestrian'), ped(3, cls='1'), ped(4, cls='-1'), ped(5, cls='Car'),
            ped(6, cls='7'), ped(7, cls='DontCare'), ped(8, cls='Cyclist'), ped(9, cls='Person'),
            ped(10, cls='PEDESTRIAN')]
    assert keep_mask(peds, FilterRules(horizon_ratio=0.0), 0) == [True, True, True, True] + [False] * 6


def test_empty_class_list_keeps_every_class() -> None:
    assert keep_mask([ped(1, cls='Car')], FilterRules(pedestrian_classes=(), horizon_ratio=0.0), 0) == [True]


def test_consider_flag_drops_score_zero_only() -> None:
    peds = [ped(1, score=0.0), ped(2, score=1.0), ped(3, score=0.01), ped(4, score=-0.5)]
    assert keep_mask(peds, FilterRules(horizon_ratio=0.0), 0) == [False, True, True, True]
    assert keep_mask(peds, FilterRules(require_consider=False, horizon_ratio=0.0), 0) == [True] * 4


def test_min_visibility_keeps_unknown_visibility() -> None:
    peds = [ped(1, vis=0.1), ped(2, vis=0.25), ped(3, vis=0.9), ped(4, vis=-1.0)]
    assert keep_mask(peds, FilterRules(min_visibility=0.25, horizon_ratio=0.0), 0) == [False, True, True, True]


def test_horizon_drops_foot_lines_above_the_line() -> None:
    # 1080 high, ratio 0.5: the horizon is y = 540. A foot line exactly on it is kept.
    peds = [ped(1, y2=539.9), ped(2, y2=540.0), ped(3, y2=1000.0), ped(4, y2=100.0)]
    assert keep_mask(peds, FilterRules(horizon_ratio=0.5), 1080) == [False, True, True, False]
    frame = filter_frame(Frame(1, peds, 1920, 1080), FilterRules(horizon_ratio=0.5))
    assert frame.ids() == [2, 3]
    assert filter_frame(Frame(1, peds, 1920, 1080), FilterRules(horizon_ratio=0.0)).ids() == [1, 2, 3, 4]


def test_horizon_without_image_height_is_an_error() -> None:
    with pytest.raises(MissingImageSizeError, match=r'far-away filter \(horizon_ratio 0.5\) needs the image height'):
        keep_mask([ped(1)], FilterRules(horizon_ratio=0.5), 0)
    # Nothing to filter, nothing needed.
    assert keep_mask([], FilterRules(horizon_ratio=0.5), 0) == []
