"""How honest the tracker's ground velocities are: the ``velocity`` block of the demo's summary.json.

Every group published on ``/pedestrian_groups`` is matched (box IoU >= 0.3, best) to a true group of its frame
(the union box of the true members, ``groups.csv`` labels); the true group's ground velocity is the slope of a
straight-line fit through its true ground points (foot line of the true union box on the scene's camera, the
same geometry the tracker uses: ``geometry.ground.box_ground``) over one second around the frame. Reported:
``max_valid_mps`` (the fastest velocity marked valid), ``frac_within_0_5_mps`` (valid velocities within 0.5 m/s
of the truth, over those matched to a true group), ``frac_valid`` (valid over all published group velocities) and,
over the matched ones, the median error across the line of sight (``median_error_lateral_mps``, the optical x)
and along it (``median_error_range_mps``, z): from one camera the range comes from the foot row, where a pixel
far away is a metre, so the two differ by a factor of four on the demo scene.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from zone_group_ros.types import Box


def _iou(a: Box, b: Box) -> float:
    ix = max(0.0, min(a.x2, b.x2) - max(a.x, b.x))
    iy = max(0.0, min(a.y2, b.y2) - max(a.y, b.y))
    inter = ix * iy
    union = a.w * a.h + b.w * b.h - inter
    return inter / union if union > 0 else 0.0


def _true_groups(seq: Any, labels: dict[int, dict[int, int]]) -> dict[int, dict[int, Box]]:
    """Per frame, true group id -> union box of its members' true boxes."""
    out: dict[int, dict[int, Box]] = {}
    for frame, gt in seq.boxes.items():
        by_group: dict[int, list[Box]] = {}
        for p in gt.pedestrians:
            gid = labels.get(frame, {}).get(p.id)
            if gid is not None:
                by_group.setdefault(int(gid), []).append(p.box)
        out[frame] = {g: Box.union(bs) for g, bs in by_group.items()}
    return out


def velocity_summary(seq: Any, labels: dict[int, dict[int, int]], record: Path, camera_height: float = 1.5,
                     camera_pitch: float = 0.0) -> dict[str, Any]:
    """The ``velocity`` block (see the module docstring); None values when the scene has no camera."""
    from zone_group_ros.bags.reader import BagReader
    from zone_group_ros.datasets.kitti import read_kitti_calib
    from zone_group_ros.geometry.camera import camera_from_kitti, mounting_from_degrees
    from zone_group_ros.geometry.ground import box_ground

    empty = {'max_valid_mps': None, 'frac_within_0_5_mps': None, 'frac_valid': None, 'published': 0, 'valid_not_finite': 0,
             'median_error_lateral_mps': None, 'median_error_range_mps': None}
    if seq.calib_path is None:
        return empty
    camera = camera_from_kitti(read_kitti_calib(seq.calib_path).matrices['P2'],
                               mounting_from_degrees(camera_height, camera_pitch), seq.width, seq.height)
    truth = _true_groups(seq, labels)
    truth_pos: dict[int, dict[int, np.ndarray]] = {}  # true group -> frame -> (x, z)
    for frame, groups in truth.items():
        ids = list(groups)
        gg = box_ground(camera, np.array([[b.x, b.y, b.w, b.h] for b in groups.values()]).reshape(-1, 4))
        for i, gid in enumerate(ids):
            if gg.valid[i]:
                truth_pos.setdefault(gid, {})[frame] = gg.position[i][[0, 2]]
    half = max(1, int(round(seq.frame_rate / 2)))

    def true_velocity(gid: int, frame: int) -> np.ndarray | None:
        pts = [(f, p) for f, p in truth_pos.get(gid, {}).items() if abs(f - frame) <= half]
        if len(pts) < 3:
            return None
        t = np.array([f for f, _ in pts], dtype=np.float64) / seq.frame_rate
        return np.asarray(np.polyfit(t - t.mean(), np.array([p for _, p in pts]), 1)[0])

    published = valid = matched = within = 0
    fastest = 0.0
    non_finite = 0
    errors: list[np.ndarray] = []  # |error| (lateral, range) of each matched valid finite velocity
    with BagReader(record) as reader:
        for message in reader.messages(['/pedestrian_groups']):
            msg: Any = reader.deserialize(message)
            frame = seq.first_frame + int(round((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
                                                * seq.frame_rate))
            for g in msg.groups:
                published += 1
                if not g.ground.velocity_valid:
                    continue
                valid += 1
                v = np.array([g.ground.velocity.x, g.ground.velocity.z])
                speed = float(np.linalg.norm([g.ground.velocity.x, g.ground.velocity.y, g.ground.velocity.z]))
                if math.isfinite(speed):
                    fastest = max(fastest, speed)
                else:  # marked valid and not a number: counted, and never within (a recording of another node's)
                    non_finite += 1
                box = Box(g.box.x, g.box.y, g.box.width, g.box.height)
                best = max(truth.get(frame, {}).items(), key=lambda kv: _iou(box, kv[1]), default=None)
                if best is None or _iou(box, best[1]) < 0.3:
                    continue
                tv = true_velocity(best[0], frame)
                if tv is None:
                    continue
                matched += 1
                within += int(np.linalg.norm(v - tv) <= 0.5)
                if math.isfinite(speed):
                    errors.append(np.abs(v - tv))
    return {'max_valid_mps': round(fastest, 3), 'frac_within_0_5_mps': round(within / matched, 4) if matched else None,
            'frac_valid': round(valid / published, 4) if published else None, 'published': published,
            'valid': valid, 'matched_to_truth': matched, 'valid_not_finite': non_finite,
            **{f'median_error_{axis}_mps': round(float(np.median([e[k] for e in errors])), 3) if errors else None
               for k, axis in enumerate(('lateral', 'range'))}}
