"""Detector evaluation against ground truth: optimal IoU matching, recall / precision, MOT ignore regions, timing."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Final

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.detection.base import Detector, FloatArray
from zone_group_ros.types import Box, Pedestrian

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
    #: what was detected in each frame, in the original image's pixels (before ``scale``)
    pedestrians: tuple[tuple[Pedestrian, ...], ...] = ()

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
    found: list[tuple[Pedestrian, ...]] = []
    n_frames = n_dets = 0
    for image, truth, ignore in samples:
        if scale != 1.0:
            image = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA).astype(np.uint8,
                                                                                                  copy=False)
        start = time.perf_counter()
        peds = detector.detect(image)
        times.append(1000.0 * (time.perf_counter() - start))
        boxes = [Box(p.box.x / scale, p.box.y / scale, p.box.w / scale, p.box.h / scale) for p in peds]
        found.append(tuple(Pedestrian(p.id, b, p.score, p.class_name, p.visibility) for p, b in zip(peds, boxes)))
        counts = counts + match_detections(boxes, truth, ignore, iou)
        n_frames += 1
        n_dets += len(boxes)
    return DetectionRun(counts, n_frames, n_dets, tuple(times), tuple(found))


