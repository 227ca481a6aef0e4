"""Benchmark: the same batch serially and on a local Ray, side by side in one run (``python -m
zone_group_ros.bench.batch``).

Makes N synthetic sequences (``zone-group synth``'s generator, seeds 0..N-1), then runs detect (``--boxes``,
default hog) + group + score over them with ``--serial`` and on a local Ray (started and shut down inside the timed
part), and prints both wall times, their ratio (Ray / serial; the issue's target is <= 0.65 on 2 cores) and
whether the results are identical (every entry without its timing keys, and ``overall``). Then the fault run:
``zone-group batch`` as a child process on a local Ray over the same sequences with one replaced by a corrupt
copy, printing how many are ok and failed, the exit status and the error lines (``--fault-boxes``, default gt).
The load average is printed beside the figures: on a shared machine they are pessimistic. It asserts nothing;
its exit status is 1 when the results differ or the fault run is not "all but one ok, one error line, exit 1".
Like the ``zone-group bench`` modules it defines ``add_arguments`` and ``run``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split('x'))
    except ValueError:
        raise argparse.ArgumentTypeError(f'size must look like 1280x720, got {text!r}') from None
    return w, h


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of the benchmark (all with defaults)."""
    parser.add_argument('--sequences', type=int, default=8, help='synthetic sequences (default 8)')
    parser.add_argument('--frames', type=int, default=60, help='frames per sequence (default 60)')
    parser.add_argument('--size', type=_size, default=(1280, 720), metavar='WxH',
                        help="image size (default 1280x720, zone-group synth's)")
    parser.add_argument('--boxes', default='hog', help='boxes of the batch (default hog)')
    parser.add_argument('--methods', default='all', help='grouping methods (default all)')
    parser.add_argument('--num-cpus', type=int, default=None, help="CPUs of the local Ray (default: the machine's)")
    parser.add_argument('--work', type=Path, default=None, help='folder for the sequences and results '
                        '(default: a temporary folder, removed afterwards)')
    parser.add_argument('--fault-boxes', default='gt',
                        help='boxes of the fault run (one corrupt input among the sequences; default gt: the '
                             'failure handling does not depend on the boxes)')
    parser.add_argument('--no-timing', action='store_true', help='only the fault run')
    parser.add_argument('--no-fault', action='store_true', help='only the timed runs')


def _load() -> str:
    try:
        one, five, fifteen = os.getloadavg()
    except OSError:
        return 'load unknown'
    return f'load {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} CPUs'


def make_sequences(root: Path, count: int, frames: int, size: tuple[int, int]) -> list[Path]:
    """``count`` synthetic sequences ``root/synth-<seed>`` (seeds 0..count-1), made once (kept if present)."""
    from zone_group_ros.datasets.synth import generate_sequence
    from zone_group_ros.datasets.synth_scene import SynthConfig

    paths = []
    for seed in range(count):
        path = root / f'synth-{seed:02d}'
        if not (path / 'seqinfo.ini').is_file():
            config = SynthConfig(frames=frames, width=size[0], height=size[1], seed=seed, name=f'SYNTH-{seed:02d}')
            generate_sequence(path, config)
        paths.append(path)
    return paths


