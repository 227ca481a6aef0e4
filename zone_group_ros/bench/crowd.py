"""``zone-group bench grouping --crowd``: the grouping stages at crowd sizes, today's dense code beside the
current one in one run (issue 21).

Frames come from the street model of :mod:`zone_group_ros.bench.grouping` (level 1080p camera, groups of 1-4).
Per stage and size: the median over ``--runs`` runs of the median process CPU time per frame (``--repeats``
frames a run; CPU time, so waiting for a shared CPU does not count), for

* ``temporal``: one :meth:`TemporalGrouper.update` (base Z-DBSCAN, association, evidence, clustering, ids) on a
  walking sequence; dense = :class:`~zone_group_ros.bench.dense_reference.DenseTemporalGrouper`;
* ``z-dbscan``, ``dbscan``, ``ground-dbscan``: the whole ``group_frame`` call; dense = the same call inside
  :func:`~zone_group_ros.bench.dense_reference.legacy_clustering`. Ground positions are the street model's own
  (back-projected foot points);
* ``sklearn``: ``sklearn.cluster.DBSCAN(min_samples=1)`` on the same foot points with the Z-DBSCAN epsilon of
  the nearest zone, one thread (the issue's reference figure).

Then the growth exponents between 200 and 1000 and the burst test: 50 people walking, a 1000-person burst for 3
keyframes, then the 50 again; the median keyframe time before and over keyframes 90-100 after, and the size of
the evidence store / the process RSS before, during and after.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from typing import Any

CROWD_SIZES = (10, 50, 100, 200, 500, 1000)
KEYFRAME_DT = 1.0 / 3.0


def _rss_mb() -> float:
    """Resident set size of this process now, MB (Linux /proc; 0 elsewhere)."""
    try:
        with open('/proc/self/statm', encoding='ascii') as handle:
            pages = int(handle.read().split()[1])
    except OSError:
        return 0.0
    import resource

    return pages * resource.getpagesize() / 1e6


def _cpu_median(call: Callable[[Any], Any], items: list[Any], warm: int = 2) -> float:
    import numpy as np

    for item in items[:warm]:
        call(item)
    cpu = []
    for item in items:
        start = time.process_time()
        call(item)
        cpu.append((time.process_time() - start) * 1e3)
    return float(np.median(cpu))


def _temporal_ms(frames: list[Any], dense: bool) -> float:
    import numpy as np

    from zone_group_ros.bench.dense_reference import DenseTemporalGrouper
    from zone_group_ros.grouping.groups import GroupingParams
    from zone_group_ros.grouping.temporal import TemporalGrouper

    grouper: Any = DenseTemporalGrouper(GroupingParams()) if dense else TemporalGrouper(GroupingParams())
    cpu = []
    for k, frame in enumerate(frames):
        start = time.process_time()
        grouper.update(frame, k * KEYFRAME_DT)
        if k >= 3:
            cpu.append((time.process_time() - start) * 1e3)
    return float(np.median(cpu))


def ground_of(frame: Any) -> Any:
    """The street model's ground positions (x right, z forward, metres) of the frame's foot points."""
    import numpy as np

    focal, eye = 1000.0, 1.6
    feet = np.array([p.box.foot for p in frame.pedestrians], dtype=np.float64)
    z = focal * eye / (feet[:, 1] - frame.image_height / 2)
    return np.stack([(feet[:, 0] - frame.image_width / 2) * z / focal, z], axis=1)


def _sklearn_call(params: Any) -> Callable[[Any], Any]:
    import numpy as np
    from sklearn.cluster import DBSCAN

    from zone_group_ros.grouping.clustering import _threadpools
    from zone_group_ros.grouping.groups import foot_points

    def call(frame: Any) -> Any:
        points = foot_points(frame.pedestrians)
        eps = float(np.mean([p.box.w for p in frame.pedestrians])) * params.eps_ratio
        with _threadpools().limit(limits=1):
            return DBSCAN(eps=eps, min_samples=1).fit(points).labels_

    return call


def _stage_ms(stage: str, n: int, rng: Any, repeats: int, dense: bool) -> float:
    import contextlib

    from zone_group_ros.bench.dense_reference import legacy_clustering
    from zone_group_ros.bench.grouping import street_frame, street_sequence
    from zone_group_ros.grouping.groups import GroupingParams, group_frame

    params = GroupingParams()
    if stage == 'temporal':
        return _temporal_ms(street_sequence(n, rng, repeats + 3), dense)
    frames = [street_frame(n, rng, i) for i in range(repeats)]
    if stage == 'sklearn':
        return _cpu_median(_sklearn_call(params), frames)
    grounds = {id(f): ground_of(f) for f in frames}
    context = legacy_clustering if dense else contextlib.nullcontext
    with context():
        return _cpu_median(lambda f: group_frame(f, params, method=stage, ground=grounds[id(f)]), frames)


def _burst(dense: bool, rng_seed: int) -> dict[str, float]:
    """50 people, a 1000-person burst at keyframes 30-32, then 50 people again up to keyframe 140."""
    import numpy as np

    from zone_group_ros.bench.dense_reference import DenseTemporalGrouper
    from zone_group_ros.bench.grouping import street_sequence
    from zone_group_ros.grouping.groups import GroupingParams
    from zone_group_ros.grouping.temporal import TemporalGrouper
    from zone_group_ros.types import Frame, Pedestrian

    rng = np.random.default_rng(rng_seed)
    small, crowd = street_sequence(50, rng, 140), street_sequence(1000, rng, 3)
    grouper: Any = DenseTemporalGrouper(GroupingParams()) if dense else TemporalGrouper(GroupingParams())
    cpu, rss = [], []
    for k in range(140):
        frame = small[k]
        if 30 <= k < 33:
            extra = [Pedestrian(10_000 + p.id, p.box) for p in crowd[k - 30].pedestrians]
            frame = Frame(k, list(frame.pedestrians) + extra, frame.image_width, frame.image_height)
        start = time.process_time()
        grouper.update(frame, k * KEYFRAME_DT)
        cpu.append((time.process_time() - start) * 1e3)
        rss.append(_rss_mb())
    state = grouper.state_bytes() if hasattr(grouper, 'state_bytes') else grouper._s.nbytes + grouper._w.nbytes
    return {'before_ms': float(np.median(cpu[10:30])), 'burst_ms': float(max(cpu[30:33])),
            'after_ms': float(np.median(cpu[123:133])), 'rss_before': rss[29], 'rss_peak': max(rss[30:34]),
            'rss_after': rss[-1], 'state_kb_after': state / 1e3}


def _message_burst(method: str, size: int, rng_seed: int) -> dict[str, float]:
    """The grouping node's callback (in this process, no DDS peer) on 50-person messages, one ``size``-person
    message, then 50-person ones again: wall and process CPU ms of each callback and the process RSS."""
    import numpy as np
    import rclpy
    from std_msgs.msg import Header

    from zone_group_ros.bench.grouping import street_sequence
    from zone_group_ros.ros.conversions import frame_to_msg
    from zone_group_ros.ros.grouping_node import GroupingNode
    from zone_group_ros.types import Frame, Pedestrian

    rng = np.random.default_rng(rng_seed)
    small, crowd = street_sequence(50, rng, 40), street_sequence(size, rng, 1)[0]
    rclpy.init(args=['--ros-args', '-p', f'method:={method}', '-p', 'image_width:=1920', '-p', 'image_height:=1080'])
    try:
        node = GroupingNode()
        wall, cpu, rss = [], [], []
        for k in range(40):
            frame = small[k]
            if k == 20:
                extra = [Pedestrian(10_000 + p.id, p.box) for p in crowd.pedestrians]
                frame = Frame(k, list(frame.pedestrians) + extra, frame.image_width, frame.image_height)
            header = Header(frame_id='camera')
            header.stamp.sec, header.stamp.nanosec = 1000 + k // 3, (k % 3) * 333_333_333
            msg = frame_to_msg(frame, header)
            start, start_cpu = time.perf_counter(), time.process_time()
            node._on_pedestrians(msg)
            wall.append((time.perf_counter() - start) * 1e3)
            cpu.append((time.process_time() - start_cpu) * 1e3)
            rss.append(_rss_mb())
        errors = node.failed_messages
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return {'before_ms': float(np.median(wall[10:20])), 'burst_ms': wall[20], 'after_ms': float(np.median(wall[30:])),
            'burst_cpu_ms': cpu[20], 'before_cpu_ms': float(np.median(cpu[10:20])),
            'rss_before': rss[19], 'rss_peak': rss[20], 'rss_after': rss[-1], 'failed': float(errors)}


def run_crowd(args: argparse.Namespace) -> int:
    """Print the crowd table, the growth exponents and the burst test."""
    import os

    import numpy as np

    sizes = [int(s) for s in str(args.sizes).split(',') if s] if args.sizes != '5,20,50,200' else list(CROWD_SIZES)
    stages = ['temporal', 'z-dbscan', 'dbscan', 'ground-dbscan']
    runs = max(1, int(args.runs))
    repeats = max(5, int(args.repeats) // 4)
    print(f'crowd grouping: process CPU ms per frame, median of {runs} runs x {repeats} frames; '
          f'load {os.getloadavg()[0]:.2f} at start; cells "today -> now"')
    print(f"{'stage':<14}" + ''.join(f'{n:>18}' for n in sizes) + f"{'growth 200-1000':>22}")
    table: dict[tuple[str, bool, int], float] = {}
    for stage in [*stages, 'sklearn']:
        cells = []
        for n in sizes:
            for dense in ((True, False) if stage != 'sklearn' else (False,)):
                got = [_stage_ms(stage, n, np.random.default_rng(args.seed + r), repeats, dense) for r in range(runs)]
                table[(stage, dense, n)] = float(np.median(got))
            now = table[(stage, False, n)]
            cells.append(f'{table[(stage, True, n)]:7.2f} -> {now:6.2f}' if stage != 'sklearn' else f'{now:6.2f}')
        growth = ''
        if 200 in sizes and 1000 in sizes:
            def exponent(dense: bool, stage: str = stage) -> float:
                return math.log(table[(stage, dense, 1000)] / table[(stage, dense, 200)]) / math.log(5.0)
            growth = f'n^{exponent(False):.2f}'
            if stage != 'sklearn':
                growth = f'n^{exponent(True):.2f} -> {growth}'
        print(f'{stage:<14}' + ''.join(f'{c:>18}' for c in cells) + f'{growth:>22}', flush=True)
    print(f'(load {os.getloadavg()[0]:.2f} at the end of the table)')
    for dense in (True, False):
        b = _burst(dense, args.seed)
        print(f"burst, {'today' if dense else 'now  '}: keyframe {b['before_ms']:.2f} ms before, "
              f"{b['burst_ms']:.1f} ms during (worst), {b['after_ms']:.2f} ms at keyframes 90-100 after "
              f"({b['after_ms'] / b['before_ms']:.2f}x); "
              f"RSS {b['rss_before']:.0f} -> {b['rss_peak']:.0f} -> {b['rss_after']:.0f} MB; "
              f"evidence state after {b['state_kb_after']:.1f} kB", flush=True)
    try:
        import rclpy  # noqa: F401
    except ImportError:
        print('grouping node message test skipped: rclpy is not installed')
        return 0
    for method in ('z-dbscan', 'temporal'):
        m = _message_burst(method, 2000, args.seed)
        print(f"grouping node, {method}, one 2000-pedestrian message among 50-pedestrian ones: answered in "
              f"{m['burst_ms']:.0f} ms wall, {m['burst_cpu_ms']:.0f} ms CPU (50-person ones {m['before_cpu_ms']:.1f} ms CPU; wall {m['before_ms']:.1f} ms before, {m['after_ms']:.1f} ms "
              f"after; target 500 ms); RSS {m['rss_before']:.0f} -> {m['rss_peak']:.0f} -> {m['rss_after']:.0f} MB; "
              f"failed messages {m['failed']:.0f}; load {os.getloadavg()[0]:.2f}", flush=True)
    return 0
