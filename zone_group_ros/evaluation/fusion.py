"""The fused groups of a multi-camera run scored against the synthetic scene's truth, and their bird's-eye plot.

Truth per frame: the scene's groups with at least one member in view of at least one camera, each at the mean
ground position of its members in view, in the vehicle frame (``base_link``: x forward, y left; the scene's
world has X right, Z forward, camera 1 at its origin). Each fused group (``/pedestrian_groups_fused``) reports the
true group nearest to its ground point, if one lies within ``gate`` metres. Then, over the steps:

* ``groups_per_step``: fused groups per message;
* ``ground_error_median_m``: median distance from a reported true group's centre to its nearest fused report;
* ``duplicate_rate``: the fraction of the true groups seen that more than one fused group reports;
* ``coverage``: the fraction of the true groups seen that at least one fused group reports; *seen*: reported by
  at least one camera's own pipeline (``coverage_in_view``: of every true group with a member in view);
* ``unmatched_rate``: the fraction of fused groups with no true group within the gate;
* ``frame_id``: the fused messages' frame (all of them; several are listed).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: A fused group further than this from every true group centre reports none (metres).
GATE_M = 2.0


def true_groups(views: Mapping[str, Any], frame: int) -> dict[int, NDArray[np.float64]]:
    """Group id -> (x forward, y left) centre in base_link of the groups seen by any camera on a frame."""
    members: dict[int, dict[int, tuple[float, float]]] = {}
    for scene in views.values():
        for p in scene.frames.get(frame, []):
            members.setdefault(p.group_id, {})[p.id] = (p.z, -p.x)
    return {g: np.mean(np.array(list(m.values())), axis=0) for g, m in members.items()}


def read_groups(record: Path, topic: str, fps: float, first_frame: int = 1) -> list[tuple[int, str, list[Any]]]:
    """(frame, ground frame id, groups) of every recorded GroupArray on ``topic``."""
    from zone_group_ros.bags.reader import BagReader

    out = []
    with BagReader(record) as reader:
        for message in reader.messages([topic]):
            msg: Any = reader.deserialize(message)
            sec = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            out.append((first_frame + int(round(sec * fps)), str(msg.ground_frame_id), list(msg.groups)))
    return out


def _reports(groups: list[Any], ids: list[int], centres: NDArray[np.float64], gate: float
             ) -> tuple[dict[int, list[float]], int, int]:
    """True group id -> distances of the groups reporting it; groups with no true group in the gate; groups."""
    reports: dict[int, list[float]] = {}
    unmatched = total = 0
    for g in groups:
        if not g.ground.valid:
            continue
        total += 1
        d = np.linalg.norm(centres - np.array([g.ground.position.x, g.ground.position.y]), axis=1)
        k = int(np.argmin(d)) if len(d) else -1
        if k < 0 or d[k] > gate:
            unmatched += 1
            continue
        reports.setdefault(ids[k], []).append(float(d[k]))
    return reports, unmatched, total


def fused_summary(record: Path, views: Mapping[str, Any], transforms: Mapping[str, Any], fps: float,
                  gate: float = GATE_M) -> dict[str, Any]:
    """The ``fused`` block of the two-camera demo's summary.json (see the module docstring).

    ``seen`` (the denominator of ``coverage`` and ``duplicate_rate``) are the true groups that at least one
    camera's own pipeline reports on that frame (its ``<camera>/pedestrian_groups``, in base_link through TF);
    ``coverage_in_view`` counts against every true group with a member in some camera's view instead (what the
    pipelines miss, e.g. far away or before the first keyframe, is missed there already).
    """
    fused = read_groups(record, '/pedestrian_groups_fused', fps)
    per_camera: dict[int, list[Any]] = {}
    for ns in transforms:
        for frame, _, groups in read_groups(record, f'{ns}/pedestrian_groups', fps):
            per_camera.setdefault(frame, []).extend(groups)
    seen = in_view = reported = reported_in_view = duplicated = unmatched = total = 0
    errors: list[float] = []
    for frame, _, groups in fused:
        truth = true_groups(views, frame)
        ids = list(truth)
        centres = np.array([truth[g] for g in ids]).reshape(-1, 2)
        reports, missed, n = _reports(groups, ids, centres, gate)
        by_cameras = set(_reports(per_camera.get(frame, []), ids, centres, gate)[0])
        unmatched, total = unmatched + missed, total + n
        in_view += len(ids)
        reported_in_view += len(reports)
        seen += len(by_cameras)
        reported += len(by_cameras & set(reports))
        duplicated += sum(1 for g, r in reports.items() if len(r) > 1 and g in by_cameras)
        errors += [min(r) for r in reports.values()]
    steps = len(fused)
    return {
        'steps': steps,
        'groups_per_step': round(total / steps, 3) if steps else 0.0,
        'ground_error_median_m': round(float(np.median(errors)), 3) if errors else None,
        'duplicate_rate': round(duplicated / seen, 4) if seen else None,
        'coverage': round(reported / seen, 4) if seen else None,
        'coverage_in_view': round(reported_in_view / in_view, 4) if in_view else None,
        'unmatched_rate': round(unmatched / total, 4) if total else None,
        'true_groups_seen': seen,
        'true_groups_in_view': in_view,
        'frame_id': ' '.join(sorted({fid for _, fid, _ in fused})),
        'gate_m': gate,
        'cameras': {ns: t.child for ns, t in transforms.items()},
    }


def write_birds_eye(record: Path, views: Mapping[str, Any], path: Path, fps: float) -> None:
    """The fused groups' ground points over the run (coloured by fused id, a ring where two cameras fused)
    over the true group centres (grey), in base_link."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fused = read_groups(record, '/pedestrian_groups_fused', fps)
    fig, ax = plt.subplots(figsize=(7, 7))
    truth = [c for frame, _, _ in fused for c in true_groups(views, frame).values()]
    if truth:
        t = np.array(truth)
        ax.scatter(-t[:, 1], t[:, 0], s=30, c='0.75', label='true group centres', zorder=1)
    pts = [(g.ground.position.x, g.ground.position.y, int(g.id), len(g.source_cameras))
           for _, _, groups in fused for g in groups if g.ground.valid]
    if pts:
        a = np.array(pts)
        ax.scatter(-a[:, 1], a[:, 0], s=8, c=a[:, 2] % 20, cmap='tab20', label='fused groups', zorder=2)
        two = a[a[:, 3] > 1]
        if len(two):
            ax.scatter(-two[:, 1], two[:, 0], s=40, facecolors='none', edgecolors='k', linewidths=0.5,
                       label='fused from 2 cameras', zorder=3)
    ax.plot([0.0], [0.0], 'k^', markersize=10, label='base_link')
    ax.set_xlabel('right of the vehicle, m (-y)')
    ax.set_ylabel('ahead of the vehicle, m (x)')
    ax.set_aspect('equal')
    ax.set_xlim(-12, 14)
    ax.set_ylim(-1, 45)
    ax.legend(loc='upper left', fontsize=8)
    ax.set_title('fused groups in base_link, two cameras')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
