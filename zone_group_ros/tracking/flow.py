"""A MedianFlow-style tracker: pyramidal Lucas-Kanade on feature points, forward-backward check, median motion.

The idea is Kalal, Mikolajczyk and Matas' Median Flow ("Forward-Backward Error: Automatic Detection of Tracking
Failures", ICPR 2010), which OpenCV also ships as ``cv2.legacy.TrackerMedianFlow``. This implementation differs
where the street scenes of this project need it (``zone-group bench tracking`` measures both, see
docs/tracker.md):

1. Points are corners (``cv2.goodFeaturesToTrack``) inside the box, picked afresh on every frame, instead of a
   fixed 10 x 10 grid: a box over a flat area then has no points and reports failure at once.
2. Everything runs on a grey *crop* around the box (the box plus a search margin), downsampled so that the box's
   longer side is at most ``template_size`` pixels, and the crop is converted to grey, not the frame. The cost
   per box is then almost independent of the frame size and of the box size (like CSRT's template), so 1080p
   frames cost what 540p frames cost. (OpenCV's Python binding cannot take a pyramid built by
   ``cv2.buildOpticalFlowPyramid`` back into ``cv2.calcOpticalFlowPyrLK``: it rejects the list of levels, so a
   pyramid cannot be shared between the boxes of one frame from Python; per-box crops make that moot, since
   the pyramids of all crops together cover less than the frame.)
3. Background suppression: a group box also holds the street between and around its people. Points that move
   like the background (the median motion of corners in a band two windows wide around the box: zero for a
   parked camera, the ego-motion for a moving one) are left out of the median when enough points
   (``min_moving``) move otherwise; else (a standing group) all points vote.
4. Small boxes are upsampled (up to ``max_zoom``), so that a distant pair of people still holds enough corners
   and a Lucas-Kanade window does not cover the whole box.
5. The photometric check uses Lucas-Kanade's own residual (``err``) instead of a separate NCC per point.

Failure (``update`` returns None): fewer than ``min_points`` corners in the box, fewer than ``min_points`` (or
than the fraction ``min_reliable``) of the tracked points come back within ``max_fb_error`` pixels of the crop
in the forward-backward check with a residual of at most ``max_residual``, the surviving displacements disagree
(median distance to the median displacement above ``max_spread`` of the box's longer side, MedianFlow's test),
or the box leaves the image. Degenerate input (an empty, non-finite or outside box, an image too small to
track in, an image of another size than the one before) is a failure too, never an exception; only an image
that is not a 2-D or 3-channel uint8 array raises ``TrackingError``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.errors import TrackingError
from zone_group_ros.types import Box

_LK_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03)


@dataclass(frozen=True, slots=True)
class FlowParams:
    """Settings of a ``FlowTracker`` (pixels are pixels of the downsampled crop unless said otherwise).

    Attributes
    ----------
    template_size : int
        The crop is downsampled so that the box's longer side is at most this many pixels (never upsampled).
    max_points : int
        Most corners picked in the box per frame.
    min_points : int
        Fewest points that must survive the checks; fewer = failure.
    win_size : int
        Lucas-Kanade window (odd).
    max_level : int
        Pyramid levels above the crop (fewer when the crop is small).
    margin : float
        Search margin around the box, as a fraction of the box's longer side (at least ``win_size`` pixels).
    max_fb_error : float
        Failure when the median forward-backward error of the points exceeds this (crop pixels).
    max_spread : float
        Failure when the median distance of the displacements to their median exceeds this fraction of the
        box's longer side (the points disagree: occlusion, or the box holds several diverging things).
    max_scale_change : float
        The scale estimate of one frame is clamped to [1 / this, this].
    background_tolerance : float
        A point moves "like the background" when its displacement is within this many crop pixels of the
        background's; 0 disables background suppression.
    max_residual : float
        A point is reliable only when Lucas-Kanade's residual (mean absolute grey difference of its window
        between the frames, 0-255) is at most this; content that changed (an occluder) fails it.
    min_reliable : float
        Failure when fewer than this fraction of the tracked box points pass the forward-backward and the
        residual checks.
    min_moving : float
        Background suppression applies only when at least this fraction of the voting points move unlike
        the background.
    max_zoom : float
        Most upsampling of a small box's crop (1 = never upsample).
    """

    template_size: int = 96
    max_points: int = 80
    min_points: int = 6
    win_size: int = 9
    max_level: int = 2
    margin: float = 0.3
    max_fb_error: float = 2.0
    max_spread: float = 0.15
    max_scale_change: float = 1.1
    background_tolerance: float = 0.5
    max_residual: float = 16.0
    min_reliable: float = 0.15
    min_moving: float = 0.2
    max_zoom: float = 2.0

    def validate(self) -> None:
        """Raise ``TrackingError`` naming the first invalid setting."""
        checks = [
            (self.template_size >= 16, f'template_size must be at least 16, got {self.template_size}'),
            (self.max_points >= 3, f'max_points must be at least 3, got {self.max_points}'),
            (1 <= self.min_points <= self.max_points,
             f'min_points must be in [1, max_points], got {self.min_points}'),
            (self.win_size >= 3 and self.win_size % 2 == 1, f'win_size must be odd and at least 3, got {self.win_size}'),
            (0 <= self.max_level <= 6, f'max_level must be in [0, 6], got {self.max_level}'),
        ]
        for name in ('margin', 'max_fb_error', 'max_spread', 'background_tolerance', 'max_residual', 'min_reliable',
                     'min_moving'):
            value = getattr(self, name)
            checks.append((math.isfinite(value) and value >= 0.0, f'{name} must be finite and >= 0, got {value}'))
        for name in ('max_scale_change', 'max_zoom'):
            value = getattr(self, name)
            checks.append((math.isfinite(value) and value >= 1.0, f'{name} must be finite and >= 1, got {value}'))
        for ok, message in checks:
            if not ok:
                raise TrackingError(message)


@dataclass(frozen=True, slots=True)
class _Crop:
    """A grey, downsampled crop of a frame: region (x0, y0, x1, y1) in frame pixels, factor crop / frame."""

    x0: int
    y0: int
    x1: int
    y1: int
    factor: float
    gray: NDArray[np.uint8]


def _check_image(image: NDArray[np.uint8]) -> None:
    if not (isinstance(image, np.ndarray) and image.dtype == np.uint8
            and (image.ndim == 2 or (image.ndim == 3 and image.shape[2] in (1, 3)))):
        shape = getattr(image, 'shape', None)
        dtype = getattr(image, 'dtype', type(image).__name__)
        raise TrackingError(f'expected an (H, W) or (H, W, 3) uint8 image, got shape {shape} dtype {dtype}')


def _finite_box(box: Box) -> bool:
    return all(math.isfinite(v) for v in (box.x, box.y, box.w, box.h)) and box.w > 0 and box.h > 0


class FlowTracker:
    """Median-flow tracking of one box (``VisualTracker`` protocol; see the module docstring).

    Parameters
    ----------
    params : FlowParams, optional
        Settings (validated here); the defaults are the ones ``zone-group bench tracking`` measured.

    Attributes
    ----------
    failure : str
        Why the box was lost (empty while it is tracked).
    points_used : int
        Points that voted on the last successful update.

    Raises
    ------
    TrackingError
        When ``params`` is invalid.
    """

    def __init__(self, params: FlowParams | None = None) -> None:
        self.params = params if params is not None else FlowParams()
        self.params.validate()
        self._box: Box | None = None
        self._prev: _Crop | None = None
        self._shape: tuple[int, int] = (0, 0)
        self.points_used = 0
        self.failure = ''

    # ---------------------------------------------------------------- protocol

    def init(self, image: NDArray[np.uint8], box: Box) -> None:
        """Start tracking ``box`` in ``image``; a box that is empty, not finite or outside the image is lost.

        Raises
        ------
        TrackingError
            When the image is not an (H, W) or (H, W, 3) uint8 array.
        """
        _check_image(image)
        self.failure, self.points_used = '', 0
        self._shape = (int(image.shape[0]), int(image.shape[1]))
        self._box = box if _finite_box(box) and self._inside(box) else None
        self._prev = self._crop(image, self._box) if self._box is not None else None
        if self._prev is None:
            self._box = None
            self.failure = 'box empty, not finite or outside the image'

    def update(self, image: NDArray[np.uint8]) -> Box | None:
        """Track into ``image``; None when the box is lost (and on every update after that, until ``init``).

        Raises
        ------
        TrackingError
            When the image is not an (H, W) or (H, W, 3) uint8 array.
        """
        _check_image(image)
        if self._box is None or self._prev is None:
            return None
        if (int(image.shape[0]), int(image.shape[1])) != self._shape:
            self._lose(f'image size changed to {image.shape[1]}x{image.shape[0]}')
            return None
        try:
            box = self._track(image, self._box, self._prev)
        except cv2.error as exc:  # degenerate crops OpenCV refuses: count as a loss, never raise
            self._lose(f'OpenCV refused the crop: {str(exc).strip().splitlines()[-1]}')
            return None
        if box is None:
            self._lose(self.failure)
            return None
        if not self._inside(box):
            self._lose('box left the image')
            return None
        crop = self._crop(image, box)
        if crop is None:
            self._lose('box left the image')
            return None
        self._box, self._prev = box, crop
        return box

    # ---------------------------------------------------------------- internals

    def _lose(self, reason: str) -> None:
        self._box, self._prev, self.failure = None, None, reason
        return None

    def _fail(self, reason: str) -> None:
        self.failure = reason
        return None

    def _inside(self, box: Box) -> bool:
        """At least a 2 x 2 pixel part of the box is in the image."""
        h, w = self._shape
        return min(box.x2, w) - max(box.x, 0.0) >= 2.0 and min(box.y2, h) - max(box.y, 0.0) >= 2.0

    def _region(self, box: Box) -> tuple[int, int, int, int, float]:
        p = self.params
        h, w = self._shape
        side = max(box.w, box.h)
        factor = min(p.max_zoom, p.template_size / side)
        margin = max(p.margin * side, p.win_size / factor)
        x0 = max(0, int(math.floor(box.x - margin)))
        y0 = max(0, int(math.floor(box.y - margin)))
        x1 = min(w, int(math.ceil(box.x2 + margin)))
        y1 = min(h, int(math.ceil(box.y2 + margin)))
        return x0, y0, x1, y1, factor

    def _gray(self, image: NDArray[np.uint8], x0: int, y0: int, x1: int, y1: int, factor: float,
              size: tuple[int, int] | None = None) -> NDArray[np.uint8]:
        part: NDArray[Any] = image[y0:y1, x0:x1]  # (OpenCV's stubs type every result as any number array)
        if part.ndim == 3:
            part = cv2.cvtColor(part, cv2.COLOR_BGR2GRAY) if part.shape[2] == 3 else part[:, :, 0]
        if factor != 1.0:
            if size is None:
                size = (max(1, int(round((x1 - x0) * factor))), max(1, int(round((y1 - y0) * factor))))
            part = cv2.resize(part, size, interpolation=cv2.INTER_AREA if factor < 1.0 else cv2.INTER_LINEAR)
        return np.ascontiguousarray(part)

    def _crop(self, image: NDArray[np.uint8], box: Box) -> _Crop | None:
        x0, y0, x1, y1, factor = self._region(box)
        if x1 - x0 < 2 or y1 - y0 < 2:
            return None
        return _Crop(x0, y0, x1, y1, factor, self._gray(image, x0, y0, x1, y1, factor))

    def _levels(self, gray: NDArray[np.uint8]) -> int:
        """Pyramid levels such that the smallest level still holds a window."""
        smallest = min(gray.shape[:2])
        levels = 0
        while levels < self.params.max_level and smallest / 2 ** (levels + 1) >= self.params.win_size:
            levels += 1
        return levels

    def _corners(self, box: Box, prev: _Crop) -> tuple[NDArray[Any], int, float, int] | None:
        """The points to follow in ``prev``: corners in the box first, then those of the background band.

        Returns ``(points (N, 1, 2), how many are in the box, the box's side in crop pixels, the band's width)``,
        or None (and :attr:`failure` says why) when the box holds too few corners.
        """
        p = self.params
        f = prev.factor
        h, w = prev.gray.shape[:2]
        # the box in crop pixels, and a mask of it for the corner search
        bx0, by0 = (box.x - prev.x0) * f, (box.y - prev.y0) * f
        bx1, by1 = (box.x2 - prev.x0) * f, (box.y2 - prev.y0) * f
        ix0, iy0 = max(0, int(math.floor(bx0))), max(0, int(math.floor(by0)))
        ix1, iy1 = min(w, int(math.ceil(bx1))), min(h, int(math.ceil(by1)))
        if ix1 - ix0 < 3 or iy1 - iy0 < 3:
            self._fail('box under 3 crop pixels')
            return None
        side = max(bx1 - bx0, by1 - by0)
        spacing = max(2.0, side / math.sqrt(4.0 * p.max_points))
        # one corner search over the box and, for the background motion, a band of two windows around it
        band = 2 * p.win_size if p.background_tolerance > 0 else 0
        mask = np.zeros((h, w), np.uint8)
        mask[max(0, iy0 - band):iy1 + band, max(0, ix0 - band):ix1 + band] = 255
        # (None when the image has no corner at all, whatever the OpenCV stubs say)
        corners: NDArray[Any] | None = cv2.goodFeaturesToTrack(
            prev.gray, p.max_points + (p.max_points // 2 if band else 0), 0.01, spacing, mask=mask, blockSize=3)
        if corners is None:
            self._fail('too few corners')
            return None
        c = corners.reshape(-1, 2)
        in_box = (c[:, 0] >= ix0) & (c[:, 0] < ix1) & (c[:, 1] >= iy0) & (c[:, 1] < iy1)
        n_in = int(in_box.sum())
        if n_in < p.min_points:
            self._fail('too few corners')
            return None
        n_in = min(n_in, p.max_points)
        allp = np.ascontiguousarray(np.concatenate([c[in_box][:n_in], c[~in_box]]).reshape(-1, 1, 2))
        return allp, n_in, side, band

    def _track(self, image: NDArray[np.uint8], box: Box, prev: _Crop) -> Box | None:
        p = self.params
        f = prev.factor
        h, w = prev.gray.shape[:2]
        if min(h, w) < p.win_size:
            self._fail('crop smaller than the window')
            return None
        cur = self._gray(image, prev.x0, prev.y0, prev.x1, prev.y1, f, size=(w, h))
        found = self._corners(box, prev)
        if found is None:
            return None
        allp, n_in, side, band = found
        levels = self._levels(prev.gray)
        win = (p.win_size, p.win_size)
        fwd, st1, err = cv2.calcOpticalFlowPyrLK(prev.gray, cur, allp, None, winSize=win, maxLevel=levels,
                                                 criteria=_LK_CRITERIA)
        back, st2, _ = cv2.calcOpticalFlowPyrLK(cur, prev.gray, fwd, None, winSize=win, maxLevel=levels,
                                                criteria=_LK_CRITERIA)
        p0, p1, pb = allp.reshape(-1, 2), fwd.reshape(-1, 2), back.reshape(-1, 2)
        fb = np.linalg.norm(p0 - pb, axis=1)
        res = err.reshape(-1)
        ok = (st1.reshape(-1) == 1) & (st2.reshape(-1) == 1) & np.isfinite(fb) & np.isfinite(res)
        d = p1 - p0
        inside = np.zeros(len(p0), bool)
        inside[:n_in] = True
        reliable = ok & inside & (fb <= p.max_fb_error) & (res <= p.max_residual)
        n_ok, n_reliable = int((ok & inside).sum()), int(reliable.sum())
        if n_reliable < p.min_points or n_reliable < p.min_reliable * n_ok:
            self._fail(f'{n_reliable} of {n_ok} points passed the forward-backward and residual checks')
            return None
        # MedianFlow's filter: the better half by forward-backward error and by the photometric residual
        sel = reliable & (fb <= np.median(fb[reliable])) & (res <= np.median(res[reliable]))
        if sel.sum() < 3:
            sel = reliable
        if band:
            bsel = ok & ~inside & (fb <= p.max_fb_error)
            if bsel.sum() >= p.min_points:
                d_bg = np.median(d[bsel], axis=0)
                moving = sel & (np.linalg.norm(d - d_bg, axis=1) > p.background_tolerance)
                if moving.sum() >= max(3, p.min_moving * sel.sum()):
                    sel = moving
        q0, q1, dq = p0[sel], p1[sel], d[sel]
        shift = np.median(dq, axis=0)
        spread = float(np.median(np.linalg.norm(dq - shift, axis=1)))
        if spread > p.max_spread * side:
            self._fail(f'displacements spread {spread:.2f}')
            return None
        i, j = np.triu_indices(len(q0), k=1)
        d0 = np.linalg.norm(q0[i] - q0[j], axis=1)
        d1 = np.linalg.norm(q1[i] - q1[j], axis=1)
        good = d0 > 1e-3
        scale = float(np.median(d1[good] / d0[good])) if good.any() else 1.0
        if not math.isfinite(scale):
            self._fail('scale not finite')
            return None
        scale = min(max(scale, 1.0 / p.max_scale_change), p.max_scale_change)
        self.points_used = int(sel.sum())
        dx, dy = float(shift[0]) / f, float(shift[1]) / f
        cx, cy = box.x + box.w / 2 + dx, box.y + box.h / 2 + dy
        nw, nh = box.w * scale, box.h * scale
        new = Box(cx - nw / 2, cy - nh / 2, nw, nh)
        return new if _finite_box(new) else None


__all__ = ['FlowParams', 'FlowTracker']
