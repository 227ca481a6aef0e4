"""Plain data types shared by the core, the CLI and the nodes (no ROS types here).

Coordinates are image pixels, origin top-left, x right, y down. A box is (x, y, w, h) with (x, y) its
top-left corner; its *foot line* is its bottom edge y + h and its *foot point* the bottom centre, the point
that the paper clusters (Section IV).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True, slots=True)
class Box:
    """An axis-aligned image box: top-left (x, y), width w, height h, in pixels."""

    x: float
    y: float
    w: float
    h: float

    @property
    def x2(self) -> float:
        """Right edge."""
        return self.x + self.w

    @property
    def y2(self) -> float:
        """Bottom edge: the foot line."""
        return self.y + self.h

    @property
    def foot(self) -> tuple[float, float]:
        """Bottom centre of the box."""
        return (self.x + self.w / 2.0, self.y + self.h)

    @property
    def center(self) -> tuple[float, float]:
        """Centre of the box."""
        return (self.x + self.w / 2.0, self.y + self.h / 2.0)

    @staticmethod
    def union(boxes: list[Box]) -> Box:
        """Smallest box containing every box given (at least one)."""
        if not boxes:
            raise ValueError('union of no boxes')
        x1 = min(b.x for b in boxes)
        y1 = min(b.y for b in boxes)
        x2 = max(b.x2 for b in boxes)
        y2 = max(b.y2 for b in boxes)
        return Box(x1, y1, x2 - x1, y2 - y1)

    def iou(self, other: Box) -> float:
        """Intersection over union with another box (0 when either is empty)."""
        ix = max(0.0, min(self.x2, other.x2) - max(self.x, other.x))
        iy = max(0.0, min(self.y2, other.y2) - max(self.y, other.y))
        inter = ix * iy
        union = self.w * self.h + other.w * other.h - inter
        return inter / union if union > 0 else 0.0


@dataclass(frozen=True, slots=True)
class Pedestrian:
    """One pedestrian in one image: id (detection index or track id), box, score, class, visibility."""

    id: int
    box: Box
    score: float = 1.0
    class_name: str = 'person'
    visibility: float = -1.0


@dataclass(slots=True)
class Frame:
    """The pedestrians of one image. ``index`` is the dataset's frame number (MOT: 1-based; KITTI: 0-based)."""

    index: int
    pedestrians: list[Pedestrian] = field(default_factory=list)
    image_width: int = 0
    image_height: int = 0

    def boxes_xywh(self) -> NDArray[np.float64]:
        """The boxes as an (N, 4) float array of x, y, w, h."""
        if not self.pedestrians:
            return np.zeros((0, 4), dtype=np.float64)
        return np.array([[p.box.x, p.box.y, p.box.w, p.box.h] for p in self.pedestrians], dtype=np.float64)

    def ids(self) -> list[int]:
        """The pedestrian ids in order."""
        return [p.id for p in self.pedestrians]


@dataclass(frozen=True, slots=True)
class Group:
    """A group found in one frame: id (unique in the frame), union box, member ids, zone (-1: no zones)."""

    id: int
    box: Box
    member_ids: tuple[int, ...]
    zone: int = -1
