"""What every detector backend shares: the ``Detector`` protocol, input checks, NMS, tiling and the final
filtering into pedestrians (sorted by score, clipped, class and threshold filtered, cut to ``max_detections``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Final, Protocol, runtime_checkable

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.errors import ConfigError, DetectorError
from zone_group_ros.types import Box, Pedestrian

FloatArray = NDArray[np.float64]

BACKENDS: Final[tuple[str, ...]] = ('fasterrcnn', 'hog', 'onnx', 'ssdlite', 'zone_hog')
#: zone_hog: the best-measured CPU detector on the demo scene and MOT17 (docs/detector.md).
DEFAULT_BACKEND: Final[str] = 'zone_hog'
#: Score thresholds used when none is given. Scores are not comparable between backends: SSDLite, Faster R-CNN and
#: YOLO give probabilities, HOG gives the linear SVM's margin (roughly -0.5 to 3). onnx: Ultralytics' default 0.25.
#: zone_hog: chosen on the demo scene's keyframes, with MOT17 as a check (docs/detector.md).
DEFAULT_SCORE_THRESHOLDS: Final[dict[str, float]] = {'ssdlite': 0.3, 'hog': 0.3, 'fasterrcnn': 0.5, 'onnx': 0.25,
                                                     'zone_hog': 0.3}
#: The settings a built detector takes between detections (:meth:`Detector.configure`); the others need a new one.
LIVE_SETTINGS: Final[dict[str, tuple[str, ...]]] = {
    'fasterrcnn': ('score_threshold', 'max_detections', 'classes'),
    'hog': ('score_threshold', 'max_detections', 'classes'),
    'onnx': ('score_threshold', 'max_detections', 'classes', 'nms_iou'),
    'ssdlite': ('score_threshold', 'max_detections', 'classes', 'tiling'),
    'zone_hog': ('score_threshold', 'max_detections', 'classes'),
}


@runtime_checkable
class Detector(Protocol):
    """What every backend provides."""

    name: str

    def detect(self, bgr: NDArray[np.uint8]) -> list[Pedestrian]:
        """Detect pedestrians in an (H, W, 3) uint8 BGR image; ids are the detection indices (0, 1, ...)."""
        ...

    def configure(self, **settings: Any) -> None:
        """Change settings of the built detector (its :data:`LIVE_SETTINGS`), validated as the constructor does."""
        ...


class Configurable:
    """The :meth:`Detector.configure` of the backends: the output filter and the few other settings that apply
    from the next detection on (:data:`LIVE_SETTINGS` of the backend's ``name``)."""

    name: str
    score_threshold: float
    max_detections: int
    classes: tuple[str, ...]

    def configure(self, **settings: Any) -> None:
        """Change the given settings, all or none: ``score_threshold`` (None: the backend's default),
        ``max_detections``, ``classes``, and ``tiling`` (ssdlite) or ``nms_iou`` (onnx).

        Raises
        ------
        ConfigError
            On a setting the backend does not take while built, or an invalid value (nothing is changed).
        """
        allowed = LIVE_SETTINGS[self.name]
        unknown = sorted(set(settings) - set(allowed))
        if unknown:
            raise ConfigError(f"detector backend '{self.name}' cannot change {', '.join(unknown)} once built "
                              f"(it can change: {', '.join(allowed)})")
        score = settings.get('score_threshold', self.score_threshold)
        score = DEFAULT_SCORE_THRESHOLDS[self.name] if score is None else float(score)
        max_detections = settings.get('max_detections', self.max_detections)
        classes = check_common(score, settings.get('classes', self.classes), max_detections)
        if 'nms_iou' in settings:
            check_iou('nms_iou', float(settings['nms_iou']))
        self.score_threshold, self.max_detections, self.classes = score, int(max_detections), classes
        if 'nms_iou' in settings:
            self.nms_iou = float(settings['nms_iou'])
        if 'tiling' in settings:
            self.tiling = bool(settings['tiling'])


# ---------------------------------------------------------------------------------------------------------------
# Shared helpers: checks, NMS, tiling, filtering


def check_image(bgr: NDArray[np.uint8]) -> tuple[int, int]:
    """Return (width, height) of an (H, W, 3) uint8 image.

    Raises
    ------
    DetectorError
        When the array is not an (H, W, 3) uint8 image with a positive size.
    """
    if bgr.ndim != 3 or bgr.shape[2] != 3 or bgr.dtype != np.uint8 or bgr.shape[0] == 0 or bgr.shape[1] == 0:
        raise DetectorError(f'expected an (H, W, 3) uint8 BGR image, got shape {bgr.shape} dtype {bgr.dtype}')
    return int(bgr.shape[1]), int(bgr.shape[0])


def check_common(score_threshold: float, classes: Sequence[str], max_detections: int) -> tuple[str, ...]:
    if not math.isfinite(score_threshold):
        raise ConfigError(f'score_threshold must be finite, got {score_threshold}')
    if isinstance(max_detections, bool) or not isinstance(max_detections, int) or max_detections < 1:
        raise ConfigError(f'max_detections must be an integer >= 1, got {max_detections!r}')
    if isinstance(classes, str):
        raise ConfigError(f"classes must be a list of class names, got the string '{classes}'")
    return tuple(str(c) for c in classes)


def check_iou(name: str, value: float) -> None:
    if not 0.0 < value <= 1.0:
        raise ConfigError(f'{name} must be in (0, 1], got {value}')


def nms(boxes_xyxy: FloatArray, scores: FloatArray, iou_threshold: float) -> NDArray[np.intp]:
    """Non-maximum suppression; returns the indices kept, by descending score.

    Uses OpenCV's ``cv2.dnn.NMSBoxes`` (greedy NMS on x, y, w, h boxes).
    """
    if len(boxes_xyxy) == 0:
        return np.zeros(0, dtype=np.intp)
    xywh = np.column_stack([boxes_xyxy[:, 0], boxes_xyxy[:, 1], boxes_xyxy[:, 2] - boxes_xyxy[:, 0],
                            boxes_xyxy[:, 3] - boxes_xyxy[:, 1]])
    # NMSBoxes keeps scores strictly above a threshold >= 0 and only uses their order: shift them to >= 1.
    shifted = np.asarray(scores, dtype=np.float64) - float(np.min(scores)) + 1.0
    kept = cv2.dnn.NMSBoxes(xywh.tolist(), shifted.tolist(), 0.0, float(iou_threshold))
    keep = np.asarray(kept, dtype=np.intp).reshape(-1)
    return keep[np.argsort(-scores[keep], kind='stable')]


def tile_windows(width: int, height: int, grid: tuple[int, int] = (2, 2),
                 overlap: float = 0.25) -> list[tuple[int, int, int, int]]:
    """Overlapping tiles covering an image, as (x0, y0, x1, y1) pixel windows, row by row.

    ``grid`` is (columns, rows); neighbouring tiles share ``overlap`` of a tile's width/height.
    """
    cols, rows = grid
    if cols < 1 or rows < 1:
        raise ConfigError(f'tile grid must be at least 1x1, got {cols}x{rows}')
    if not 0.0 <= overlap < 1.0:
        raise ConfigError(f'tile_overlap must be in [0, 1), got {overlap}')
    tile_w = width / (cols - (cols - 1) * overlap)
    tile_h = height / (rows - (rows - 1) * overlap)
    windows = []
    for r in range(rows):
        for c in range(cols):
            x0 = round(c * tile_w * (1.0 - overlap))
            y0 = round(r * tile_h * (1.0 - overlap))
            x1 = width if c == cols - 1 else round(x0 + tile_w)
            y1 = height if r == rows - 1 else round(y0 + tile_h)
            windows.append((x0, y0, x1, y1))
    return windows


def touches_inner_edge(box_xyxy: FloatArray, window: tuple[int, int, int, int], width: int, height: int,
                       margin: float) -> NDArray[np.bool_]:
    """Which boxes (in image pixels) touch an edge of ``window`` that is not also an image edge.

    A tile cuts the people on its borders; their partial boxes would survive NMS beside the whole box found in the
    full frame or the neighbouring tile, so tiled detection drops them.
    """
    x0, y0, x1, y1 = window
    hit = np.zeros(len(box_xyxy), dtype=bool)
    if x0 > 0:
        hit |= box_xyxy[:, 0] <= x0 + margin
    if y0 > 0:
        hit |= box_xyxy[:, 1] <= y0 + margin
    if x1 < width:
        hit |= box_xyxy[:, 2] >= x1 - margin
    if y1 < height:
        hit |= box_xyxy[:, 3] >= y1 - margin
    return hit


def to_pedestrians(boxes_xyxy: FloatArray, scores: FloatArray, class_names: Sequence[str], width: int, height: int,
                   score_threshold: float, classes: tuple[str, ...], max_detections: int) -> list[Pedestrian]:
    """Clip, filter (score, class, empty boxes), sort by score and cut; ids are the resulting indices.

    ``classes`` empty means every class.
    """
    out: list[Pedestrian] = []
    if len(boxes_xyxy) == 0:
        return out
    clipped = boxes_xyxy.astype(np.float64).copy()
    clipped[:, [0, 2]] = np.clip(clipped[:, [0, 2]], 0.0, float(width))
    clipped[:, [1, 3]] = np.clip(clipped[:, [1, 3]], 0.0, float(height))
    for i in np.argsort(-np.asarray(scores, dtype=np.float64), kind='stable'):
        x1, y1, x2, y2 = (float(v) for v in clipped[i])
        if scores[i] < score_threshold or x2 - x1 <= 0.0 or y2 - y1 <= 0.0:
            continue
        if classes and class_names[i] not in classes:
            continue
        out.append(Pedestrian(id=len(out), box=Box(x1, y1, x2 - x1, y2 - y1), score=float(scores[i]),
                              class_name=class_names[i]))
        if len(out) == max_detections:
            break
    return out


