"""``zone-group bench geometry``: cost of the per-pedestrian ground geometry per frame (5, 20, 50, 200 people).

The frames are those of ``bench grouping`` (a level 1920x1080 camera at 1.6 m, focal 1000 px). Timed per frame,
side by side: ``locate_boxes`` (foot line + box height, fused; the boxes already as an (N, 4) array),
``group_ground`` (groups' means and extents from their members), ``box_ground`` (the tracker's per-group foot
line), and for comparison a per-box Python loop of the same foot-line arithmetic. Printed: median and p95
microseconds and the median process CPU time; the issue's target is under 0.1 ms per frame of 50 pedestrians.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

DEFAULT_SIZES = '5,20,50,200'
TARGET_US = 100.0
TARGET_SIZE = 50


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options (all with defaults)."""
    parser.add_argument('--sizes', default=DEFAULT_SIZES, help=f'pedestrian counts (default {DEFAULT_SIZES})')
    parser.add_argument('--repeats', type=int, default=500, help='frames timed per size (default 500)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the street model (default 0)')


def _loop_foot(camera: Any, boxes: Any) -> list[tuple[float, float, float]]:
    """The foot-line rule box by box in Python (the baseline the vectorised code is compared with)."""
    out = []
    for x, y, w, h in boxes.tolist():
        v = y + h
        dy = (v - camera.cy) / camera.fy
        if dy <= 1e-6:
            out.append((0.0, 0.0, 0.0))
            continue
        z = camera.mounting.height / dy
        out.append(((x + w / 2 - camera.cx) / camera.fx * z, camera.mounting.height, z))
    return out


def _stats(samples: list[float]) -> tuple[float, float]:
    import numpy as np

    return float(np.median(samples)), float(np.percentile(samples, 95))


def run(args: argparse.Namespace) -> int:
    """Print the table."""
    import numpy as np

    from zone_group_ros.bench.grouping import street_frame
    from zone_group_ros.errors import ConfigError
    from zone_group_ros.geometry import CameraModel, Mounting, box_ground, group_ground, locate_boxes

    try:
        sizes = [int(s) for s in args.sizes.split(',') if s.strip()]
    except ValueError:
        raise ConfigError(f'--sizes must be comma-separated integers, got {args.sizes!r}') from None
    if not sizes or min(sizes) < 1 or args.repeats < 1:
        raise ConfigError('--sizes must be positive integers and --repeats at least 1')
    camera = CameraModel.from_matrices([1000.0, 0, 960.0, 0, 1000.0, 540.0, 0, 0, 1], None, Mounting(1.6), 1920, 1080)
    rng = np.random.default_rng(args.seed)
    print(f'{"pedestrians":>11}  {"locate_boxes us":>18}  {"group_ground us":>16}  {"box_ground us":>14}  '
          f'{"python loop us":>15}  {"locate CPU us":>13}')
    at_target = None
    for n in sizes:
        frames = [street_frame(n, rng, i) for i in range(min(args.repeats, 50))]
        boxes = [f.boxes_xywh() for f in frames]
        labels = [np.arange(n) // 3 for _ in frames]
        cols: dict[str, list[float]] = {'locate': [], 'group': [], 'box': [], 'loop': [], 'cpu': []}
        for r in range(args.repeats + 5):
            b = boxes[r % len(boxes)]
            t0, c0 = time.perf_counter(), time.process_time()
            est = locate_boxes(camera, b)
            t1, c1 = time.perf_counter(), time.process_time()
            group_ground(est, labels[r % len(labels)], int(labels[0].max()) + 1)
            t2 = time.perf_counter()
            box_ground(camera, b[: max(1, n // 3)])
            t3 = time.perf_counter()
            _loop_foot(camera, b)
            t4 = time.perf_counter()
            if r >= 5:  # warm-up
                cols['locate'].append((t1 - t0) * 1e6)
                cols['cpu'].append((c1 - c0) * 1e6)
                cols['group'].append((t2 - t1) * 1e6)
                cols['box'].append((t3 - t2) * 1e6)
                cols['loop'].append((t4 - t3) * 1e6)
        cells = []
        for key in ('locate', 'group', 'box', 'loop'):
            med, p95 = _stats(cols[key])
            cells.append(f'{med:7.1f} / {p95:7.1f}')
        if n == TARGET_SIZE:
            at_target = _stats(cols['locate'])[0] + _stats(cols['group'])[0]
            best = min(cols['locate']) + min(cols['group'])
        print(f'{n:>11}  {cells[0]:>18}  {cells[1]:>16}  {cells[2]:>14}  {cells[3]:>15}  '
              f'{_stats(cols["cpu"])[0]:>13.1f}')
    print('(median / p95 wall-clock microseconds per frame; shared machines inflate the p95)')
    if at_target is not None:
        verdict = 'meets' if at_target < TARGET_US else 'misses'
        print(f'per-pedestrian geometry at {TARGET_SIZE} pedestrians (locate_boxes + group_ground, medians): '
              f'{at_target:.1f} us (fastest frames: {best:.1f} us); target < {TARGET_US:.0f} us: {verdict}')
    return 0
