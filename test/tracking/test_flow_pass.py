"""Tests of zone_group_ros.tracking.flow_pass: the one-pass median flow (every box of a frame in one LK pass)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_flow_tracker import H, W, close, texture, warp

from zone_group_ros.errors import TrackingError
from zone_group_ros.tracking.flow_pass import FlowPass, PassMember, PassParams, _nanmedian, update_trackers
from zone_group_ros.tracking.group_tracker import GroupTracker, TrackingConfig
from zone_group_ros.tracking.visual import TrackerMaker, make_tracker
from zone_group_ros.types import Box, Group

BOXES = [Box(40.0, 40.0, 80.0, 110.0), Box(200.0, 60.0, 60.0, 90.0), Box(330.0, 150.0, 100.0, 120.0)]


def started(image: np.ndarray, boxes: list[Box], flow_pass: FlowPass | None = None) -> list[PassMember]:
    fp = flow_pass if flow_pass is not None else FlowPass()
    members = [fp.member() for _ in boxes]
    for m, b in zip(members, boxes, strict=True):
        m.init(image, b)
    return members


@pytest.mark.parametrize(('tx', 'ty'), [(3.5, -2.25), (-7.0, 4.0), (0.0, 0.0), (12.0, 9.0)])
def test_every_box_of_a_shifted_texture_moves_by_the_shift_in_one_pass(tx: float, ty: float) -> None:
    base = texture(1)
    fp = FlowPass()
    members = started(base, BOXES, fp)
    out = fp.update(members, warp(base, tx=tx, ty=ty))
    assert fp.passes == 1  # three boxes, one forward and one backward LK call
    for b, o in zip(BOXES, out, strict=True):
        assert o is not None
        assert close(o, Box(b.x + tx, b.y + ty, b.w, b.h), 0.5), (b, o)


def test_a_zoomed_texture_scales_the_box_within_the_clamp() -> None:
    base = texture(2)
    box = Box(180.0, 110.0, 100.0, 100.0)
    s = 1.02
    [m] = started(base, [box])
    out = m.update(warp(base, s=s, center=box.center))
    assert out is not None
    assert out.w == pytest.approx(box.w * s, abs=1.0) and out.center[0] == pytest.approx(box.center[0], abs=0.5)
    big = warp(base, s=1.3, center=box.center)  # more than max_scale_change in one frame: clamped
    [m] = started(base, [box])
    out = m.update(big)
    assert out is None or out.w <= box.w * PassParams().max_scale_change + 1e-6


def test_a_moving_patch_on_a_still_background_is_followed_not_the_background() -> None:
    background, patch = texture(3), texture(8)[100:180, 100:160]
    frames = []
    for k in range(5):
        img = background.copy()
        img[120:200, 100 + 6 * k:160 + 6 * k] = patch
        frames.append(img)
    box = Box(90.0, 110.0, 80.0, 100.0)  # the patch and some still background around it
    [m] = started(frames[0], [box])
    for k in range(1, 5):
        out = m.update(frames[k])
        assert out is not None, (k, m.failure)
        assert abs(out.x - (box.x + 6 * k)) <= 2.0 and abs(out.y - box.y) <= 2.0, (k, out)


def test_a_pass_gives_what_each_box_alone_gives() -> None:
    base = texture(4)
    moved = warp(base, tx=4.0, ty=-3.0)
    together = FlowPass().update(started(base, BOXES), moved)
    alone = [started(base, [b])[0].update(moved) for b in BOXES]
    for a, b in zip(together, alone, strict=True):
        assert a is not None and b is not None and close(a, b, 0.05)


def test_a_box_over_a_flat_area_is_lost_and_the_others_are_not() -> None:
    img = texture(5)
    img[50:250, 50:250] = 128
    fp = FlowPass()
    flat, textured = started(img, [Box(80.0, 80.0, 100.0, 100.0), Box(300.0, 100.0, 100.0, 100.0)], fp)
    out = fp.update([flat, textured], img)
    assert out[0] is None and 'forward-backward' in flat.failure
    assert out[1] is not None and close(out[1], Box(300.0, 100.0, 100.0, 100.0), 0.5)
    assert flat.update(img) is None  # stays lost until the next init


def test_a_box_whose_content_is_replaced_is_lost() -> None:
    before, after = texture(6), texture(6)
    after[60:260, 120:300] = texture(7)[60:260, 120:300]
    [m] = started(before, [Box(150.0, 90.0, 120.0, 140.0)])
    assert m.update(after) is None
    assert 'forward-backward' in m.failure or 'spread' in m.failure, m.failure


def test_a_box_pushed_out_of_the_image_is_lost() -> None:
    base = texture(9)
    [m] = started(base, [Box(W - 60.0, 100.0, 50.0, 80.0)])
    out = None
    for k in range(1, 12):
        out = m.update(warp(base, tx=12.0 * k))
        if out is None:
            break
    assert out is None and m.failure


@pytest.mark.parametrize('box', [Box(float('nan'), 0, 10, 10), Box(0, 0, 0, 10), Box(1e6, 1e6, 10, 10),
                                 Box(0, 0, float('inf'), 10)])
def test_a_bad_box_is_lost_at_once_without_raising(box: Box) -> None:
    [m] = started(texture(1), [box])
    assert m.failure and m.update(texture(1)) is None


def test_images_of_the_wrong_kind_raise_and_a_size_change_is_a_loss() -> None:
    fp = FlowPass()
    for bad in (np.zeros((10, 10, 3), np.float32), np.zeros((10, 10, 4), np.uint8), [[1, 2]]):
        with pytest.raises(TrackingError, match='expected an'):
            fp.gray(bad)  # type: ignore[arg-type]
    grey = texture(2)[:, :, 0].copy()
    [m] = started(grey, [Box(100.0, 100.0, 80.0, 80.0)], fp)
    assert m.update(grey) is not None  # grey images work
    assert m.update(np.zeros((H // 2, W, 3), np.uint8)) is None and 'size changed' in m.failure


@pytest.mark.parametrize(('kwargs', 'message'), [({'grid': 2}, 'grid'), ({'win_size': 4}, 'win_size'),
                                                 ({'max_fb_error': math.nan}, 'max_fb_error'),
                                                 ({'max_zoom': 0.5}, 'max_zoom'), ({'min_points': 99}, 'min_points')])
def test_params_are_validated(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(TrackingError, match=message):
        FlowPass(PassParams(**kwargs))  # type: ignore[arg-type]


@settings(max_examples=40, deadline=None)
@given(x=st.floats(-200, 600), y=st.floats(-200, 400), w=st.floats(0.5, 400), h=st.floats(0.5, 400),
       tx=st.floats(-15, 15))
def test_any_box_on_any_image_gives_a_box_in_the_image_or_none(x: float, y: float, w: float, h: float,
                                                               tx: float) -> None:
    base = texture(10)
    fp = FlowPass()
    members = started(base, [Box(x, y, w, h), BOXES[0]], fp)
    for out in fp.update(members, warp(base, tx=tx)):
        if out is not None:
            assert all(math.isfinite(v) for v in (out.x, out.y, out.w, out.h)) and out.w > 0 and out.h > 0
            assert min(out.x2, W) - max(out.x, 0) >= 2 and min(out.y2, H) - max(out.y, 0) >= 2


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.one_of(st.floats(-1e3, 1e3), st.just(math.nan)), min_size=7, max_size=7),
                min_size=1, max_size=4))
def test_the_median_is_numpy_nanmedian(rows: list[list[float]]) -> None:
    values = np.array(rows)
    expected = np.array([np.median(r[~np.isnan(r)]) if (~np.isnan(r)).any() else np.nan for r in values])
    assert np.allclose(_nanmedian(values, 1), expected, equal_nan=True)


def test_the_group_tracker_tracks_all_flow_groups_in_one_pass_per_frame() -> None:
    maker = TrackerMaker()
    assert isinstance(make_tracker('flow', 0.5), PassMember) and isinstance(maker('flow', 0.5), PassMember)
    base = texture(11)
    groups = [Group(i, b, (i,)) for i, b in enumerate(BOXES)]
    with GroupTracker(TrackingConfig(backend='flow', keyframe_interval=20, scale=1.0, threads=1, buffer_size=30),
                      maker) as gt:
        out = gt.on_frame(1.0, base) + gt.on_keyframe_groups(1.0, groups)
        for k in range(1, 4):
            out += gt.on_frame(1.0 + 0.1 * k, warp(base, tx=3.0 * k))
    assert maker.flow_pass.passes == 3  # three frames tracked, three boxes each: one pass a frame
    assert [len(o.groups) for o in out] == [3, 3, 3, 3]
    for tg, b in zip(out[-1].groups, BOXES, strict=True):
        assert tg.group.box.x == pytest.approx(min(b.x + 9.0, W), abs=1.0)


class _Fixed:
    """A stand-in tracker of another kind: always answers the same box."""

    def init(self, image: np.ndarray, box: Box) -> None:
        self.box = box

    def update(self, image: np.ndarray) -> Box | None:
        return self.box


def test_update_trackers_mixes_passes_and_other_trackers() -> None:
    base = texture(12)
    moved = warp(base, tx=5.0)
    members = started(base, BOXES[:2])
    other = _Fixed()
    other.init(base, BOXES[2])
    calls: list[int] = []

    def one_by_one(pairs: list[tuple[_Fixed, np.ndarray]]) -> list[Box | None]:
        calls.append(len(pairs))
        return [tr.update(img) for tr, img in pairs]

    out = update_trackers([members[0], other, members[1]], [moved, moved, moved], one_by_one)
    assert calls == [1] and members[0].flow_pass.passes == 1  # the two flow boxes in one pass
    assert out[1] == BOXES[2]
    for o, b in ((out[0], BOXES[0]), (out[2], BOXES[1])):
        assert o is not None and close(o, Box(b.x + 5.0, b.y, b.w, b.h), 0.5)


def test_threads_starting_the_trackers_share_one_grey_image_and_one_pass() -> None:
    base = texture(13)
    maker = TrackerMaker()
    groups = [Group(i, b, (i,)) for i, b in enumerate(BOXES)]
    with GroupTracker(TrackingConfig(backend='flow', keyframe_interval=20, scale=1.0, threads=2, buffer_size=30),
                      maker) as gt:
        gt.on_frame(1.0, base)
        gt.on_keyframe_groups(1.0, groups)
        out = gt.on_frame(1.1, warp(base, tx=2.0))
    assert maker.flow_pass.passes == 1 and len(out[0].groups) == 3
