"""The state the group tracker keeps per frame and per tracked group, and OpenCV tracker calls that fail instead
of raising (ROS-free; used by :mod:`zone_group_ros.tracking.group_tracker`)."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.tracking.visual import VisualTracker
from zone_group_ros.types import Box


@dataclass(eq=False)
class Frame:
    index: int
    stamp: float
    image: NDArray[np.uint8] | None  # None: not decoded (coasted under overload)
    tag: Any
    is_keyframe: bool
    size: tuple[int, int]  # width, height
    coast: bool = False
    emitted: bool = False


@dataclass(eq=False)
class Track:
    id: int
    member_ids: tuple[int, ...]
    zone: int
    box: Box
    first_index: int
    first_stamp: float
    scale: float
    last_stamp: float
    history: deque[tuple[int, Box]]
    # key -1: the whole group; otherwise a member's pedestrian id (track_individuals)
    trackers: dict[int, VisualTracker] = field(default_factory=dict)
    member_boxes: dict[int, Box] = field(default_factory=dict)
    active: bool = True
    misses: int = 0
    velocity: tuple[float, float] = (0.0, 0.0)
    has_velocity: bool = False
    skipped: bool = False  # not updated on the last frame (max_groups_per_frame): output as coasted

    def box_at(self, index: int) -> Box:
        """The box at the newest recorded frame not after ``index`` (the oldest known otherwise)."""
        best = self.history[0][1] if self.history else self.box
        for i, box in self.history:
            if i <= index:
                best = box
        return best


def clip(box: Box, width: int, height: int) -> Box | None:
    """The part of ``box`` inside the image, or None when less than a pixel wide or high remains."""
    if not all(math.isfinite(v) for v in (box.x, box.y, box.w, box.h)):
        return None
    x1, y1 = max(0.0, box.x), max(0.0, box.y)
    x2, y2 = min(float(width), box.x2), min(float(height), box.y2)
    if x2 - x1 < 1.0 or y2 - y1 < 1.0:
        return None
    return Box(x1, y1, x2 - x1, y2 - y1)


def scaled(box: Box, s: float) -> Box:
    return Box(box.x * s, box.y * s, box.w * s, box.h * s)


def safe_init(tracker: VisualTracker, image: NDArray[np.uint8], box: Box) -> bool:
    """``tracker.init``; False when OpenCV refuses (cv2.error on a box or image too small for it)."""
    try:
        tracker.init(image, box)
    except cv2.error:
        return False
    return True


def safe_update(tracker: VisualTracker, image: NDArray[np.uint8]) -> Box | None:
    """``tracker.update``; a cv2.error (an image smaller than the tracker's window) is a lost track."""
    try:
        return tracker.update(image)
    except cv2.error:
        return None
