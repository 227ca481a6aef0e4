"""``zone-group bench grouping``: latency of ``group_frame`` per method for 5, 20, 50 and 200 pedestrians.

Frames come from a small seeded street model (a level 1920x1080 camera at 1.6 m eye height, focal 1000 px,
horizon at the image centre; groups of 1 to 4 people at depths of 4 to 30 m and lateral positions of -10 to 10 m),
so boxes shrink with depth as in the paper's human-view scenes. Each repeat groups a different frame. The whole
``group_frame`` call is timed (validation, filtering, zones, clustering, group boxes). Printed per method and
size: median and p95 wall-clock latency and the median as a share of a 33.3 ms (30 fps) frame; then the targets
of the grouping issue (Z-DBSCAN at 50 pedestrians under 1 ms median, K-Means with its elbow search under 20 ms),
each with the median process CPU time, which waiting for a busy shared CPU does not inflate; and, for
comparison, Z-DBSCAN with scikit-learn's ``DBSCAN`` per zone instead of the connected-components form.

``temporal`` keeps state across keyframes, so it is timed on a sequence instead: the same street frame with its
groups walking (1.4 m/s in random directions, 0.33 s between keyframes, as every 10th frame at 30 fps), each
repeat one :meth:`~zone_group_ros.grouping.temporal.TemporalGrouper.update`, which includes the base Z-DBSCAN,
the association (track ids, velocities), the evidence update and the clustering (target: 2 ms median at 50).
"""

from __future__ import annotations

import argparse
import time
from typing import Any

