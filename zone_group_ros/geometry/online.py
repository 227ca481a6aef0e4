"""Online calibration of a running node: which pedestrian boxes are kept, and when the calibration is re-run.

:class:`OnlineCalibration` keeps the most recent pedestrian boxes (:data:`HISTORY`) of the messages a node
locates and, every :data:`REFRESH` messages, re-runs the calibration on all of them:

* with ``auto`` (the ``auto_calibrate`` parameter) :func:`~zone_group_ros.geometry.calibrate.self_calibrate`
  (camera height and pitch from the boxes): until one succeeds, on every message once :data:`MIN_AUTO_BOXES`
  boxes are kept, then every :data:`REFRESH` messages;
* without, :func:`~zone_group_ros.geometry.calibrate.calibrate_person_height` (the box-height cue's scale at the
  known mounting), every :data:`REFRESH` messages.

ROS-free: ``ros/ground.py`` feeds it and logs what it says.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import ArrayLike, NDArray

from zone_group_ros.geometry.calibrate import Calibration, calibrate_person_height, self_calibrate
from zone_group_ros.geometry.camera import CameraModel
from zone_group_ros.geometry.ground import CueModel

#: pedestrian boxes kept for the calibrations (the most recent)
HISTORY = 3000
#: messages between calibrations
REFRESH = 20
#: boxes kept before the first self-calibration (and the least it runs on)
MIN_AUTO_BOXES = 50


class OnlineCalibration:
    """The boxes seen so far and the calibrations made from them (see the module docstring).

    Attributes
    ----------
    calibration
        The latest self-calibration (``auto``), or None before the first.
    person_height
        The person height (metres) measured at the known mounting (without ``auto``), or None (not measured, or
        too few near boxes): the cue model's own value applies then.
    runs
        Calibrations run so far (failed ones included).
    """

    def __init__(self, history: int = HISTORY, refresh: int = REFRESH, min_auto_boxes: int = MIN_AUTO_BOXES) -> None:
        self._boxes: deque[tuple[float, float, float, float]] = deque(maxlen=history)
        self._refresh = refresh
        self._min_auto = min_auto_boxes
        self._since = 0
        self.calibration: Calibration | None = None
        self.person_height: float | None = None
        self.runs = 0

    @property
    def boxes(self) -> int:
        """Boxes kept."""
        return len(self._boxes)

    def learn(self, boxes_xywh: ArrayLike, camera: CameraModel, person_height: float,
              auto: bool) -> Calibration | None:
        """Keep one message's boxes (x, y, w, h, pixels); when due, re-run the calibration on the boxes kept.

        ``person_height`` (metres) is the prior of both calibrations. Returns the new self-calibration when one
        was made, else None.

        Raises
        ------
        ZoneGroupError
            What the calibration raised (e.g. a GeometryError for boxes all at one distance); without a
            self-calibration yet the next message tries again.
        """
        self._boxes.extend(map(tuple, np.asarray(boxes_xywh, dtype=np.float64).reshape(-1, 4)))
        self._since += 1
        if self._since < self._refresh and (self.calibration is not None or not auto):
            return None
        if self._since < self._refresh and len(self._boxes) < self._min_auto:
            return None
        self._since = 0
        history: NDArray[np.float64] = np.array(self._boxes, dtype=np.float64).reshape(-1, 4)
        prior = CueModel(person_height=float(person_height))
        if auto:
            if len(history) < self._min_auto:
                return None
            self.runs += 1
            self.calibration = self_calibrate(history, camera, prior)
            return self.calibration
        self.runs += 1
        scale = calibrate_person_height(history, camera, prior)
        self.person_height = scale.height if scale.boxes else None
        return None
