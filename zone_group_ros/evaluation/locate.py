"""How well the ground positions match KITTI's own 3-D labels (``zone-group evaluate-locate``, docs/results.md).

The selection is the issue's: ``Pedestrian`` rows, not truncated (``truncated == 0``), ``occluded <= 1``, label
depth ``z < 40`` m. Range is the distance on the ground from the camera, ``sqrt(x^2 + z^2)``; the relative range
error is ``|r_est - r_true| / r_true``; the lateral error is the distance of the estimate from the true point
across the true viewing direction (on the ground plane x-z). Coverage is the share of the selected pedestrians
that got a position.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from zone_group_ros.errors import DatasetError
from zone_group_ros.geometry.calibrate import Calibration, calibrate_person_height, self_calibrate
from zone_group_ros.geometry.camera import KITTI_CAMERA_HEIGHT, CameraModel, Mounting, camera_from_kitti
from zone_group_ros.geometry.ground import CueModel, locate_boxes

MAX_DEPTH = 40.0
#: Person-height prior for KITTI boxes, metres: the median of ``box height x depth / fy`` over the selected
#: pedestrians of the eleven KITTI tracking training sequences other than 0013 and 0016 that have at least 20
#: (0001, 0002, 0004, 0007, 0010, 0011, 0012, 0014, 0015, 0017, 0019; fy = 721.54): 1.79 m. KITTI's boxes are
#: drawn around the whole silhouette, taller than the people themselves (label height median 1.69 m on 0013).
KITTI_PERSON_HEIGHT = 1.79


@dataclass(frozen=True)
class KittiLabels3D:
    """The pedestrian rows of a KITTI tracking label file: frame, id, truncated, occluded, box (x, y, w, h),
    3-D location (x, y, z)."""

    frame: NDArray[np.int64]
    track: NDArray[np.int64]
    truncated: NDArray[np.float64]
    occluded: NDArray[np.int64]
    boxes: NDArray[np.float64]
    location: NDArray[np.float64]

    def selected(self, max_depth: float = MAX_DEPTH) -> NDArray[np.bool_]:
        """The issue's evaluation set: not truncated, occlusion <= 1, closer than ``max_depth``."""
        return (self.truncated == 0) & (self.occluded <= 1) & (self.location[:, 2] < max_depth) \
            & (self.location[:, 2] > 0)