FRAME_MS = 1000.0 / 30.0
DEFAULT_SIZES = '5,20,50,200'
TARGETS_MS = {'z-dbscan': 1.0, 'kmeans': 20.0, 'temporal': 2.0}
KEYFRAME_DT = 1.0 / 3.0
TARGET_SIZE = 50
CROWD_SIZES = '10,50,100,200,500,1000'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``zone-group bench grouping`` (all have defaults, for ``bench all``)."""
    parser.add_argument('--sizes', default=DEFAULT_SIZES, help=f'pedestrian counts (default {DEFAULT_SIZES})')
    parser.add_argument('--methods', default='kmeans,dbscan,grid,z-kmeans,z-dbscan,temporal', help='methods to time')
    parser.add_argument('--repeats', type=int, default=60, help='frames timed per method and size (default 60)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the street model (default 0)')
    parser.add_argument('--no-sklearn-baseline', action='store_true',
                        help='skip the Z-DBSCAN timing with scikit-learn DBSCAN per zone')
    parser.add_argument('--crowd', action='store_true',
                        help='crowd table instead (issue 21): temporal, z-dbscan, dbscan, ground-dbscan at '
                             f'{CROWD_SIZES} pedestrians, today\'s dense code and the current one side by side '
                             '(process CPU ms, median of --runs runs of --repeats frames), growth exponents '
                             '200-1000, a 1000-person burst and scikit-learn DBSCAN on the same points')
    parser.add_argument('--runs', type=int, default=3, help='--crowd: runs per cell, the median is kept (default 3)')


def street_frame(n: int, rng: Any, index: int = 0) -> Any:
    """A frame with ``n`` pedestrians in groups of 1-4 seen by a level 1920x1080 camera."""
    from zone_group_ros.types import Box, Frame, Pedestrian

    width, height, focal, eye = 1920, 1080, 1000.0, 1.6
    pedestrians: list[Pedestrian] = []
    while len(pedestrians) < n:
        size = min(int(rng.integers(1, 5)), n - len(pedestrians))
        depth, lateral = float(rng.uniform(4.0, 30.0)), float(rng.uniform(-10.0, 10.0))
        for member in range(size):
            x_m, z_m = lateral + 0.7 * member, depth + float(rng.uniform(-0.3, 0.3))
            h = focal * float(rng.uniform(1.55, 1.9)) / z_m
            w = 0.42 * h
            foot_u, foot_v = width / 2 + focal * x_m / z_m, height / 2 + focal * eye / z_m
            pedestrians.append(Pedestrian(len(pedestrians), Box(foot_u - w / 2, foot_v - h, w, h)))
    return Frame(index, pedestrians, width, height)


def street_sequence(n: int, rng: Any, length: int) -> list[Any]:
    """``length`` keyframes of one street frame whose groups walk at 1.4 m/s (image speed from the box height)."""
    from dataclasses import replace

    import numpy as np

    from zone_group_ros.types import Box

    first = street_frame(n, rng)
    # one direction per group of neighbours (members were laid out 0.7 m apart); 1.7 m tall boxes
    angle = rng.uniform(0, 2 * np.pi, size=n)
    frames = []
    for k in range(length):
        peds = []
        for i, p in enumerate(first.pedestrians):
            j = i if i == 0 or abs(first.pedestrians[i - 1].box.x - p.box.x) > 2 * p.box.w else i - 1
            speed = 1.4 / 1.7 * p.box.h * KEYFRAME_DT * k
            dx, dy = speed * float(np.cos(angle[j])), 0.1 * speed * float(np.sin(angle[j]))
            peds.append(replace(p, box=Box(p.box.x + dx + float(rng.normal(0, 1)), p.box.y + dy, p.box.w, p.box.h)))
        frames.append(replace(first, index=k, pedestrians=peds))
    return frames


def _time_temporal(frames: list[Any], params: Any, cpu: list[float]) -> tuple[list[float], float]:
    """Wall-clock ms per TemporalGrouper.update over a sequence (3 warm-up keyframes), and the mean group count."""
    import numpy as np

    from zone_group_ros.grouping.temporal import TemporalGrouper

    grouper = TemporalGrouper(params)
    times, groups = [], []
    for k, frame in enumerate(frames):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = grouper.update(frame, k * KEYFRAME_DT)
        if k >= 3:
            times.append((time.perf_counter() - start) * 1e3)
            cpu.append((time.process_time() - start_cpu) * 1e3)
            groups.append(len(result.grouping.groups))
    return times, float(np.mean(groups))


def _time(call: Any, frames: list[Any], cpu: list[float] | None = None) -> list[float]:
    """Wall-clock ms per call; the process CPU ms per call are appended to ``cpu`` when given."""
    for frame in frames[:3]:  # warm-up: imports, caches
        call(frame)
    times = []
    for frame in frames:
        start, start_cpu = time.perf_counter(), time.process_time()
        call(frame)
        times.append((time.perf_counter() - start) * 1e3)
        if cpu is not None:
            cpu.append((time.process_time() - start_cpu) * 1e3)
    return times


def _sklearn_zone_dbscan(frame: Any, params: Any) -> Any:
    """Z-DBSCAN with ``sklearn.cluster.DBSCAN`` run per zone (the baseline the core's form replaces)."""
    import numpy as np
    from sklearn.cluster import DBSCAN

    from zone_group_ros.grouping.clustering import _threadpools
    from zone_group_ros.grouping.filtering import keep_mask
    from zone_group_ros.grouping.groups import foot_points
    from zone_group_ros.grouping.zones import assign_zones, zone_dividers

    kept = [p for p, k in zip(frame.pedestrians, keep_mask(frame.pedestrians, params.filter_rules,
                                                            frame.image_height)) if k]
    points = foot_points(kept)
    widths = np.array([p.box.w for p in kept])
    zones = assign_zones(points[:, 1], zone_dividers(points[:, 1], widths, frame.image_height))
    labels = np.zeros(len(kept), dtype=np.int64)
    offset = 0
    with _threadpools().limit(limits=1):  # the same single-thread setting the core uses for scikit-learn
        for zone in np.unique(zones):
            members = zones == zone
            eps = float(widths[members].mean()) * params.eps_ratio
            found = DBSCAN(eps=eps, min_samples=1).fit(points[members]).labels_
            labels[members] = found + offset
            offset += int(found.max()) + 1
    return labels


def run(args: argparse.Namespace) -> int:
    """Time every method at every size and print the table and the targets."""
    import numpy as np

    if args.crowd:
        from zone_group_ros.bench.crowd import run_crowd

        return run_crowd(args)

    from zone_group_ros.grouping.groups import BOX_METHODS, TEMPORAL, GroupingParams, group_frame

    sizes = [int(s) for s in str(args.sizes).split(',') if s]
    methods = [m for m in str(args.methods).split(',') if m]
    unknown = sorted(set(methods) - set(BOX_METHODS))
    if unknown:
        print(f"bench grouping: unknown method(s): {', '.join(unknown)}")
        return 2
    params = GroupingParams()
    rng = np.random.default_rng(args.seed)
    frames = {n: [street_frame(n, rng, i) for i in range(args.repeats)] for n in sizes}
    medians: dict[tuple[str, int], float] = {}
    cpu_medians: dict[tuple[str, int], float] = {}
    print(f'group_frame latency, {args.repeats} frames per cell, ms (share of a {FRAME_MS:.1f} ms frame)')
    print(f"{'method':<10}" + ''.join(f'{f"N={n} median / p95":>28}' for n in sizes) + f"{'groups@N=50':>13}")
    for method in methods:
        cells = []
        groups_50 = ''
        for n in sizes:
            cpu: list[float] = []
            if method == TEMPORAL:
                times, mean_groups = _time_temporal(street_sequence(n, rng, args.repeats + 3), params, cpu)
            else:
                times = _time(lambda f, m=method: group_frame(f, params, method=m), frames[n], cpu)
            median, p95 = float(np.median(times)), float(np.percentile(times, 95))
            medians[(method, n)] = median
            cpu_medians[(method, n)] = float(np.median(cpu))
            cells.append(f'{median:8.3f} / {p95:8.3f} ({median / FRAME_MS:6.1%})')
            if n == TARGET_SIZE and method == TEMPORAL:
                groups_50 = f'{mean_groups:.1f}'
            elif n == TARGET_SIZE:
                groups_50 = f'{np.mean([len(group_frame(f, params, method=method).groups) for f in frames[n]]):.1f}'
        print(f'{method:<10}' + ''.join(f'{c:>28}' for c in cells) + f'{groups_50:>13}', flush=True)
    if not args.no_sklearn_baseline:
        cells = []
        for n in sizes:
            times = _time(lambda f: _sklearn_zone_dbscan(f, params), frames[n])
            cells.append(f'{np.median(times):8.3f} / {np.percentile(times, 95):8.3f} '
                         f'({np.median(times) / FRAME_MS:6.1%})')
        print(f"{'z-dbscan*':<10}" + ''.join(f'{c:>28}' for c in cells))
        print('z-dbscan*: the same Z-DBSCAN with sklearn.cluster.DBSCAN per zone (baseline, not used)')
    for method, target in TARGETS_MS.items():
        if (method, TARGET_SIZE) in medians:
            got = medians[(method, TARGET_SIZE)]
            verdict = 'met' if got < target else 'MISSED'
            print(f'target {method} at {TARGET_SIZE} pedestrians: median {got:.3f} ms < {target:g} ms: {verdict} '
                  f'(process CPU time median {cpu_medians[(method, TARGET_SIZE)]:.3f} ms; wall time above it '
                  'means waiting for a shared CPU)')
    return 0
