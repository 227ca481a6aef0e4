"""Tests of zone_group_ros.tracking.flow: known motion recovered, failures reported, bad input never raises."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.errors import TrackingError
from zone_group_ros.tracking.flow import FlowParams, FlowTracker
from zone_group_ros.tracking.group_tracker import GroupTracker, TrackingConfig
from zone_group_ros.tracking.visual import make_tracker
from zone_group_ros.types import Box, Group

W, H = 480, 320


def texture(seed: int, h: int = H, w: int = W, blur: int = 5) -> np.ndarray:
    """A smooth random BGR texture (corners everywhere, no repeating pattern)."""
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (h // 4 + 2, w // 4 + 2, 3)).astype(np.uint8)
    big = cv2.resize(small, (w + 8, h + 8), interpolation=cv2.INTER_CUBIC)[4:4 + h, 4:4 + w]
    return cv2.GaussianBlur(big, (blur, blur), 0)


def warp(image: np.ndarray, s: float = 1.0, tx: float = 0.0, ty: float = 0.0,
         center: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """``image`` scaled by ``s`` about ``center`` then shifted by (tx, ty): x' = c + s (x - c) + t."""
    cx, cy = center
    m = np.array([[s, 0.0, cx - s * cx + tx], [0.0, s, cy - s * cy + ty]])
    return cv2.warpAffine(image, m, (image.shape[1], image.shape[0]), flags=cv2.INTER_CUBIC,
                          borderMode=cv2.BORDER_REFLECT)


def close(a: Box, b: Box, tol: float) -> bool:
    return all(abs(u - v) <= tol for u, v in ((a.x, b.x), (a.y, b.y), (a.w, b.w), (a.h, b.h)))


# ---------------------------------------------------------------- known motion

@pytest.mark.parametrize(('tx', 'ty'), [(3.5, -2.25), (-7.0, 4.0), (0.0, 0.0), (12.0, 9.0)])
def test_a_shifted_texture_moves_the_box_by_the_shift(tx: float, ty: float) -> None:
    base = texture(0)
    box = Box(150.0, 90.0, 80.0, 120.0)
    tr = FlowTracker()
    tr.init(base, box)
    for k in range(1, 4):  # three frames, the shift accumulates
        out = tr.update(warp(base, tx=k * tx, ty=k * ty))
        assert out is not None, tr.failure
        expected = Box(box.x + k * tx, box.y + k * ty, box.w, box.h)
        assert close(out, expected, 1.0), (k, out, expected)
        assert tr.points_used >= FlowParams().min_points


@pytest.mark.parametrize('s', [1.06, 0.95])
def test_a_zoomed_texture_scales_the_box(s: float) -> None:
    base = texture(1)
    box = Box(180.0, 100.0, 100.0, 120.0)
    center = (230.0, 160.0)  # the box centre: it stays put while the box grows or shrinks
    tr = FlowTracker()
    tr.init(base, box)
    for k in range(1, 3):
        out = tr.update(warp(base, s=s ** k, center=center))
        assert out is not None, tr.failure
        expected = Box(230.0 - 50.0 * s ** k, 160.0 - 60.0 * s ** k, 100.0 * s ** k, 120.0 * s ** k)
        assert close(out, expected, 2.0), (k, out, expected)


def test_a_moving_patch_on_a_still_background_is_followed_not_the_background() -> None:
    # A group box holds background too: the box is 40% wider than the moving patch. Background points do not
    # move; the box must follow the patch all the same (background-motion suppression).
    back, patch = texture(2), texture(3, 100, 60)

    def frame(x: float) -> np.ndarray:
        img = back.copy()
        xi = int(round(x))
        img[100:200, xi:xi + 60] = patch
        return img

    box = Box(88.0, 95.0, 84.0, 110.0)  # the patch at x = 100..160, plus 12 px of background either side
    tr = FlowTracker()
    tr.init(frame(100), box)
    for k in range(1, 6):
        out = tr.update(frame(100 + 6 * k))
        assert out is not None, tr.failure
        assert abs(out.x - (box.x + 6 * k)) <= 2.0 and abs(out.y - box.y) <= 2.0, (k, out)
        assert abs(out.w - box.w) <= 3.0


def test_the_factory_and_the_group_tracker_use_it() -> None:
    assert isinstance(make_tracker('flow-box', 0.5), FlowTracker)
    base = texture(4)
    with GroupTracker(TrackingConfig(backend='flow', keyframe_interval=20, scale=1.0, threads=1, buffer_size=30)) as gt:
        out = gt.on_frame(1.0, base) + gt.on_keyframe_groups(1.0, [Group(0, Box(100, 80, 90, 120), (0,))])
        for k in range(1, 4):
            out += gt.on_frame(1.0 + 0.1 * k, warp(base, tx=5.0 * k))
    assert [len(o.groups) for o in out] == [1, 1, 1, 1]
    assert out[-1].groups[0].group.box.x == pytest.approx(115.0, abs=1.0)
    assert out[-1].groups[0].velocity[0] == pytest.approx(50.0, abs=10.0)  # 5 px per 0.1 s


# ---------------------------------------------------------------- failures

def test_a_box_over_a_flat_area_is_lost() -> None:
    img = texture(5)
    img[50:250, 50:250] = 128
    tr = FlowTracker()
    tr.init(img, Box(80.0, 80.0, 100.0, 100.0))
    assert tr.update(img) is None
    assert tr.failure == 'too few corners'
    assert tr.update(img) is None  # stays lost until the next init


