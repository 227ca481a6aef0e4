"""Plain data types shared by the core, the CLI and the nodes (no ROS types here).

Coordinates are image pixels, origin top-left, x right, y down. A box is (x, y, w, h) with (x, y) its
top-left corner; its *foot line* is its bottom edge y + h and its *foot point* the bottom centre, the point
that the paper clusters (Section IV).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

#: Largest magnitude of a box coordinate or size, in pixels: 2**52, where float64 can no longer hold the half
#: pixel of a foot point (x + w / 2). Far beyond any image, and small enough that nothing computed from valid
#: boxes overflows: edges and foot points (x + w, y + h), squared distances between foot points (cdist,
#: K-Means inertia: about 1e32), sums and means of widths (the zone gap and Z-DBSCAN epsilon). Boxes whose
#: fields are finite but whose sums are not (y = h = 1e308) used to reach the clustering as inf and NaN.
MAX_COORDINATE = 2.0 ** 52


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

    def problem(self) -> str | None:
        """Say what is wrong with the box, or None when it is valid.

        Returns
        -------
        str or None
            A short reason (``'x is nan'``, ``'width -2.0 is not positive'``, ``'y 1e+308 is beyond +-2**52 px'``)
            or None for a finite box with positive width and height whose fields, edges and foot point lie
            within +-:data:`MAX_COORDINATE`. The grouping core's input check and the dataset readers use it.
        """
        for name, value in (('x', self.x), ('y', self.y), ('width', self.w), ('height', self.h)):
            if not math.isfinite(value):
                return f'{name} is {value}'
        if self.w <= 0:
            return f'width {self.w} is not positive'
        if self.h <= 0:
            return f'height {self.h} is not positive'
        foot_x, _ = self.foot
        for name, value in (('x', self.x), ('y', self.y), ('width', self.w), ('height', self.h),
                            ('x + width', self.x2), ('y + height', self.y2), ('foot point x', foot_x)):
            if not abs(value) <= MAX_COORDINATE:  # also catches an overflow to inf
                return f'{name} {value:g} is beyond +-2**52 px'
        return None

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
