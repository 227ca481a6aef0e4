"""Single-object visual trackers (the ``VisualTracker`` protocol) and the default factory: OpenCV CSRT and KCF,
the one-pass median flow of ``zone_group_ros.tracking.flow_pass`` (``flow``) and the per-box median-flow tracker
of ``zone_group_ros.tracking.flow`` (``flow-box``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.errors import TrackingError
from zone_group_ros.tracking.flow import FlowTracker
from zone_group_ros.tracking.flow_pass import FlowPass
from zone_group_ros.types import Box

TRACKER_BACKENDS: tuple[str, ...] = ('csrt', 'kcf', 'flow', 'flow-box')
_MIN_WORK_BOX = 2  # pixels: OpenCV trackers refuse smaller boxes


class VisualTracker(Protocol):
    """A single-object visual tracker (boxes in the pixels of the image it is given)."""

    def init(self, image: NDArray[np.uint8], box: Box) -> None:
        """Start tracking ``box`` in ``image``."""
        ...

    def update(self, image: NDArray[np.uint8]) -> Box | None:
        """Find the object in the next image; None when the tracker lost it."""
        ...


TrackerFactory = Callable[[str, float], VisualTracker]  # (backend, scale) -> tracker


class OpenCVTracker:
    """OpenCV's CSRT (``cv2.TrackerCSRT``, the paper's tracker) or KCF (``cv2.TrackerKCF``, faster).

    CSRT resamples its search window to ``template_size`` pixels (200 by default) whatever the box size, so a
    downscaled frame alone does not make it cheaper; ``scale`` therefore also scales CSRT's template size
    (at least 48). KCF works on the box's own pixels and gets cheaper with the frame.
    """

    def __init__(self, backend: str = 'csrt', scale: float = 1.0) -> None:
        self._tracker: cv2.Tracker
        if backend == 'csrt':
            params = cv2.TrackerCSRT.Params()
            params.template_size = max(48, int(round(params.template_size * scale)))
            self._tracker = cv2.TrackerCSRT.create(params)
        elif backend == 'kcf':
            self._tracker = cv2.TrackerKCF.create()
        else:
            raise TrackingError(f'unknown OpenCV tracker backend {backend!r} (choose from csrt, kcf)')
        self.backend = backend

    def init(self, image: NDArray[np.uint8], box: Box) -> None:
        """Start tracking ``box`` (rounded to whole pixels, at least 2 x 2) in ``image``."""
        x, y = int(round(box.x)), int(round(box.y))
        w, h = max(_MIN_WORK_BOX, int(round(box.w))), max(_MIN_WORK_BOX, int(round(box.h)))
        self._tracker.init(image, (x, y, w, h))

    def update(self, image: NDArray[np.uint8]) -> Box | None:
        """Track into ``image``; None when OpenCV reports failure."""
        ok, rect = self._tracker.update(image)
        if not ok:
            return None
        x, y, w, h = (float(v) for v in rect)
        return Box(x, y, w, h)


def make_tracker(backend: str, scale: float = 1.0) -> VisualTracker:
    """The default tracker factory: a tracker of the given backend (``TRACKER_BACKENDS``) for frames scaled by
    ``scale``: ``OpenCVTracker`` for csrt and kcf, ``FlowTracker`` for flow-box (which needs no scale: it
    downsamples each box to its own template size), and for flow a box of a ``FlowPass`` of its own (use
    ``TrackerMaker`` so that the boxes of a frame share one pass).

    Raises
    ------
    TrackingError
        On an unknown backend.
    """
    if backend == 'flow-box':
        return FlowTracker()
    if backend == 'flow':
        return FlowPass().member()
    if backend not in TRACKER_BACKENDS:
        raise TrackingError(f'unknown tracker backend {backend!r} (choose from {", ".join(TRACKER_BACKENDS)})')
    return OpenCVTracker(backend, scale)



class TrackerMaker:
    """The ``GroupTracker``'s default factory: ``make_tracker``, except that its ``flow`` trackers share one
    ``FlowPass``, so that all boxes of a frame are tracked in one pass (``flow_pass.update_trackers``)."""

    def __init__(self) -> None:
        self.flow_pass = FlowPass()

    def __call__(self, backend: str, scale: float = 1.0) -> VisualTracker:
        """A tracker of ``backend`` (``TRACKER_BACKENDS``).

        Raises
        ------
        TrackingError
            On an unknown backend.
        """
        return self.flow_pass.member() if backend == 'flow' else make_tracker(backend, scale)
