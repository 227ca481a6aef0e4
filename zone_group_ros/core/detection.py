"""Pedestrian detectors: one ``detect(bgr) -> list[Pedestrian]`` protocol, three backends and a factory.

The paper (Section III-A) detects pedestrians with Faster R-CNN on every keyframe; its groups are then built from the
boxes' foot points. The backends here:

- ``ssdlite`` (default, offline): SSDLite-MobileNetV2 person model (MIT, converted to ONNX once, see
  ``docs/ssdlite-onnx.md``) run with onnxruntime; optional tiling (the full frame plus overlapping tiles, merged
  with NMS) for the small, far-away pedestrians a 300x300 input misses.
- ``hog``: OpenCV's HOG + linear SVM people detector (no weights); its boxes are shrunk from the detection
  window's margin (see :data:`HOG_SHRINK_SIDE`).
- ``fasterrcnn``: the paper's detector, torchvision ``fasterrcnn_resnet50_fpn`` (optional dependency: torch and
  torchvision), COCO weights from a local state-dict file or torchvision's own download.

Every backend returns the pedestrians sorted by descending score, with ``id`` = index in that order, boxes clipped
to the image, filtered by score threshold and class and cut to ``max_detections``. The ``ground_truth`` oracle of the
detector node is not a detector (it republishes recorded boxes) and lives in the node.
"""

from __future__ import annotations

import importlib.resources
import inspect
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, Protocol, runtime_checkable

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.core.types import Box, Pedestrian
from zone_group_ros.errors import ConfigError, DetectorError

FloatArray = NDArray[np.float64]

BACKENDS: Final[tuple[str, ...]] = ('fasterrcnn', 'hog', 'ssdlite')
DEFAULT_BACKEND: Final[str] = 'ssdlite'
#: Score thresholds used when none is given. Scores are not comparable between backends: SSDLite and Faster R-CNN
#: give probabilities, HOG gives the linear SVM's margin (roughly -0.5 to 3).
DEFAULT_SCORE_THRESHOLDS: Final[dict[str, float]] = {'ssdlite': 0.3, 'hog': 0.3, 'fasterrcnn': 0.5}
SSDLITE_MODEL_NAME: Final[str] = 'ssdlite_mobilenet_v2_person.onnx'
SSDLITE_INPUT_SIZE: Final[int] = 300
TORCH_INSTALL_HINT: Final[str] = 'pip install torch==2.14.1 torchvision==0.29.1'


@runtime_checkable
class Detector(Protocol):
    """What every backend provides."""

    name: str

    def detect(self, bgr: NDArray[np.uint8]) -> list[Pedestrian]:
        """Detect pedestrians in an (H, W, 3) uint8 BGR image; ids are the detection indices (0, 1, ...)."""
        ...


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


def _check_common(score_threshold: float, classes: Sequence[str], max_detections: int) -> tuple[str, ...]:
    if not math.isfinite(score_threshold):
        raise ConfigError(f'score_threshold must be finite, got {score_threshold}')
    if isinstance(max_detections, bool) or not isinstance(max_detections, int) or max_detections < 1:
        raise ConfigError(f'max_detections must be an integer >= 1, got {max_detections!r}')
    if isinstance(classes, str):
        raise ConfigError(f"classes must be a list of class names, got the string '{classes}'")
    return tuple(str(c) for c in classes)


def _check_iou(name: str, value: float) -> None:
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
    keep = cv2.dnn.NMSBoxes(xywh.tolist(), shifted.tolist(), 0.0, float(iou_threshold))
    keep = np.asarray(keep, dtype=np.intp).reshape(-1)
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


# ---------------------------------------------------------------------------------------------------------------
# SSDLite (onnxruntime)


def default_ssdlite_model() -> Path:
    """Path of the ONNX model shipped in the package."""
    return Path(str(importlib.resources.files('zone_group_ros') / 'models' / SSDLITE_MODEL_NAME))


