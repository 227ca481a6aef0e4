"""The real-time table of ``zone-group bench realtime`` (docs/results.md, docs/tracker.md) and its box score.

The benchmark (``zone_group_ros.bench.realtime``) launches the pipeline and collects one row per run; this module
scores the tracked boxes of a recorded run against the scene's truth and renders the rows as Markdown.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: The node processes whose CPU share the table shows, in its column order.
NODES = ('detector_node', 'grouping_node', 'tracker_node')


def tracked_box_iou(outputs: list[Any], truth: dict[int, Any], labels: dict[int, dict[int, int]]) -> float | None:
    """Mean IoU of every published group box between keyframes with the best-matching true group box (the union of
    its members' true boxes) on that frame, one-to-one (``scipy.optimize.linear_sum_assignment``); an unmatched
    output group scores 0. Member ids are not used: under a latency budget a frame's member ids may refer to an
    older keyframe's detections than the scoring of ``evaluation.online`` assumes."""
    from scipy.optimize import linear_sum_assignment

    from zone_group_ros.types import Box

    scores: list[float] = []
    for out in outputs:
        if out.keyframe or not out.groups or out.frame not in truth:
            continue
        frame_labels = labels.get(out.frame, {})
        members: dict[int, list[Any]] = {}
        for p in truth[out.frame].pedestrians:
            if p.id in frame_labels:
                members.setdefault(frame_labels[p.id], []).append(p.box)
        true_boxes = [Box.union(b) for b in members.values()]
        if not true_boxes:
            scores.extend([0.0] * len(out.groups))
            continue
        iou = np.array([[g.box.iou(t) for t in true_boxes] for g in out.groups])
        rows, cols = linear_sum_assignment(iou, maximize=True)
        scores.extend(iou[rows, cols].tolist() + [0.0] * (len(out.groups) - len(rows)))
    return float(np.mean(scores)) if scores else None


def _ms(stage: dict[str, Any] | None) -> str:
    stage = stage or {}
    return f"{stage['median_ms']:.0f}/{stage['p95_ms']:.0f}" if 'median_ms' in stage else '-'


def format_table(result: dict[str, Any]) -> str:
    """Markdown table of the rows, side by side by tracker, then the long run (if any)."""
    head = ('| tracker | size | fps in | frames | answered | skipped | coasted | fps out | detector ms med/p95 | '
            'grouping ms | image -> groups ms | CPU % det/grp/trk | tracked IoU |')
    lines = [head, '|' + '---|' * head.count(' | ') + '---|']
    for r in sorted(result['rows'], key=lambda r: (r['size'], r['fps'], r['tracker'])):
        if 'latency' not in r:
            lines.append(f"| {r['tracker']} | {r['size']} | {r['fps']:g} | {r['frames']} | error: {r.get('error')} |")
            continue
        cpu = '/'.join('-' if r['cpu_percent'][n] is None else f"{r['cpu_percent'][n]:.0f}" for n in NODES)
        lat = r['latency']
        lines.append(f"| {r['tracker']} | {r['size']} | {r['fps']:g} | {r['frames']} | {r['published']} | "
                     f"{r['skipped']} | {r['coasted']} | {r['output_fps']} | {_ms(lat['detector'])} | "
                     f"{_ms(lat['grouping'])} | {_ms(lat['tracker'])} | {cpu} | {r['tracked_box_iou']} |")
    long = result.get('long')
    if long and 'latency' in long:
        lines += ['', f"Long run ({long['tracker']}, {long['size']}, {long['fps']:g} fps, {long['frames']} frames): "
                      f"image -> /pedestrian_groups p95 {long['first_10s']['p95_ms']} ms in the first 10 s, "
                      f"{long['last_10s']['p95_ms']} ms in the last 10 s; {long['published']} answered, "
                      f"{long['skipped']} skipped, {long['coasted']} coasted."]
    env = result.get('machine', {})
    lines += ['', f"Machine: {env.get('cpus')} CPUs, load average {env.get('loadavg_before')} before / "
                  f"{env.get('loadavg_after')} after; detector {result.get('detector')}; {result.get('when')}."]
    return '\n'.join(lines)
