"""The ``hog`` backend: OpenCV's HOG + linear SVM people detector (no weights), boxes shrunk to the person."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Final

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.detection.base import (
    DEFAULT_SCORE_THRESHOLDS,
    Configurable,
    check_common,
    check_image,
    check_iou,
    nms,
    to_pedestrians,
)
from zone_group_ros.errors import ConfigError
from zone_group_ros.types import Pedestrian

# ---------------------------------------------------------------------------------------------------------------
# HOG (OpenCV)

#: Where the person sits in a HOG detection window, as fractions of the window cut from each side. Dalal & Triggs
#: (CVPR 2005) trained the 64x128 window with "about 16 pixels of margin around the person on all four sides"
#: (0.25 of the width, 0.125 of the height); measured on MOT17 (86 OpenCV HOG windows at 960x540 matched to
#: ground-truth people at least 70 % visible, medians; tools/measure_hog_shrink.py) the cuts are left 0.229,
#: right 0.217, top 0.125, bottom 0.143. The defaults are those medians, so that the bottom edge, the foot line the
#: zones use, lies at the feet rather than 0.14 of a height below them.
HOG_SHRINK_SIDE: Final[float] = 0.22
HOG_SHRINK_TOP: Final[float] = 0.125
HOG_SHRINK_BOTTOM: Final[float] = 0.14


def shrink_box(x: float, y: float, w: float, h: float, side: float = HOG_SHRINK_SIDE, top: float = HOG_SHRINK_TOP,
               bottom: float = HOG_SHRINK_BOTTOM) -> tuple[float, float, float, float]:
    """Cut ``side`` x w from the left and the right of an (x, y, w, h) box, ``top`` x h and ``bottom`` x h."""
    return (x + side * w, y + top * h, w * (1.0 - 2.0 * side), h * (1.0 - top - bottom))


class HOGDetector(Configurable):
    """OpenCV's HOG + linear SVM people detector (``cv2.HOGDescriptor.getDefaultPeopleDetector``).

    Parameters
    ----------
    score_threshold
        Minimum SVM margin (HOG's "weight").
    win_stride, padding, scale
        ``detectMultiScale`` settings: window stride and padding in pixels, pyramid scale step (1.05: thorough,
        1.2: about 3x faster).
    upscale
        Resize the image by this factor before detection (HOG misses people under ~100 px tall; 2.0 finds them
        at 4x the cost). Boxes are mapped back to the original image.
    shrink_side, shrink_top, shrink_bottom
        Fractions of the HOG window cut to get the person box (see :data:`HOG_SHRINK_SIDE`).
    nms_iou
        Overlapping windows are merged with NMS at this IoU (OpenCV's own grouping is switched off, it drops scores).
    """

    name = 'hog'

    def __init__(self, *, score_threshold: float = DEFAULT_SCORE_THRESHOLDS['hog'], classes: Sequence[str] = ('person',),
                 max_detections: int = 100, win_stride: int = 8, padding: int = 8, scale: float = 1.05,
                 upscale: float = 1.0, shrink_side: float = HOG_SHRINK_SIDE, shrink_top: float = HOG_SHRINK_TOP,
                 shrink_bottom: float = HOG_SHRINK_BOTTOM, nms_iou: float = 0.4) -> None:
        self.classes = check_common(score_threshold, classes, max_detections)
        if win_stride < 1 or padding < 0:
            raise ConfigError(f'win_stride must be >= 1 and padding >= 0, got {win_stride} and {padding}')
        if not scale > 1.0:
            raise ConfigError(f'scale must be > 1, got {scale}')
        if not upscale > 0.0:
            raise ConfigError(f'upscale must be > 0, got {upscale}')
        if not (0.0 <= shrink_side < 0.5 and shrink_top >= 0.0 and shrink_bottom >= 0.0
                and shrink_top + shrink_bottom < 1.0):
            raise ConfigError(f'need 0 <= shrink_side < 0.5 and shrink_top, shrink_bottom >= 0 with '
                              f'shrink_top + shrink_bottom < 1, got {shrink_side}, {shrink_top}, {shrink_bottom}')
        check_iou('nms_iou', nms_iou)
        self.score_threshold = float(score_threshold)
        self.max_detections = int(max_detections)
        self.win_stride = int(win_stride)
        self.padding = int(padding)
        self.scale = float(scale)
        self.upscale = float(upscale)
        self.shrink = (float(shrink_side), float(shrink_top), float(shrink_bottom))
        self.nms_iou = float(nms_iou)
        self._hog = cv2.HOGDescriptor()
        # (the stubs type the detector as a sequence of floats; it is a float32 array, which asarray keeps as is)
        self._hog.setSVMDetector(np.asarray(cv2.HOGDescriptor.getDefaultPeopleDetector(), dtype=np.float32))

    def detect(self, bgr: NDArray[np.uint8]) -> list[Pedestrian]:
        """Detect pedestrians in a BGR image."""
        width, height = check_image(bgr)
        image: NDArray[Any] = bgr  # OpenCV's stubs type its results as arrays of any number type
        if self.upscale != 1.0:
            image = cv2.resize(bgr, None, fx=self.upscale, fy=self.upscale,
                               interpolation=cv2.INTER_LINEAR if self.upscale > 1 else cv2.INTER_AREA)
        if image.shape[0] < 128 or image.shape[1] < 64:
            return []
        rects, weights = self._hog.detectMultiScale(
            image, hitThreshold=0.0, winStride=(self.win_stride, self.win_stride),
            padding=(self.padding, self.padding), scale=self.scale, groupThreshold=0)
        if len(rects) == 0:
            return []
        xywh = np.asarray(rects, dtype=np.float64).reshape(-1, 4) / self.upscale
        scores = np.asarray(weights, dtype=np.float64).reshape(-1)
        boxes = np.array([shrink_box(x, y, w, h, *self.shrink) for x, y, w, h in xywh])
        xyxy = np.column_stack([boxes[:, 0], boxes[:, 1], boxes[:, 0] + boxes[:, 2], boxes[:, 1] + boxes[:, 3]])
        keep = nms(xyxy, scores, self.nms_iou)
        return to_pedestrians(xyxy[keep], scores[keep], ['person'] * len(keep), width, height,
                              self.score_threshold, self.classes, self.max_detections)