class SSDLiteDetector:
    """SSDLite-MobileNetV2 person detector (ONNX, onnxruntime), with optional tiling.

    Parameters
    ----------
    model_path
        ONNX file; empty: the model shipped in the package.
    score_threshold, classes, max_detections
        Output filter (the model knows one class, ``person``; class ids other than 1 are named ``class_<id>``).
    tiling
        Also run on ``tile_grid`` overlapping tiles (one batched call) and merge with NMS (``nms_iou``).
    num_threads
        onnxruntime intra-op threads; 0: onnxruntime's default (one per core). The default 1 was faster than
        two on this 2-core machine while other work ran (median 26 ms vs 49-73 ms a 300x300 inference), and it
        leaves the other core to the tracker. Idle worker threads do not spin
        (``session.intra_op.allow_spinning`` 0) for the same reason.
    """

    name = 'ssdlite'

    def __init__(self, *, model_path: str | Path = '', score_threshold: float = DEFAULT_SCORE_THRESHOLDS['ssdlite'],
                 classes: Sequence[str] = ('person',), max_detections: int = 100, tiling: bool = False,
                 tile_grid: tuple[int, int] = (2, 2), tile_overlap: float = 0.25, nms_iou: float = 0.5,
                 num_threads: int = 1) -> None:
        self.classes = _check_common(score_threshold, classes, max_detections)
        _check_iou('nms_iou', nms_iou)
        tile_windows(100, 100, tile_grid, tile_overlap)  # validates grid and overlap
        if num_threads < 0:
            raise ConfigError(f'num_threads must be >= 0, got {num_threads}')
        self.score_threshold = float(score_threshold)
        self.max_detections = int(max_detections)
        self.tiling = bool(tiling)
        self.tile_grid = (int(tile_grid[0]), int(tile_grid[1]))
        self.tile_overlap = float(tile_overlap)
        self.nms_iou = float(nms_iou)
        self.model_path = Path(model_path) if str(model_path) else default_ssdlite_model()
        if not self.model_path.is_file():
            raise DetectorError(f'SSDLite model file {self.model_path} does not exist')
        import onnxruntime as ort

        options = ort.SessionOptions()
        if num_threads:
            options.intra_op_num_threads = num_threads
        options.add_session_config_entry('session.intra_op.allow_spinning', '0')
        try:
            self._session = ort.InferenceSession(str(self.model_path), sess_options=options,
                                                 providers=['CPUExecutionProvider'])
        except Exception as exc:  # onnxruntime raises its own untyped errors on a bad file
            raise DetectorError(f'cannot load SSDLite model {self.model_path}: {exc}') from exc
        self._input = self._session.get_inputs()[0].name
        self._outputs = ['detection_boxes:0', 'detection_scores:0', 'detection_classes:0', 'num_detections:0']

    def _infer(self, crops: list[NDArray[np.uint8]]) -> list[tuple[FloatArray, FloatArray, NDArray[np.int64]]]:
        """Run the model on BGR crops in one batch; per crop: normalised y1x1y2x2 boxes, scores, class ids."""
        size = (SSDLITE_INPUT_SIZE, SSDLITE_INPUT_SIZE)
        # Resize with OpenCV first: the graph's own resize of a full-HD frame costs more than the network itself.
        batch = np.stack([cv2.cvtColor(cv2.resize(c, size, interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB)
                          for c in crops])
        boxes, scores, class_ids, counts = self._session.run(self._outputs, {self._input: batch})
        out = []
        for k in range(len(crops)):
            n = int(counts[k])
            out.append((boxes[k, :n].astype(np.float64), scores[k, :n].astype(np.float64),
                        class_ids[k, :n].astype(np.int64)))
        return out

    def detect(self, bgr: NDArray[np.uint8]) -> list[Pedestrian]:
        """Detect pedestrians in a BGR image."""
        width, height = check_image(bgr)
        windows = [(0, 0, width, height)]
        if self.tiling:
            windows += tile_windows(width, height, self.tile_grid, self.tile_overlap)
        results = self._infer([bgr[y0:y1, x0:x1] for x0, y0, x1, y1 in windows])
        all_boxes, all_scores, all_ids = [], [], []
        for k, ((x0, y0, x1, y1), (norm, scores, ids)) in enumerate(zip(windows, results)):
            tw, th = x1 - x0, y1 - y0
            boxes = np.column_stack([x0 + norm[:, 1] * tw, y0 + norm[:, 0] * th,
                                     x0 + norm[:, 3] * tw, y0 + norm[:, 2] * th]) if len(norm) else np.zeros((0, 4))
            if k > 0:
                cut = touches_inner_edge(boxes, (x0, y0, x1, y1), width, height, margin=0.01 * max(tw, th))
                boxes, scores, ids = boxes[~cut], scores[~cut], ids[~cut]
            all_boxes.append(boxes)
            all_scores.append(scores)
            all_ids.append(ids)
        boxes = np.concatenate(all_boxes)
        scores = np.concatenate(all_scores)
        ids = np.concatenate(all_ids)
        if self.tiling and len(boxes):
            keep = nms(boxes, scores, self.nms_iou)
            boxes, scores, ids = boxes[keep], scores[keep], ids[keep]
        names = ['person' if i == 1 else f'class_{i}' for i in ids]
        return to_pedestrians(boxes, scores, names, width, height, self.score_threshold, self.classes,
                              self.max_detections)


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


class HOGDetector:
    """OpenCV's HOG + linear SVM people detector (``cv2.HOGDescriptor_getDefaultPeopleDetector``).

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
        self.classes = _check_common(score_threshold, classes, max_detections)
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
        _check_iou('nms_iou', nms_iou)
        self.score_threshold = float(score_threshold)
        self.max_detections = int(max_detections)
        self.win_stride = int(win_stride)
        self.padding = int(padding)
        self.scale = float(scale)
        self.upscale = float(upscale)
        self.shrink = (float(shrink_side), float(shrink_top), float(shrink_bottom))
        self.nms_iou = float(nms_iou)
        self._hog = cv2.HOGDescriptor()
        self._hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())

    def detect(self, bgr: NDArray[np.uint8]) -> list[Pedestrian]:
        """Detect pedestrians in a BGR image."""
        width, height = check_image(bgr)
        image = bgr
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
        rects = np.asarray(rects, dtype=np.float64).reshape(-1, 4) / self.upscale
        scores = np.asarray(weights, dtype=np.float64).reshape(-1)
        boxes = np.array([shrink_box(*r, *self.shrink) for r in rects])
        xyxy = np.column_stack([boxes[:, 0], boxes[:, 1], boxes[:, 0] + boxes[:, 2], boxes[:, 1] + boxes[:, 3]])
        keep = nms(xyxy, scores, self.nms_iou)
        return to_pedestrians(xyxy[keep], scores[keep], ['person'] * len(keep), width, height,
                              self.score_threshold, self.classes, self.max_detections)


# ---------------------------------------------------------------------------------------------------------------
# Faster R-CNN (torchvision, optional)


def _import_torch() -> tuple[Any, Any]:
    try:
        import torch
        import torchvision
    except ImportError as exc:
        raise DetectorError(f'the fasterrcnn backend needs torch and torchvision, which are not installed '
                            f'({exc.name}): {TORCH_INSTALL_HINT}') from exc
    return torch, torchvision


class FasterRCNNDetector:
    """torchvision ``fasterrcnn_resnet50_fpn`` (COCO), the paper's detector.

    Parameters
    ----------
    weights_path
        A ``state_dict`` file (``torch.save(model.state_dict(), path)``); ``''``: torchvision's own COCO weights
        (``weights='DEFAULT'``, downloaded once into torch's cache, so it needs network the first time);
        ``'none'``: untrained weights (tests and timing only).
    device
        ``cpu``, ``cuda`` or ``cuda:<index>``.
    min_size, max_size
        torchvision's internal resize (the shorter side is scaled to ``min_size``, the longer capped at
        ``max_size``); smaller is faster on CPU and loses small people.
    num_threads
        torch intra-op threads on CPU; 0 leaves torch's default.
    """

    name = 'fasterrcnn'

    def __init__(self, *, weights_path: str | Path = '', device: str = 'cpu',
                 score_threshold: float = DEFAULT_SCORE_THRESHOLDS['fasterrcnn'], classes: Sequence[str] = ('person',),
                 max_detections: int = 100, min_size: int = 800, max_size: int = 1333, num_threads: int = 0) -> None:
        self.classes = _check_common(score_threshold, classes, max_detections)
        if device != 'cpu' and device != 'cuda' and not (device.startswith('cuda:') and device[5:].isdigit()):
            raise ConfigError(f"device must be 'cpu', 'cuda' or 'cuda:<index>', got '{device}'")
        if min_size < 1 or max_size < min_size:
            raise ConfigError(f'need 1 <= min_size <= max_size, got {min_size} and {max_size}')
        if num_threads < 0:
            raise ConfigError(f'num_threads must be >= 0, got {num_threads}')
        torch, torchvision = _import_torch()
        if device.startswith('cuda') and not torch.cuda.is_available():
            raise DetectorError(f"device '{device}' requested but torch.cuda.is_available() is False")
        if num_threads:
            torch.set_num_threads(num_threads)
        from torchvision.models.detection import FasterRCNN_ResNet50_FPN_Weights, fasterrcnn_resnet50_fpn

        self.score_threshold = float(score_threshold)
        self.max_detections = int(max_detections)
        self.device = device
        self.category_names: list[str] = list(FasterRCNN_ResNet50_FPN_Weights.COCO_V1.meta['categories'])
        common = dict(box_score_thresh=float(np.clip(self.score_threshold, 0.0, 1.0)), min_size=int(min_size),
                      max_size=int(max_size), box_detections_per_img=max(100, self.max_detections))
        path = str(weights_path)
        if path == '':
            try:
                model = fasterrcnn_resnet50_fpn(weights=FasterRCNN_ResNet50_FPN_Weights.DEFAULT, **common)
            except Exception as exc:  # urllib / hub errors when offline
                raise DetectorError(f'cannot get torchvision\'s fasterrcnn_resnet50_fpn COCO weights ({exc}); '
                                    f'set weights_path to a local state-dict file') from exc
            self.weights = 'torchvision DEFAULT'
        else:
            model = fasterrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=91, **common)
            if path != 'none':
                self._load_state_dict(torch, model, Path(path))
            self.weights = path
        self._torch = torch
        self._model = model.to(device).eval()

    @staticmethod
    def _load_state_dict(torch: Any, model: Any, path: Path) -> None:
        if not path.is_file():
            raise DetectorError(f'weights file {path} does not exist')
        try:
            state = torch.load(path, map_location='cpu', weights_only=True)
        except Exception as exc:  # pickle / zip errors
            raise DetectorError(f'cannot read weights file {path}: {exc}') from exc
        if not isinstance(state, dict):
            raise DetectorError(f'weights file {path} holds a {type(state).__name__}, not a state_dict')
        try:
            result = model.load_state_dict(state, strict=False)
        except RuntimeError as exc:  # shape mismatches raise even when strict=False
            detail = str(exc).split('\n')[-1].strip()
            raise DetectorError(f'weights file {path} does not fit fasterrcnn_resnet50_fpn: {detail}') from exc
        if result.missing_keys or result.unexpected_keys:
            raise DetectorError(
                f'weights file {path} does not fit fasterrcnn_resnet50_fpn: {len(result.missing_keys)} missing '
                f'keys, {len(result.unexpected_keys)} unexpected keys (first: '
                f'{(list(result.missing_keys) + list(result.unexpected_keys))[0]})')

    def detect(self, bgr: NDArray[np.uint8]) -> list[Pedestrian]:
        """Detect pedestrians in a BGR image."""
        width, height = check_image(bgr)
        torch = self._torch
        rgb = np.ascontiguousarray(bgr[:, :, ::-1])
        with torch.inference_mode():
            tensor = torch.from_numpy(rgb).to(self.device).permute(2, 0, 1).float().div_(255.0)
            result = self._model([tensor])[0]
        boxes = result['boxes'].cpu().numpy().astype(np.float64)
        scores = result['scores'].cpu().numpy().astype(np.float64)
        labels = result['labels'].cpu().numpy()
        names = [self.category_names[i] if 0 <= i < len(self.category_names) else f'class_{i}' for i in labels]
        return to_pedestrians(boxes, scores, names, width, height, self.score_threshold, self.classes,
                              self.max_detections)


# ---------------------------------------------------------------------------------------------------------------
# Evaluation against ground truth


@dataclass(frozen=True, slots=True)
class DetectionCounts:
    """True positives, false positives, misses and ignored detections, summed over frames."""

    tp: int = 0
    fp: int = 0
    fn: int = 0
    ignored: int = 0

    def __add__(self, other: DetectionCounts) -> DetectionCounts:
        return DetectionCounts(self.tp + other.tp, self.fp + other.fp, self.fn + other.fn,
                               self.ignored + other.ignored)

    @property
    def recall(self) -> float:
        """tp / (tp + fn); 0 without ground truth."""
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else 0.0

    @property
    def precision(self) -> float:
        """tp / (tp + fp); 0 without detections."""
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else 0.0


def _iou_matrix(a: Sequence[Box], b: Sequence[Box]) -> FloatArray:
    return np.array([[x.iou(y) for y in b] for x in a], dtype=np.float64).reshape(len(a), len(b))


def match_detections(detections: Sequence[Box], truth: Sequence[Box], ignore: Sequence[Box] = (),
                     iou: float = 0.5) -> DetectionCounts:
    """Count one frame's detections against ground truth at an IoU threshold.

    Detections are matched one to one to ``truth`` by optimal assignment on IoU (scipy's
    ``linear_sum_assignment``), pairs under ``iou`` do not count. Unmatched detections that overlap an ``ignore``
    box (MOT17: people on vehicles, static people, distractors, reflections, rows with the consider flag 0) by at
    least ``iou`` are neither true nor false positives, as in the MOTChallenge evaluation.
    """
    from scipy.optimize import linear_sum_assignment

    matched_det: set[int] = set()
    tp = 0
    if detections and truth:
        m = _iou_matrix(detections, truth)
        rows, cols = linear_sum_assignment(m, maximize=True)
        for r, c in zip(rows, cols):
            if m[r, c] >= iou:
                matched_det.add(int(r))
                tp += 1
    rest = [d for i, d in enumerate(detections) if i not in matched_det]
    ignored = 0
    if rest and ignore:
        ignored = int(np.sum(_iou_matrix(rest, ignore).max(axis=1) >= iou))
    return DetectionCounts(tp=tp, fp=len(rest) - ignored, fn=len(truth) - tp, ignored=ignored)


#: MOT17 gt classes that are people but not counted pedestrians: person on vehicle, static person, distractor,
#: reflection. Detections on them are ignored, as in the MOTChallenge evaluation.
MOT_IGNORE_CLASSES: Final[frozenset[str]] = frozenset({'2', '7', '8', '12'})


def mot_truth_and_ignore(pedestrians: Sequence[Pedestrian]) -> tuple[list[Box], list[Box]]:
    """Split MOT17 gt rows (``read_mot_boxes``: score = consider flag) into counted pedestrians and ignore boxes.

    Counted: class 1 with the consider flag 1. Ignored: class 1 with the flag 0, and :data:`MOT_IGNORE_CLASSES`.
    """
    truth, ignore = [], []
    for p in pedestrians:
        if p.class_name == '1' and p.score > 0:
            truth.append(p.box)
        elif p.class_name == '1' or p.class_name in MOT_IGNORE_CLASSES:
            ignore.append(p.box)
    return truth, ignore


@dataclass(frozen=True, slots=True)
class DetectionRun:
    """What :func:`evaluate_detector` measured."""

    counts: DetectionCounts
    frames: int
    detections: int
    milliseconds: tuple[float, ...]  # detect() time per frame

    @property
    def mean_ms(self) -> float:
        """Mean detection time per frame."""
        return float(np.mean(self.milliseconds)) if self.milliseconds else 0.0

    @property
    def median_ms(self) -> float:
        """Median detection time per frame."""
        return float(np.median(self.milliseconds)) if self.milliseconds else 0.0


def evaluate_detector(detector: Detector, samples: Iterable[tuple[NDArray[np.uint8], Sequence[Box], Sequence[Box]]],
                      scale: float = 1.0, iou: float = 0.5) -> DetectionRun:
    """Run a detector on (image, truth boxes, ignore boxes) samples; time it and count matches at ``iou``.

    ``scale`` resizes each image before detection (the boxes are mapped back to the original image).
    """
    import time

    counts = DetectionCounts()
    times: list[float] = []
    n_frames = n_dets = 0
    for image, truth, ignore in samples:
        if scale != 1.0:
            image = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        start = time.perf_counter()
        peds = detector.detect(image)
        times.append(1000.0 * (time.perf_counter() - start))
        boxes = [Box(p.box.x / scale, p.box.y / scale, p.box.w / scale, p.box.h / scale) for p in peds]
        counts = counts + match_detections(boxes, truth, ignore, iou)
        n_frames += 1
        n_dets += len(boxes)
    return DetectionRun(counts, n_frames, n_dets, tuple(times))


# ---------------------------------------------------------------------------------------------------------------
# Factory

_FACTORIES: Final[dict[str, Callable[..., Detector]]] = {
    'fasterrcnn': FasterRCNNDetector,
    'hog': HOGDetector,
    'ssdlite': SSDLiteDetector,
}


def backend_parameters(name: str) -> tuple[str, ...]:
    """The keyword parameters a backend accepts."""
    if name not in _FACTORIES:
        raise ConfigError(f"unknown detector backend '{name}' (known: {', '.join(BACKENDS)})")
    return tuple(inspect.signature(_FACTORIES[name]).parameters)


def make_detector(name: str = DEFAULT_BACKEND, **params: Any) -> Detector:
    """Build a detector backend by name.

    Parameters
    ----------
    name
        One of :data:`BACKENDS`.
    **params
        The backend's keyword parameters (see each class); ``score_threshold=None`` means the backend's default.

    Raises
    ------
    ConfigError
        On an unknown backend, a parameter the backend does not take, or an invalid value.
    DetectorError
        When the backend cannot be built (missing model file, torch not installed, bad weights).
    """
    accepted = backend_parameters(name)
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise ConfigError(f"detector backend '{name}' does not take {', '.join(unknown)} "
                          f"(it takes: {', '.join(accepted)})")
    if params.get('score_threshold', 0.0) is None:
        params['score_threshold'] = DEFAULT_SCORE_THRESHOLDS[name]
    return _FACTORIES[name](**params)