def fault_run(work: Path, paths: list[Path], boxes: str, methods: str) -> bool:
    """``zone-group batch`` (a child process, on a local Ray) over the sequences with one replaced by a corrupt
    copy (a gt.txt that is not UTF-8); prints the ok / failed counts, the exit status and the error lines, and
    returns whether they are what the issue asks (all but one ok, exactly one error line, exit status 1)."""
    import json
    import subprocess

    bad = work / 'corrupt' / f'{paths[len(paths) // 2].name}-corrupt'
    shutil.rmtree(bad.parent, ignore_errors=True)
    shutil.copytree(paths[len(paths) // 2], bad)
    (bad / 'gt' / 'gt.txt').write_bytes(b'\xff\xfe not a MOT file\n')
    inputs = [str(bad) if i == len(paths) // 2 else str(p) for i, p in enumerate(paths)]
    exe = Path(sys.executable).parent / 'zone-group'
    start = time.perf_counter()
    done = subprocess.run([str(exe) if exe.exists() else 'zone-group', 'batch', *inputs, '--boxes', boxes,
                           '--methods', methods, '--out', str(work / 'fault'), '--no-progress'],
                          capture_output=True, text=True, check=False)
    results = json.loads((work / 'fault' / 'results.json').read_text(encoding='utf-8'))
    errors = [line for line in done.stderr.splitlines() if line.startswith('batch: error:')]
    overall = results['overall']
    print(f'fault run ({len(inputs)} inputs, one corrupt, --boxes {boxes}, Ray, {time.perf_counter() - start:.1f} s): '
          f'{overall["ok"]} ok, {overall["failed"]} failed, exit status {done.returncode}, {len(errors)} error '
          f'line(s) ({_load()})', flush=True)
    for line in errors:
        print(f'  {line}')
    return overall['ok'] == len(inputs) - 1 and len(errors) == 1 and done.returncode == 1


def run(args: argparse.Namespace) -> int:
    """Run the benchmark and print its figures."""
    work = args.work or Path(tempfile.mkdtemp(prefix='zone-group-batch-bench-'))
    try:
        start = time.perf_counter()
        paths = make_sequences(work / 'sequences', args.sequences, args.frames, args.size)
        print(f'{len(paths)} sequences of {args.frames} frames {args.size[0]}x{args.size[1]} ready in '
              f'{time.perf_counter() - start:.1f} s ({_load()})', flush=True)
        same = True if args.no_timing else timed_runs(args, work, paths)
        faults_ok = True if args.no_fault else fault_run(work, paths, args.fault_boxes, args.methods)
        return 0 if same and faults_ok else 1
    finally:
        if args.work is None:
            shutil.rmtree(work, ignore_errors=True)


def timed_runs(args: argparse.Namespace, work: Path, paths: list[Path]) -> bool:
    """Serial, then a local Ray (its start and shutdown timed with it); prints both and returns whether the
    results are identical."""
    from zone_group_ros.batch.jobs import BatchOptions, make_jobs
    from zone_group_ros.batch.runner import RayConfig, comparable, run_batch
    from zone_group_ros.grouping.groups import BOX_METHODS

    methods = BOX_METHODS if args.methods == 'all' else tuple(args.methods.split(','))
    options = BatchOptions(boxes=args.boxes, methods=tuple(methods))
    jobs = make_jobs(paths, [{}])
    print(f'serial: start ({_load()})', flush=True)
    serial = run_batch(jobs, options, work / 'serial', serial=True, progress=False)
    print(f'serial: {serial["run"]["seconds"]:.1f} s ({_load()})', flush=True)
    start = time.perf_counter()
    ray_results = run_batch(jobs, options, work / 'ray', ray_config=RayConfig(num_cpus=args.num_cpus),
                            progress=False)
    ray_seconds = time.perf_counter() - start  # Ray's start and shutdown included
    print(f'ray:    {ray_seconds:.1f} s, {ray_results["run"]["seconds"]:.1f} s of it in run_batch '
          f'({_load()})', flush=True)
    same = comparable(serial) == comparable(ray_results)
    ok = serial['overall']['ok'], ray_results['overall']['ok']
    ratio = ray_seconds / serial['run']['seconds'] if serial['run']['seconds'] else float('nan')
    print(f'batch bench: {len(jobs)} inputs, --boxes {args.boxes}: serial {serial["run"]["seconds"]:.1f} s, '
          f'ray {ray_seconds:.1f} s, ratio {ratio:.2f} (target <= 0.65 on 2 cores); results identical: '
          f'{"yes" if same else "NO"}; ok {ok[0]}/{ok[1]} of {len(jobs)}; {_load()}', flush=True)
    return same


def main(argv: list[str] | None = None) -> int:
    """``zone-group bench batch``."""
    parser = argparse.ArgumentParser(prog='zone-group bench batch', description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
