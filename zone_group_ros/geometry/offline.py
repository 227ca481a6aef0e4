"""Ground positions of a whole box file (``zone-group locate``): one camera, every frame, optional self-calibration.

With a known camera height the box-height cue's scale is measured on the near pedestrians of the file
(:func:`~zone_group_ros.geometry.calibrate.calibrate_person_height`); with ``camera_height=None`` the height and
pitch are self-calibrated from all the boxes (:func:`~zone_group_ros.geometry.calibrate.self_calibrate`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from zone_group_ros.geometry.calibrate import Calibration, HeightScale, calibrate_person_height, self_calibrate
from zone_group_ros.geometry.camera import CameraModel
from zone_group_ros.geometry.ground import CueModel, locate_boxes
from zone_group_ros.types import Frame


@dataclass(frozen=True)
class LocatedBoxes:
    """frame, id (N,), position (N, 3) of the boxes that got a position, the boxes given, and the calibration."""

    frame: NDArray[np.int64]
    ids: NDArray[np.int64]
    position: NDArray[np.float64]
    boxes_in: int
    camera: CameraModel
    calibration: Calibration | None
    height_scale: HeightScale | None


def locate_frames(frames: Mapping[int, Frame], camera: CameraModel, cues: CueModel | None = None,
                  auto: bool = False, seed: int = 0) -> LocatedBoxes:
    """Ground positions of every pedestrian of ``frames`` (already filtered to pedestrians).

    Raises
    ------
    GeometryError
        When ``auto`` and the boxes cannot calibrate the camera (too few, all at one distance).
    """
    cues = cues or CueModel()
    rows = [(n, p.id, p.box.x, p.box.y, p.box.w, p.box.h) for n, f in sorted(frames.items()) for p in f.pedestrians]
    table = np.array(rows, dtype=np.float64).reshape(-1, 6)
    boxes = table[:, 2:]
    calibration: Calibration | None = None
    scale: HeightScale | None = None
    if auto:
        calibration = self_calibrate(boxes, camera, cues, seed=seed)
        camera = camera.with_mounting(calibration.mounting)
    else:
        scale = calibrate_person_height(boxes, camera, cues)
        cues = dataclasses.replace(cues, person_height=scale.height)
    est = locate_boxes(camera, boxes, cues)
    ok = est.valid
    return LocatedBoxes(table[ok, 0].astype(np.int64), table[ok, 1].astype(np.int64), est.position[ok], len(table),
                        camera, calibration, scale)


def write_positions(path: object, located: LocatedBoxes) -> None:
    """Write ``frame,id,x,z`` (metres, 3 decimals)."""
    from pathlib import Path

    out = Path(str(path))
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open('w', encoding='utf-8') as fh:
        fh.write('frame,id,x,z\n')
        for f, i, p in zip(located.frame, located.ids, located.position):
            fh.write(f'{int(f)},{int(i)},{p[0]:.3f},{p[2]:.3f}\n')
