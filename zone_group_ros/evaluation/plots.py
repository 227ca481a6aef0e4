"""Evaluation plots with matplotlib (Agg backend: no display needed)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt

from zone_group_ros.grouping.groups import GroupingResult


def method_bars(path: Path, rows: Sequence[Mapping[str, Any]], title: str) -> None:
    """The paper's Fig. 8 as a bar chart: mean ARI, F1@2/3 and F1@1 per method."""
    methods = [r['method'] for r in rows]
    series = [('mean_ari', 'ARI'), ('f1_2_3', 'F1@2/3'), ('f1_1', 'F1@1')]
    fig, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / len(series)
    for k, (key, label) in enumerate(series):
        values = [r[key] if r[key] is not None else 0.0 for r in rows]
        xs = [i + (k - 1) * width for i in range(len(methods))]
        bars = ax.bar(xs, values, width, label=label)
        ax.bar_label(bars, fmt='%.2f', fontsize=7)
    ax.set_xticks(range(len(methods)), methods)
    ax.set_ylim(min(0.0, *(r['mean_ari'] or 0.0 for r in rows)), 1.05)
    ax.set_ylabel('score')
    ax.set_title(title)
    ax.legend(loc='lower right', fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def ari_per_frame(path: Path, per_method: Mapping[str, Mapping[int, float]], title: str) -> None:
    """ARI of each frame, one line per method."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for method, values in per_method.items():
        frames = sorted(values)
        ax.plot(frames, [values[f] for f in frames], label=method, linewidth=1)
    ax.set_xlabel('frame')
    ax.set_ylabel('ARI')
    ax.set_title(f'{title}: ARI per frame')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def foot_point_scatter(path: Path, frame: int, per_method: Mapping[str, GroupingResult],
                       truth: Mapping[int, int], width: int, height: int) -> None:
    """Fig. 9 style: foot points coloured by group, the truth and each method side by side."""
    panels: list[tuple[str, list[tuple[float, float, int]]]] = []
    any_result = next(iter(per_method.values()), None)
    if any_result is not None:
        pts = {p.id: p.box.foot for p in any_result.pedestrians}
        panels.append(('labels', [(*pts[i], truth[i]) for i in pts if i in truth]))
    for method, result in per_method.items():
        panels.append((method, [(*p.box.foot, int(g)) for p, g in zip(result.pedestrians, result.labels)]))
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 3.0), squeeze=False)
    cmap = plt.get_cmap('tab20')
    for ax, (name, points) in zip(axes[0], panels):
        if points:
            xs, ys, gs = zip(*points)
            ax.scatter(xs, ys, c=[cmap(g % 20) for g in gs], s=18, edgecolors='k', linewidths=0.3)
        ax.set_xlim(0, width or None)
        ax.set_ylim(height or None, 0)
        ax.set_title(name, fontsize=9)
        ax.tick_params(labelsize=6)
    fig.suptitle(f'frame {frame}: foot points coloured by group', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def birds_eye(path: Path, tracks: Mapping[int, Sequence[tuple[float, float, float]]], title: str) -> None:
    """Bird's-eye plot of the groups' ground positions over time: per group id its (time, lateral, forward)
    points in metres (lateral: right of the camera, forward: along its axis), a line coloured by id, points
    fading from old to new, the camera at the origin."""
    fig, ax = plt.subplots(figsize=(6, 7))
    cmap = plt.get_cmap('tab20')
    for k, (gid, pts) in enumerate(sorted(tracks.items())):
        if not pts:
            continue
        _, x, z = zip(*sorted(pts))  # sorted by time, which is not plotted
        color = cmap(k % 20)
        ax.plot(x, z, '-', color=color, lw=1.2, alpha=0.8)
        ax.scatter(x, z, s=8, color=color, alpha=0.5)
        ax.annotate(str(gid), (x[-1], z[-1]), fontsize=7, color=color)
    ax.plot([0], [0], marker='^', color='k', ms=10)
    ax.set_xlabel('lateral (m, right of the camera)')
    ax.set_ylabel('forward (m)')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, alpha=0.3)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
