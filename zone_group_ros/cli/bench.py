"""``zone-group bench NAME``: the benchmarks, one module each; ``bench all`` runs every registered one.

A benchmark module defines ``add_arguments(parser)`` (options, all with defaults) and ``run(args) -> int``, like a
``zone-group`` subcommand. Registering one is a one-line addition to :data:`BENCHES`. Benchmarks print figures;
they assert nothing (speed targets are reported, not tested).
"""

from __future__ import annotations

import argparse
import importlib

# name -> (module, one-line help). ``bench all`` runs them in this order with their default options.
BENCHES: dict[str, tuple[str, str]] = {
    'grouping': ('zone_group_ros.bench.grouping', 'grouping latency per method and pedestrian count'),
    'geometry': ('zone_group_ros.bench.geometry', 'ground-position geometry per frame (locate, group, box), 5-200 people'),
    'tracking': ('zone_group_ros.bench.tracking', 'tracking time per frame, groups vs individuals, csrt/kcf, full/0.5'),
    'pipeline': ('zone_group_ros.bench.pipeline', 'detect + group + track ms per 10-frame window, groups vs individuals, per method (Table 5)'),
    'realtime': ('zone_group_ros.bench.realtime', 'launched pipeline at 10/15/30 fps, 540p/1080p, flow vs csrt: '
                 'answered/skipped, latency per stage, CPU per node, tracked IoU'),
    'bags': ('zone_group_ros.bench.bags', 'converter and player throughput on a 600-frame 1080p synthetic sequence'),
    'batch': ('zone_group_ros.bench.batch', 'zone-group batch over 8 synthetic sequences (hog): serial vs a local Ray, '
              'wall times, ratio, identical results'),
    'transport': ('zone_group_ros.bench.transport', 'raw bgr8 images best-effort at 30 fps from a camera process on the '
                  'middleware defaults: answered by the tracker, default vs config/fastdds_live.xml'),
    'detectors': ('zone_group_ros.bench.detectors', 'fasterrcnn and onnx (YOLO) ms per frame at 960x540 and 1080p, CPU beside --device cuda'),
}

ALL = 'all'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """One sub-subcommand per registered benchmark, plus ``all``."""
    sub = parser.add_subparsers(dest='bench', metavar='BENCH', required=True)
    for name, (module_name, help_text) in BENCHES.items():
        module = importlib.import_module(module_name)
        cmd = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(cmd)
        cmd.set_defaults(_bench_run=module.run)
    sub.add_parser(ALL, help='run every benchmark above with its default options',
                   description=f"run {', '.join(BENCHES)} with their default options")


def run(args: argparse.Namespace) -> int:
    """Run the chosen benchmark, or all of them (the exit code is the first non-zero one, else 0)."""
    if args.bench != ALL:
        return int(args._bench_run(args) or 0)
    status = 0
    for name, (module_name, _) in BENCHES.items():
        module = importlib.import_module(module_name)
        parser = argparse.ArgumentParser(prog=f'zone-group bench {name}')
        module.add_arguments(parser)
        bench_args = parser.parse_args([])
        bench_args.bench = name
        print(f'=== bench {name} ===', flush=True)
        code = int(module.run(bench_args) or 0)
        status = status or code
    return status