def test_a_box_whose_content_is_replaced_is_lost() -> None:
    # an occluder with another texture covers the box: the forward-backward check fails
    before, after = texture(6), texture(6)
    after[60:260, 120:300] = texture(7)[60:260, 120:300]
    tr = FlowTracker()
    tr.init(before, Box(150.0, 90.0, 120.0, 140.0))
    assert tr.update(after) is None
    assert 'forward-backward' in tr.failure or 'spread' in tr.failure, tr.failure
    tr.init(after, Box(150.0, 90.0, 120.0, 140.0))  # init starts afresh
    assert tr.update(after) is not None


def test_a_box_pushed_out_of_the_image_is_lost() -> None:
    base = texture(8)
    tr = FlowTracker()
    tr.init(base, Box(400.0, 100.0, 70.0, 100.0))
    out = None
    for k in range(1, 12):
        out = tr.update(warp(base, tx=15.0 * k))
        if out is None:
            break
    assert out is None and tr.failure, 'the box never left the image'


# ---------------------------------------------------------------- bad input

@pytest.mark.parametrize('box', [
    Box(10, 10, 0, 20), Box(10, 10, 20, -5), Box(float('nan'), 10, 20, 20), Box(10, 10, float('inf'), 20),
    Box(W + 5, 10, 20, 20), Box(-50, -50, 20, 20), Box(W - 1, H - 1, 50, 50)])
def test_a_bad_box_is_lost_at_once_without_raising(box: Box) -> None:
    tr = FlowTracker()
    tr.init(texture(9), box)
    assert tr.update(texture(9)) is None
    assert tr.failure == 'box empty, not finite or outside the image'


@pytest.mark.parametrize(('shape', 'tracked'), [((1, 1), False), ((3, 3, 3), False), ((2, 40, 3), False),
                                                 ((12, 12), True)])
def test_tiny_images_give_none_or_a_box(shape: tuple[int, ...], tracked: bool) -> None:
    # under a window (9 px, after up to 2x zoom) nothing can be tracked; 12 x 12 zooms to 24 x 24 and holds
    img = np.random.default_rng(0).integers(0, 256, shape).astype(np.uint8)
    tr = FlowTracker()
    tr.init(img, Box(0, 0, shape[1], shape[0]))
    out = tr.update(img)
    if tracked:
        assert out is not None and close(out, Box(0, 0, shape[1], shape[0]), 0.5)
    else:
        assert out is None and tr.failure


def test_images_of_the_wrong_kind_raise_tracking_error() -> None:
    tr = FlowTracker()
    msg = r'expected an \(H, W\) or \(H, W, 3\) uint8 image, got shape'
    with pytest.raises(TrackingError, match=msg + r' \(10, 10, 3\) dtype float32'):
        tr.init(np.zeros((10, 10, 3), np.float32), Box(0, 0, 5, 5))
    with pytest.raises(TrackingError, match=msg + r' \(10, 10, 4\) dtype uint8'):
        tr.init(np.zeros((10, 10, 4), np.uint8), Box(0, 0, 5, 5))
    with pytest.raises(TrackingError, match=msg + ' None dtype list'):
        tr.init([[1, 2], [3, 4]], Box(0, 0, 1, 1))  # type: ignore[arg-type]
    tr.init(texture(10), Box(100, 100, 80, 80))
    with pytest.raises(TrackingError, match=msg + r' \(5,\) dtype uint8'):
        tr.update(np.zeros(5, np.uint8))


def test_grey_images_work_and_a_size_change_is_a_loss() -> None:
    grey = cv2.cvtColor(texture(11), cv2.COLOR_BGR2GRAY)
    tr = FlowTracker()
    tr.init(grey, Box(100, 100, 80, 80))
    out = tr.update(np.roll(grey, 4, axis=1))
    assert out is not None and out.x == pytest.approx(104.0, abs=1.0)
    assert tr.update(grey[:200]) is None
    assert tr.failure == 'image size changed to 480x200'


@pytest.mark.parametrize(('kwargs', 'message'), [
    ({'win_size': 8}, 'win_size must be odd and at least 3, got 8'),
    ({'template_size': 4}, 'template_size must be at least 16, got 4'),
    ({'min_points': 0}, r'min_points must be in \[1, max_points\], got 0'),
    ({'max_fb_error': float('nan')}, 'max_fb_error must be finite and >= 0, got nan'),
    ({'margin': -1.0}, 'margin must be finite and >= 0, got -1.0'),
    ({'max_zoom': 0.5}, 'max_zoom must be finite and >= 1, got 0.5'),
    ({'max_scale_change': float('inf')}, 'max_scale_change must be finite and >= 1, got inf'),
])
def test_params_are_validated(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(TrackingError, match=message):
        FlowTracker(FlowParams(**kwargs))  # type: ignore[arg-type]


_coord = st.one_of(st.floats(-100, 600), st.sampled_from([float('nan'), float('inf'), -float('inf'), 0.0]))


@settings(max_examples=60, deadline=None)
@given(x=_coord, y=_coord, w=_coord, h=_coord, height=st.integers(1, 120), width=st.integers(1, 160),
       dx=st.integers(-20, 20), grey=st.booleans())
def test_any_box_on_any_image_gives_a_box_in_the_image_or_none(x: float, y: float, w: float, h: float,
                                                               height: int, width: int, dx: int,
                                                               grey: bool) -> None:
    img = texture(12, max(height, 8), max(width, 8))[:height, :width]
    if grey:
        img = np.ascontiguousarray(img[:, :, 0])
    tr = FlowTracker()
    tr.init(img, Box(x, y, w, h))
    for _ in range(2):
        out = tr.update(np.ascontiguousarray(np.roll(img, dx, axis=1)))
        if out is None:
            assert tr.failure
            break
        assert all(math.isfinite(v) for v in (out.x, out.y, out.w, out.h)) and out.w > 0 and out.h > 0
        assert min(out.x2, width) - max(out.x, 0.0) >= 2.0 and min(out.y2, height) - max(out.y, 0.0) >= 2.0
