"""The ``ssdlite`` backend: SSDLite-MobileNetV2 person model (ONNX, onnxruntime), optionally tiled."""

from __future__ import annotations

import importlib.resources
from collections.abc import Sequence
from pathlib import Path
from typing import Final

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.detection.base import (
    DEFAULT_SCORE_THRESHOLDS,
    Configurable,
    FloatArray,
    check_common,
    check_image,
    check_iou,
    nms,
    tile_windows,
    to_pedestrians,
    touches_inner_edge,
)
from zone_group_ros.errors import ConfigError, DetectorError
from zone_group_ros.types import Pedestrian

SSDLITE_MODEL_NAME: Final[str] = 'ssdlite_mobilenet_v2_person.onnx'
SSDLITE_INPUT_SIZE: Final[int] = 300
# ---------------------------------------------------------------------------------------------------------------
# SSDLite (onnxruntime)


def default_ssdlite_model() -> Path:
    """Path of the ONNX model shipped in the package."""
    return Path(str(importlib.resources.files('zone_group_ros') / 'models' / SSDLITE_MODEL_NAME))


class SSDLiteDetector(Configurable):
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
        self.classes = check_common(score_threshold, classes, max_detections)
        check_iou('nms_iou', nms_iou)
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


