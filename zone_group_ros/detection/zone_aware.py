"""The ``zone_hog`` backend: HOG that spends its pixels where the zones say people are small.

The grouping's far filter drops every foot line above ``far_line`` x image height (the paper's far-away line,
``horizon_ratio`` 0.5), and near that line people are small: in the demo's scene 20-60 px tall, where OpenCV's
64x128 HOG window finds nobody under ~96 px. So instead of one HOG pass over the whole frame, three passes over
horizontal bands of a copy at most ``work_width`` wide, merged by NMS:

1. near: from ``near_above`` x height above the far line (default 0.5: the top of the frame, since tall near
   people reach far above the line: to 0.35 x height on MOT17-09) to the bottom, at scale 1 (people of ~96 px+);
2. far band: ``band`` = (above, below) the far line, upscaled ``band_upscale`` times (2: people of ~48 px);
3. small band: ``small_band`` around the far line, upscaled ``small_upscale`` times, with OpenCV's Daimler
   48x96 people model (``cv2.HOGDescriptor_getDaimlerPeopleDetector``: 2x finds people of ~36 px), whose
   margins run higher on clutter: its scores count ``small_offset`` less.

Nothing above the topmost band is looked at (the far filter discards those people anyway; with a smaller
``near_above`` that saves the near pass's rows too). The upscaled passes only see thin bands, so their pyramids
are short: the three passes cost about 1.5 plain HOG passes. Boxes cut by a band's inner edge are dropped (the
pass that holds the whole person finds it). Measured choices are in ``docs/detector.md``: on the demo's 15
keyframes (960x540) pedestrian recall rose from 0.227 (plain HOG) to 0.62 at precision 0.92; the misses left
are mostly people less than half visible.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.detection.base import (
    DEFAULT_SCORE_THRESHOLDS,
    Configurable,
    FloatArray,
    check_common,
    check_image,
    nms,
    to_pedestrians,
    touches_inner_edge,
)
from zone_group_ros.detection.hog import HOG_SHRINK_BOTTOM, HOG_SHRINK_SIDE, HOG_SHRINK_TOP, shrink_box
from zone_group_ros.errors import ConfigError
from zone_group_ros.types import Pedestrian

#: Where the person sits in a Daimler 48x96 window (fractions cut from each side: side, top, bottom), medians of
#: 572 Daimler windows (score > 0.5) on the demo scene's keyframes that held a >= 70 % visible person.
DAIMLER_SHRINK: Final[tuple[float, float, float]] = (0.18, 0.10, 0.10)
#: Default band placement, fractions of the image height relative to the far line (negative: above it).
DEFAULT_BAND: Final[tuple[float, float]] = (0.04, 0.12)
DEFAULT_SMALL_BAND: Final[tuple[float, float]] = (0.03, 0.08)


@dataclass(frozen=True, slots=True)
class Pass:
    """One HOG pass: rows ``far line - above x H`` to ``far line + below x H``, resized ``upscale`` times."""

    model: str  # 'default' (64x128) or 'daimler' (48x96)
    above: float
    below: float
    upscale: float
    offset: float = 0.0


def _hog(model: str) -> cv2.HOGDescriptor:
    if model == 'daimler':
        hog = cv2.HOGDescriptor((48, 96), (16, 16), (8, 8), (8, 8), 9)
        weights = cv2.HOGDescriptor.getDaimlerPeopleDetector()
    else:
        hog = cv2.HOGDescriptor()
        weights = cv2.HOGDescriptor.getDefaultPeopleDetector()
    hog.setSVMDetector(np.asarray(weights, dtype=np.float32))
    return hog


def _band(name: str, value: Sequence[float]) -> tuple[float, float]:
    above, below = (float(v) for v in value)
    if not (np.isfinite(above) and np.isfinite(below) and -1.0 <= -above < below <= 1.0):
        raise ConfigError(f'{name} must be (above, below) fractions of the image height with -above < below, '
                          f'each in [-1, 1], got {list(value)}')
    return above, below


class ZoneHOGDetector(Configurable):
    """HOG passes over the bands the far line defines (see the module docstring).

    Parameters
    ----------
    score_threshold, classes, max_detections
        Output filter (SVM margins, as ``hog``'s).
    far_line
        The far filter's line, a fraction of the image height (the grouping's ``horizon_ratio``), in [0, 1).
    work_width
        Frames wider than this are resized to it first (pixels; 0: never), so 1080p costs what 960x540 does.
    near_above
        The near pass starts this fraction of the height above the far line, in [0, 1].
    band, band_upscale
        The far band (above, below the far line, fractions of the height) and its upscale factor (> 0).
    small_band, small_upscale, small_offset
        The Daimler pass's band, upscale (0: no Daimler pass) and the amount subtracted from its scores.
    scale, nms_iou
        HOG pyramid step (> 1) and the IoU of the final merge.
    """

    name = 'zone_hog'

    def __init__(self, *, score_threshold: float = DEFAULT_SCORE_THRESHOLDS['zone_hog'],
                 classes: Sequence[str] = ('person',), max_detections: int = 100, far_line: float = 0.5,
                 work_width: int = 960, near_above: float = 0.5,
                 band: Sequence[float] = DEFAULT_BAND, band_upscale: float = 2.0,
                 small_band: Sequence[float] = DEFAULT_SMALL_BAND, small_upscale: float = 2.0,
                 small_offset: float = 1.0, scale: float = 1.05, nms_iou: float = 0.4) -> None:
        self.classes = check_common(score_threshold, classes, max_detections)
        if not 0.0 <= far_line < 1.0:
            raise ConfigError(f'far_line must be in [0, 1), got {far_line}')
        if isinstance(work_width, bool) or not isinstance(work_width, int) or work_width < 0:
            raise ConfigError(f'work_width must be an integer >= 0, got {work_width!r}')
        if not 0.0 <= near_above <= 1.0:
            raise ConfigError(f'near_above must be in [0, 1], got {near_above}')
        if not (band_upscale > 0.0 and np.isfinite(band_upscale)):
            raise ConfigError(f'band_upscale must be > 0 and finite, got {band_upscale}')
        if not (small_upscale >= 0.0 and np.isfinite(small_upscale)):
            raise ConfigError(f'small_upscale must be >= 0 and finite (0: no Daimler pass), got {small_upscale}')
        if not np.isfinite(small_offset):
            raise ConfigError(f'small_offset must be finite, got {small_offset}')
        if not scale > 1.0 or not np.isfinite(scale):
            raise ConfigError(f'scale must be > 1, got {scale}')
        if not 0.0 < nms_iou <= 1.0:
            raise ConfigError(f'nms_iou must be in (0, 1], got {nms_iou}')
        self.score_threshold = float(score_threshold)
        self.max_detections = int(max_detections)
        self.far_line = float(far_line)
        self.work_width = int(work_width)
        self.scale = float(scale)
        self.nms_iou = float(nms_iou)
        self.passes = [Pass('default', float(near_above), 1.0, 1.0),
                       Pass('default', *_band('band', band), float(band_upscale))]
        if small_upscale > 0.0:
            self.passes.append(Pass('daimler', *_band('small_band', small_band), float(small_upscale),
                                    -float(small_offset)))
        self._hogs = {m: _hog(m) for m in {p.model for p in self.passes}}

    def _run(self, image: NDArray[np.uint8], p: Pass) -> tuple[FloatArray, FloatArray]:
        """One pass on the work image: (N, 4) x1y1x2y2 boxes in its pixels and scores (offset applied)."""
        height, width = image.shape[:2]
        line = self.far_line * height
        top = int(max(0.0, round(line - p.above * height)))
        bottom = int(min(float(height), round(line + p.below * height)))
        hog = self._hogs[p.model]
        win_w, win_h = hog.winSize
        empty = (np.zeros((0, 4)), np.zeros(0))
        if bottom - top < 1:
            return empty
        crop: NDArray[Any] = image[top:bottom]
        if p.upscale != 1.0:
            crop = cv2.resize(crop, None, fx=p.upscale, fy=p.upscale,
                              interpolation=cv2.INTER_LINEAR if p.upscale > 1.0 else cv2.INTER_AREA)
        if crop.shape[0] < win_h or crop.shape[1] < win_w:
            return empty
        rects, weights = hog.detectMultiScale(crop, hitThreshold=0.0, winStride=(8, 8), padding=(8, 8),
                                              scale=self.scale, groupThreshold=0)
        if len(rects) == 0:
            return empty
        cuts = DAIMLER_SHRINK if p.model == 'daimler' else (HOG_SHRINK_SIDE, HOG_SHRINK_TOP, HOG_SHRINK_BOTTOM)
        xywh = np.asarray(rects, dtype=np.float64).reshape(-1, 4) / p.upscale
        b = np.array([shrink_box(x, y, w, h, *cuts) for x, y, w, h in xywh]).reshape(-1, 4)
        xyxy = np.column_stack([b[:, 0], b[:, 1] + top, b[:, 0] + b[:, 2], b[:, 1] + b[:, 3] + top])
        scores = np.asarray(weights, dtype=np.float64).reshape(-1) + p.offset
        cut = touches_inner_edge(xyxy, (0, top, width, bottom), width, height, margin=2.0)
        return xyxy[~cut], scores[~cut]

    def detect(self, bgr: NDArray[np.uint8]) -> list[Pedestrian]:
        """Detect pedestrians in a BGR image."""
        width, height = check_image(bgr)
        ratio = self.work_width / width if self.work_width and width > self.work_width else 1.0
        image: NDArray[Any] = bgr
        if ratio != 1.0:
            image = cv2.resize(bgr, (self.work_width, max(1, round(height * ratio))), interpolation=cv2.INTER_AREA)
        found = [self._run(image, p) for p in self.passes]
        boxes = np.concatenate([f[0] for f in found]) / ratio
        scores = np.concatenate([f[1] for f in found])
        keep = nms(boxes, scores, self.nms_iou)
        return to_pedestrians(boxes[keep], scores[keep], ['person'] * len(keep), width, height,
                              self.score_threshold, self.classes, self.max_detections)