def read_kitti_labels_3d(path: Path, types: Sequence[str] = ('Pedestrian',)) -> KittiLabels3D:
    """Read the rows of the given types with their 3-D locations (see the KITTI devkit readme)."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f'{path}: file not found')
    rows = []
    for line_no, line in enumerate(path.read_text(encoding='utf-8').splitlines(), start=1):
        cols = line.split()
        if not cols or cols[2] not in types:
            continue
        if len(cols) not in (17, 18):
            raise DatasetError(f'{path}:{line_no}: expected 17 columns, got {len(cols)}')
        try:
            rows.append([float(c) for c in cols[:2]] + [float(c) for c in cols[3:17]])
        except ValueError:
            raise DatasetError(f'{path}:{line_no}: a column is not a number') from None
    a = np.array(rows, dtype=np.float64).reshape(-1, 16)
    x1, y1, x2, y2 = a[:, 5], a[:, 6], a[:, 7], a[:, 8]
    return KittiLabels3D(a[:, 0].astype(np.int64), a[:, 1].astype(np.int64), a[:, 2], a[:, 3].astype(np.int64),
                         np.stack([x1, y1, x2 - x1, y2 - y1], axis=1), a[:, 12:15])


@dataclass(frozen=True)
class LocateScore:
    """Median relative range error, median lateral error (m), coverage, count, and the calibration used."""

    sequence: str
    mode: str
    selected: int
    placed: int
    median_range_rel: float
    median_lateral: float
    calibration: Calibration | None = None

    @property
    def coverage(self) -> float:
        """placed / selected."""
        return self.placed / self.selected if self.selected else 0.0


def score_positions(truth: NDArray[np.float64], est: NDArray[np.float64],
                    valid: NDArray[np.bool_]) -> tuple[float, float]:
    """(median relative range error, median lateral error in m) over the valid rows (x, z columns used)."""
    t, e = truth[valid][:, [0, 2]], est[valid][:, [0, 2]]
    if not len(t):
        return float('nan'), float('nan')
    r_true = np.linalg.norm(t, axis=1)
    r_est = np.linalg.norm(e, axis=1)
    across = np.abs(np.cross(t / r_true[:, None], e - t))
    return float(np.median(np.abs(r_est - r_true) / r_true)), float(np.median(across))


def evaluate_kitti(labels_file: Path, calib_p2: NDArray[np.float64], mode: str = 'known',
                   camera_height: float = KITTI_CAMERA_HEIGHT, cues: CueModel | None = None,
                   sequence: str = '', seed: int = 0) -> LocateScore:
    """Score the ground positions of one KITTI sequence.

    ``mode``: ``known`` (camera height given, level camera), ``foot`` (the foot-line rule alone, level camera:
    the baseline), ``auto`` (height and pitch self-calibrated from every labelled pedestrian box of the
    sequence; K from the calib).
    """
    labels = read_kitti_labels_3d(labels_file)
    sel = labels.selected()
    calibration = None
    camera = camera_from_kitti(calib_p2, Mounting(camera_height))
    if mode == 'auto':
        cues = cues or CueModel(person_height=KITTI_PERSON_HEIGHT)
        usable = (labels.truncated == 0) & (labels.occluded <= 1)
        calibration = self_calibrate(labels.boxes[usable], camera, cues, seed=seed)
        camera = camera.with_mounting(calibration.mounting)
    elif mode == 'foot':
        cues = CueModel(use_height=False)
    elif mode == 'known':
        usable = (labels.truncated == 0) & (labels.occluded <= 1)
        base = cues or CueModel(person_height=KITTI_PERSON_HEIGHT)
        scale = calibrate_person_height(labels.boxes[usable], camera, base)
        cues = dataclasses.replace(base, person_height=scale.height)
    else:
        raise DatasetError(f"mode must be known, foot or auto, got {mode!r}")
    est = locate_boxes(camera, labels.boxes[sel], cues)
    rel, lat = score_positions(labels.location[sel], est.position, est.valid)
    return LocateScore(sequence or Path(labels_file).stem, mode, int(sel.sum()), int(est.valid.sum()), rel, lat,
                       calibration)


def kitti_table(kitti_dir: Path, sequences: Sequence[str] = ('0013', '0016')) -> list[LocateScore]:
    """Every mode on every sequence whose labels and calib are under ``kitti_dir`` (``training/...``)."""
    from zone_group_ros.datasets.kitti import read_kitti_calib

    out = []
    for seq in sequences:
        labels = Path(kitti_dir) / 'training' / 'label_02' / f'{seq}.txt'
        calib = Path(kitti_dir) / 'training' / 'calib' / f'{seq}.txt'
        if not (labels.is_file() and calib.is_file()):
            continue
        p2 = read_kitti_calib(calib).p2
        for mode in ('foot', 'known', 'auto'):
            out.append(evaluate_kitti(labels, p2, mode, sequence=seq))
    return out


_MODE_TEXT = {'foot': 'foot line only, level camera at 1.65 m (baseline)',
              'known': 'foot line + box height, camera at 1.65 m',
              'auto': 'self-calibrated height and pitch (K known)'}


def format_table(scores: Sequence[LocateScore]) -> str:
    """The Markdown table of :func:`kitti_table`."""
    lines = ['| sequence | method | pedestrians | placed | median range error | median lateral error | '
             'calibration |', '|---|---|---:|---:|---:|---:|---|']
    for s in scores:
        cal = ''
        if s.calibration is not None:
            c = s.calibration
            cal = (f'height {c.height:.2f} +- {c.height_sd:.2f} m, pitch {np.degrees(c.pitch):.2f} +- '
                   f'{np.degrees(c.pitch_sd):.2f} deg ({c.inliers}/{c.boxes} boxes)')
        lines.append(f'| {s.sequence} | {_MODE_TEXT.get(s.mode, s.mode)} | {s.selected} | {s.placed} '
                     f'({100 * s.coverage:.0f} %) | {100 * s.median_range_rel:.1f} % | {s.median_lateral:.2f} m | '
                     f'{cal} |')
    return '\n'.join(lines)


@dataclass(frozen=True)
class SynthScore:
    """Relative ground-position error on the synthetic scene: ``|p_est - p_true| / range_true`` (x-z plane)."""

    people: int
    placed: int
    median_rel: float
    p95_rel: float
    max_rel: float


def synth_camera_model(camera: object) -> CameraModel:
    """The geometry model of ``zone_group_ros.datasets.synth_scene.Camera`` (level, at its eye height)."""
    c: Any = camera
    k = [c.focal, 0.0, c.cx, 0.0, c.focal, c.cy, 0.0, 0.0, 1.0]
    return CameraModel.from_matrices(k, None, Mounting(float(c.eye_height)), int(c.width), int(c.height))


def evaluate_synth(scene: object, cues: CueModel | None = None) -> SynthScore:
    """Every unclipped person of every frame of a simulated scene (``synth_scene.simulate``): the position from
    its box against the generator's own ground point (x, z), with the camera known exactly."""
    s: Any = scene
    width, height = s.config.width, s.config.height
    rows = [(p.x, p.z, p.full_box.x, p.full_box.y, p.full_box.w, p.full_box.h) for people in s.frames.values()
            for p in people if p.full_box.x >= 0 and p.full_box.y >= 0 and p.full_box.x2 <= width
            and p.full_box.y2 <= height]
    a = np.array(rows, dtype=np.float64).reshape(-1, 6)
    camera = synth_camera_model(s.camera)
    base = cues or CueModel()
    scale = calibrate_person_height(a[:, 2:], camera, base)
    est = locate_boxes(camera, a[:, 2:], dataclasses.replace(base, person_height=scale.height))
    ok = est.valid
    err = np.hypot(est.position[ok, 0] - a[ok, 0], est.position[ok, 2] - a[ok, 1]) / np.hypot(a[ok, 0], a[ok, 1])
    if not err.size:
        return SynthScore(len(a), 0, float('nan'), float('nan'), float('nan'))
    return SynthScore(len(a), int(ok.sum()), float(np.median(err)), float(np.percentile(err, 95)), float(err.max()))
