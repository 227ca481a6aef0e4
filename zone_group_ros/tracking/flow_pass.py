"""One-pass median flow: every group box of a frame in one pair of Lucas-Kanade calls (issue #21.3).

``FlowTracker`` (``flow.py``) follows one box on its own grey crop: per box a crop resize, a grey conversion, a
corner search and two ``cv2.calcOpticalFlowPyrLK`` calls, about 1.5 ms a box at 1080p (scale 0.5), so 18 groups
fill a 33 ms frame. ``FlowPass`` does the same median-flow estimate for all boxes of a frame at once:

1. The frame (at the tracking scale) is converted to grey once, and that grey image is the previous image of
   every box on the next frame (one image for all boxes instead of one crop each).
2. Points are a regular ``grid`` x ``grid`` lattice inside each box, as in Kalal et al.'s MedianFlow, instead of
   corners picked afresh: a full-frame corner search costs more than the flow itself. Points on flat areas are
   refused by Lucas-Kanade's own test (``minEigThreshold``, the least eigenvalue of the window's gradient
   matrix), which is the corner test ``goodFeaturesToTrack`` makes; a box over a flat area then still fails.
3. All boxes' points and their background points (``ring`` points on a ring around each box, for the
   background motion) go through one forward and one backward ``calcOpticalFlowPyrLK`` call on the whole
   grey image: the image pyramids are built once per call, not once per box. (OpenCV's Python binding cannot
   take a pyramid from ``cv2.buildOpticalFlowPyramid`` back, see ``flow.py``; one call for all points makes
   that moot.)
4. The per-box statistics (forward-backward and residual filter, background suppression, median shift, spread,
   scale from pairwise distances) are computed for all boxes together on (boxes x points) arrays with NaN for
   the points left out, so the cost per box in Python is a few array rows, not a few dozen numpy calls.

The thresholds keep ``FlowTracker``'s meaning: pixel thresholds (``max_fb_error``, ``background_tolerance``)
are in pixels of the box scaled so that its longer side is ``template_size`` (at most ``max_zoom`` x), i.e.
FlowTracker's crop pixels; ``max_spread`` is a fraction of the box side. ``zone-group bench tracking`` runs
both (``flow`` is this one, ``flow-box`` the per-box tracker) side by side, cost and tracked-box IoU.

Failure (``update`` returns None) is as in ``FlowTracker``: too few reliable points, points that disagree, a
non-finite result or a box that left the image, an image of another size than the previous one. Only an image
that is not an (H, W) or (H, W, 3) uint8 array raises ``TrackingError``.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.errors import TrackingError
from zone_group_ros.tracking.flow import _LK_CRITERIA, _check_image, _finite_box
from zone_group_ros.types import Box


@dataclass(frozen=True, slots=True)
class PassParams:
    """Settings of a ``FlowPass`` (see the module docstring; the shared ones mean what ``FlowParams``' do).

    Attributes
    ----------
    grid : int
        Points per box: a ``grid`` x ``grid`` lattice.
    ring : int
        Background points on a ring two windows (in template pixels) around each box; 0 disables background
        suppression.
    win_size : int
        Lucas-Kanade window (odd), in pixels of the tracking image.
    max_level : int
        Pyramid levels above the image.
    min_eig : float
        Lucas-Kanade's ``minEigThreshold``: points whose window has less texture are refused.
    """

    grid: int = 6
    ring: int = 12
    win_size: int = 11
    max_level: int = 2
    min_eig: float = 1e-4
    template_size: int = 96
    min_points: int = 6
    max_fb_error: float = 2.0
    max_spread: float = 0.15
    max_scale_change: float = 1.03
    background_tolerance: float = 0.5
    max_residual: float = 16.0
    min_reliable: float = 0.15
    min_moving: float = 0.2
    max_zoom: float = 2.0

    def validate(self) -> None:
        """Raise ``TrackingError`` naming the first invalid setting."""
        checks = [
            (3 <= self.grid <= 32, f'grid must be in [3, 32], got {self.grid}'),
            (0 <= self.ring <= 256, f'ring must be in [0, 256], got {self.ring}'),
            (self.win_size >= 3 and self.win_size % 2 == 1, f'win_size must be odd and at least 3, got {self.win_size}'),
            (0 <= self.max_level <= 6, f'max_level must be in [0, 6], got {self.max_level}'),
            (self.template_size >= 16, f'template_size must be at least 16, got {self.template_size}'),
            (1 <= self.min_points <= self.grid ** 2, f'min_points must be in [1, grid^2], got {self.min_points}'),
        ]
        for name in ('min_eig', 'max_fb_error', 'max_spread', 'background_tolerance', 'max_residual',
                     'min_reliable', 'min_moving'):
            value = getattr(self, name)
            checks.append((math.isfinite(value) and value >= 0.0, f'{name} must be finite and >= 0, got {value}'))
        for name in ('max_scale_change', 'max_zoom'):
            value = getattr(self, name)
            checks.append((math.isfinite(value) and value >= 1.0, f'{name} must be finite and >= 1, got {value}'))
        for ok, message in checks:
            if not ok:
                raise TrackingError(message)


class PassMember:
    """One box followed by a ``FlowPass`` (``VisualTracker`` protocol: ``update`` alone is a pass of one)."""

    def __init__(self, flow_pass: FlowPass) -> None:
        self.flow_pass = flow_pass
        self.box: Box | None = None
        self.prev: NDArray[np.uint8] | None = None  # the grey image the box is in (shared by the pass)
        self.failure = ''
        self.points_used = 0

    def init(self, image: NDArray[np.uint8], box: Box) -> None:
        """Start tracking ``box`` in ``image``; a box that is empty, not finite or outside the image is lost.

        Raises
        ------
        TrackingError
            When the image is not an (H, W) or (H, W, 3) uint8 array.
        """
        gray = self.flow_pass.gray(image)
        self.failure, self.points_used = '', 0
        if _finite_box(box) and _inside(box, gray.shape[1], gray.shape[0]):
            self.box, self.prev = box, gray
        else:
            self.box, self.prev = None, None
            self.failure = 'box empty, not finite or outside the image'

    def update(self, image: NDArray[np.uint8]) -> Box | None:
        """Track into ``image`` (a pass of this box alone); None when lost.

        Raises
        ------
        TrackingError
            When the image is not an (H, W) or (H, W, 3) uint8 array.
        """
        return self.flow_pass.update([self], image)[0]

    def lose(self, reason: str) -> None:
        """Mark the box lost (every later update returns None until ``init``)."""
        self.box, self.prev, self.failure = None, None, reason


def _inside(box: Box, width: int, height: int) -> bool:
    """At least a 2 x 2 pixel part of the box is in the image (``FlowTracker``'s rule)."""
    return min(box.x2, width) - max(box.x, 0.0) >= 2.0 and min(box.y2, height) - max(box.y, 0.0) >= 2.0


def _nanmedian(values: NDArray[Any], axis: int) -> NDArray[Any]:
    """The median along ``axis`` of the values that are not NaN (NaN for a row without any).

    Deliberately not ``np.nanmedian``: on short rows it goes through masked arrays and costs about 1 ms a call,
    more than the flow of a box; sorting (NaN sorts last) and picking the middle of the valid part is ~20 us.
    """
    ordered = np.sort(np.moveaxis(values, axis, -1), axis=-1)
    count = (~np.isnan(ordered)).sum(axis=-1, keepdims=True)
    lo = np.maximum((count - 1) // 2, 0)
    hi = np.maximum(count // 2, 0)
    median = 0.5 * (np.take_along_axis(ordered, lo, -1) + np.take_along_axis(ordered, hi, -1))
    return np.where(count > 0, median, np.nan)[..., 0]


class FlowPass:
    """Median flow for many boxes in one pass per frame (see the module docstring).

    Parameters
    ----------
    params : PassParams, optional
        Settings (validated here).

    Raises
    ------
    TrackingError
        When ``params`` is invalid.
    """

    def __init__(self, params: PassParams | None = None) -> None:
        self.params = params if params is not None else PassParams()
        self.params.validate()
        self._last: tuple[NDArray[np.uint8], NDArray[np.uint8]] | None = None
        self._lock = threading.Lock()
        self.passes = 0  # LK passes run (one forward and one backward call each)
        g = self.params.grid
        u = (np.arange(g, dtype=np.float32) + 0.5) / g
        self._grid = np.stack(np.meshgrid(u, u), axis=-1).reshape(-1, 2)  # (g*g, 2) in the unit box
        r = self.params.ring
        t = np.arange(r, dtype=np.float32) * (4.0 / r) if r else np.zeros(0, np.float32)
        # r points evenly along the perimeter of the unit square, as (u, v) in [0, 1]
        side, pos = np.floor(t).astype(int), t - np.floor(t)
        ring = np.zeros((r, 2), np.float32)
        ring[side == 0] = np.stack([pos[side == 0], np.zeros((side == 0).sum())], -1)
        ring[side == 1] = np.stack([np.ones((side == 1).sum()), pos[side == 1]], -1)
        ring[side == 2] = np.stack([1.0 - pos[side == 2], np.ones((side == 2).sum())], -1)
        ring[side == 3] = np.stack([np.zeros((side == 3).sum()), 1.0 - pos[side == 3]], -1)
        self._ring = ring

    def member(self) -> PassMember:
        """A new box tracker of this pass."""
        return PassMember(self)

    def gray(self, image: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """The grey image of ``image`` (converted once: the last image's grey is cached).

        Raises
        ------
        TrackingError
            When the image is not an (H, W) or (H, W, 3) uint8 array.
        """
        with self._lock:  # the group tracker may start its trackers from a thread pool: one conversion each
            if self._last is not None and self._last[0] is image:
                return self._last[1]
            _check_image(image)
            if image.ndim == 3:
                gray: NDArray[Any] = (cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.shape[2] == 3
                                      else image[:, :, 0])
            else:
                gray = image
            gray = np.ascontiguousarray(gray)
            self._last = (image, gray)
            return gray

    def update(self, members: Sequence[PassMember], image: NDArray[np.uint8]) -> list[Box | None]:
        """Track every member into ``image``: one LK pass per previous image they share (normally one).

        Raises
        ------
        TrackingError
            When the image is not an (H, W) or (H, W, 3) uint8 array.
        """
        cur = self.gray(image)
        out: list[Box | None] = [None] * len(members)
        by_prev: dict[int, list[int]] = {}
        for k, m in enumerate(members):
            if m.box is None or m.prev is None:
                continue
            if m.prev.shape != cur.shape:
                m.lose(f'image size changed to {cur.shape[1]}x{cur.shape[0]}')
                continue
            by_prev.setdefault(id(m.prev), []).append(k)
        for idx in by_prev.values():
            group = [members[k] for k in idx]
            try:
                boxes = self._track(group, cur)
            except cv2.error as exc:  # degenerate input OpenCV refuses: a loss, never an exception
                reason = f'OpenCV refused the image: {str(exc).strip().splitlines()[-1]}'
                boxes = [None] * len(group)
                for m in group:
                    m.failure = reason
            for k, m, box in zip(idx, group, boxes, strict=True):
                if box is not None and not _inside(box, cur.shape[1], cur.shape[0]):
                    box, m.failure = None, 'box left the image'
                if box is None:
                    m.lose(m.failure)
                else:
                    m.box, m.prev = box, cur
                out[k] = box
        return out

    def _points(self, boxes: NDArray[np.float64], shape: tuple[int, int]) -> tuple[NDArray[Any], ...]:
        """Grid and ring points of every box (rows), their validity (in the image), and each box's zoom."""
        p = self.params
        x, y, w, h = boxes[:, 0:1], boxes[:, 1:2], boxes[:, 2:3], boxes[:, 3:4]
        side = np.maximum(w, h)
        zoom = np.minimum(p.max_zoom, p.template_size / side)  # (n, 1) template pixels per image pixel
        inner = np.stack([x + self._grid[None, :, 0] * w, y + self._grid[None, :, 1] * h], axis=-1)
        band = (p.win_size / zoom) if p.ring else np.zeros_like(zoom)  # the middle of a band of two windows
        ring = np.stack([x - band + self._ring[None, :, 0] * (w + 2 * band),
                         y - band + self._ring[None, :, 1] * (h + 2 * band)], axis=-1)
        pts = np.concatenate([inner, ring], axis=1).astype(np.float32)  # (n, P, 2)
        valid = ((pts[..., 0] >= 0) & (pts[..., 0] <= shape[1] - 1) & (pts[..., 1] >= 0)
                 & (pts[..., 1] <= shape[0] - 1))
        return pts, valid, zoom.astype(np.float32), side.astype(np.float32)

    def _track(self, group: list[PassMember], cur: NDArray[np.uint8]) -> list[Box | None]:
        """Long because: one LK pass and the vectorised MedianFlow statistics of all boxes belong together."""
        p = self.params
        prev = group[0].prev
        assert prev is not None
        boxes = np.array([[m.box.x, m.box.y, m.box.w, m.box.h] for m in group if m.box is not None], np.float64)
        pts, valid, zoom, side = self._points(boxes, (int(cur.shape[0]), int(cur.shape[1])))
        n, total = pts.shape[:2]
        g2 = p.grid ** 2
        # LK on the part of the images that holds the points (plus the pyramid's reach): less to build
        reach = p.win_size * 2 ** p.max_level
        x0 = max(0, int(np.floor(pts[..., 0][valid].min(initial=0.0))) - reach) if valid.any() else 0
        y0 = max(0, int(np.floor(pts[..., 1][valid].min(initial=0.0))) - reach) if valid.any() else 0
        x1 = min(int(cur.shape[1]), int(np.ceil(pts[..., 0].max())) + reach + 1)
        y1 = min(int(cur.shape[0]), int(np.ceil(pts[..., 1].max())) + reach + 1)
        a, b = prev[y0:y1, x0:x1], cur[y0:y1, x0:x1]
        offset = np.array([x0, y0], np.float32)
        flat = np.ascontiguousarray((pts - offset).reshape(-1, 1, 2))
        win = (p.win_size, p.win_size)
        fwd, st1, err = cv2.calcOpticalFlowPyrLK(a, b, flat, None, winSize=win, maxLevel=p.max_level,
                                                 criteria=_LK_CRITERIA, minEigThreshold=p.min_eig)
        # the forward-backward check only for the box points (the ring's background motion needs no more)
        inner_fwd = np.ascontiguousarray(fwd.reshape(n, total, 2)[:, :g2].reshape(-1, 1, 2))
        back, st2, _ = cv2.calcOpticalFlowPyrLK(b, a, inner_fwd, None, winSize=win, maxLevel=p.max_level,
                                                criteria=_LK_CRITERIA, minEigThreshold=p.min_eig)
        self.passes += 1
        p1 = fwd.reshape(n, total, 2) + offset
        fb = np.full((n, total), 0.0, np.float32)
        fb[:, :g2] = np.linalg.norm(pts[:, :g2] - (back.reshape(n, g2, 2) + offset), axis=2) * zoom
        res = err.reshape(n, total)
        back_ok = np.ones((n, total), bool)
        back_ok[:, :g2] = st2.reshape(n, g2) == 1
        ok = valid & (st1.reshape(n, total) == 1) & back_ok & np.isfinite(fb) & np.isfinite(res)
        d = (p1 - pts) * zoom[:, :, None]  # displacements in template pixels
        box_ok, d_in, fb_in, res_in = ok[:, :g2], d[:, :g2], fb[:, :g2], res[:, :g2]
        reliable = box_ok & (fb_in <= p.max_fb_error) & (res_in <= p.max_residual)
        n_ok, n_rel = box_ok.sum(1), reliable.sum(1)
        alive = (n_rel >= p.min_points) & (n_rel >= p.min_reliable * n_ok)
        # MedianFlow's filter: the better half by forward-backward error and by the residual
        fb_med = _nanmedian(np.where(reliable, fb_in, np.nan), 1)[:, None]
        res_med = _nanmedian(np.where(reliable, res_in, np.nan), 1)[:, None]
        sel = reliable & (fb_in <= fb_med) & (res_in <= res_med)
        sel = np.where((sel.sum(1) < 3)[:, None], reliable, sel)
        if p.ring:
            bsel = ok[:, g2:] & (res[:, g2:] <= p.max_residual)
            d_bg = _nanmedian(np.where(bsel[:, :, None], d[:, g2:], np.nan), 1)  # (n, 2)
            moving = sel & (np.linalg.norm(d_in - d_bg[:, None, :], axis=2) > p.background_tolerance)
            use = (bsel.sum(1) >= p.min_points) & (moving.sum(1) >= np.maximum(3, p.min_moving * sel.sum(1)))
            sel = np.where(use[:, None], moving, sel)
        dq = np.where(sel[:, :, None], d_in, np.nan)
        shift = _nanmedian(dq, 1)  # (n, 2) template pixels
        spread = _nanmedian(np.linalg.norm(dq - shift[:, None, :], axis=2), 1)
        tside = side[:, 0] * zoom[:, 0]
        q0 = np.where(sel[:, :, None], pts[:, :g2], np.nan)
        q1 = np.where(sel[:, :, None], p1[:, :g2], np.nan)
        i, j = np.triu_indices(g2, k=1)
        d0 = np.linalg.norm(q0[:, i] - q0[:, j], axis=2)
        d1 = np.linalg.norm(q1[:, i] - q1[:, j], axis=2)
        scale = _nanmedian(np.where(d0 > 1e-3, d1 / np.where(d0 > 1e-3, d0, 1.0), np.nan), 1)
        scale = np.where(np.isfinite(scale), scale, 1.0)
        scale = np.clip(scale, 1.0 / p.max_scale_change, p.max_scale_change)
        out: list[Box | None] = []
        for k, m in enumerate(group):
            if not alive[k]:
                m.failure = f'{int(n_rel[k])} of {int(n_ok[k])} points passed the forward-backward and residual checks'
                out.append(None)
                continue
            if not spread[k] <= p.max_spread * tside[k]:
                m.failure = f'displacements spread {float(spread[k]):.2f}'
                out.append(None)
                continue
            box = m.box
            assert box is not None
            dx, dy = float(shift[k, 0] / zoom[k, 0]), float(shift[k, 1] / zoom[k, 0])
            nw, nh = box.w * float(scale[k]), box.h * float(scale[k])
            cx, cy = box.x + box.w / 2 + dx, box.y + box.h / 2 + dy
            new = Box(cx - nw / 2, cy - nh / 2, nw, nh)
            m.points_used = int(sel[k].sum())
            if not _finite_box(new):
                m.failure = 'box not finite'
                out.append(None)
                continue
            out.append(new)
        return out


def update_trackers(trackers: Sequence[Any], images: Sequence[NDArray[np.uint8]],
                    update_one: Any) -> list[Box | None]:
    """Update every tracker on its image: ``PassMember`` s in one pass per (pass, image), the others through
    ``update_one`` (a function of the list of (tracker, image) pairs returning their results in order, e.g.
    a thread pool's map)."""
    results: list[Box | None] = [None] * len(trackers)
    batches: dict[tuple[int, int], list[int]] = {}
    others: list[int] = []
    for k, (tr, image) in enumerate(zip(trackers, images, strict=True)):
        if isinstance(tr, PassMember):
            batches.setdefault((id(tr.flow_pass), id(image)), []).append(k)
        else:
            others.append(k)
    for idx in batches.values():
        first = trackers[idx[0]]
        for k, box in zip(idx, first.flow_pass.update([trackers[k] for k in idx], images[idx[0]]), strict=True):
            results[k] = box
    if others:
        for k, box in zip(others, update_one([(trackers[k], images[k]) for k in others]), strict=True):
            results[k] = box
    return results


__all__ = ['FlowPass', 'PassMember', 'PassParams', 'update_trackers']
