"""``zone-group batch``: one job over many inputs (sequences, KITTI label files, bags), on Ray or serially.

Per input: read the boxes (``--boxes gt``, ``det`` or a detector backend run on the images), group them with each
method and score the groups against the input's group labels; then one table (stdout) and ``DIR/results.json``
over all inputs. See docs/batch.md. Exit status: 0 when every input is ok, 1 when any failed (one
``batch: error: <name>: <message>`` line each on stderr), 2 for a usage error, 130 after Ctrl-C (the finished
inputs and a partial ``results.json`` are written).
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

USAGE_ERROR = 2
INTERRUPTED = 130


def _frames(text: str) -> tuple[int, int]:
    first, _, last = text.partition(':')
    try:
        lo, hi = int(first), int(last or first)
    except ValueError:
        raise argparse.ArgumentTypeError(f'--frames must look like A:B, got {text!r}') from None
    if hi < lo:
        raise argparse.ArgumentTypeError(f'--frames {text!r}: B is below A')
    return lo, hi


def _non_negative(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a whole number, got {text!r}') from None
    if value < 0:
        raise argparse.ArgumentTypeError(f'must not be negative, got {value}')
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``zone-group batch``."""
    parser.add_argument('inputs', nargs='+', metavar='INPUT',
                        help="sequence folders (seqinfo.ini), KITTI label files, bags (.mcap, .db3, rosbag2 "
                             "folder), or quoted globs of them ('runs/*')")
    parser.add_argument('--out', required=True, type=Path, metavar='DIR',
                        help='output folder: results.json, results/<input>.json, batch.json')
    parser.add_argument('--boxes', default='gt', help='gt (default), det, or a detector backend: hog, ssdlite, '
                        'fasterrcnn, onnx')
    parser.add_argument('--methods', default='all', metavar='M1,M2',
                        help='comma-separated grouping methods, or all (default)')
    parser.add_argument('--set', dest='sets', action='append', default=[], metavar='NODE.PARAM=V1,V2',
                        help='a parameter value, or several for a sweep (grid of all --set options); NODE is '
                             'grouping_node or detector_node, e.g. grouping_node.eps_ratio=1.0,1.5,2.0')
    parser.add_argument('--config', type=Path, help='grouping parameters YAML (a /grouping_node section)')
    parser.add_argument('--serial', action='store_true', help='run in this process, one input after the other, '
                        'without Ray (the reference)')
    parser.add_argument('--address', help='Ray cluster address (default: $RAY_ADDRESS, else a local Ray)')
    parser.add_argument('--num-cpus', type=int, help="CPUs of the local Ray (default: the machine's)")
    parser.add_argument('--max-retries', type=_non_negative, default=3,
                        help='retries of a task lost with its worker (default 3)')
    parser.add_argument('--resume', action='store_true', help='skip the inputs with an ok result in DIR')
    parser.add_argument('--device', default='cpu', help='fasterrcnn / onnx: cpu (default) or cuda[:N]')
    parser.add_argument('--gpus-per-task', type=float, default=1.0,
                        help='GPUs a task asks Ray for with a GPU backend on cuda (default 1)')
    parser.add_argument('--weights-path', default='', help='fasterrcnn / onnx: the model file')
    parser.add_argument('--labels-dir', type=Path, help='look for group labels as DIR/<input name>.csv first')
    parser.add_argument('--kitti-images', type=Path,
                        help='KITTI image_02 folder (default: image_02/ beside the label files\' label_02/)')
    parser.add_argument('--frames', type=_frames, metavar='A:B', help='only frames A..B of every input')
    parser.add_argument('--no-filter', action='store_true', help='group every valid box (no object filtering)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    parser.add_argument('--timeout', type=float, metavar='S',
                        help='an input whose work runs past S seconds fails (default: no limit)')
    parser.add_argument('--cpus-per-task', type=float, help='CPUs a Ray task declares (default 1; 2 with --replay)')
    parser.add_argument('--replay', action='store_true', help='bags: play each through the launched pipeline '
                        '(zone-group launch, one per method) and score its recorded /pedestrian_groups')
    parser.add_argument('--replay-rate', type=float, default=1.0, help='--replay: playback rate (default 1.0)')
    parser.add_argument('--domain-ids', default='215:232', metavar='A:B',
                        help='--replay: the ROS_DOMAIN_IDs the tasks take theirs from (default 215:232)')


def _usage(message: str) -> int:
    print(f'zone-group batch: error: {message}', file=sys.stderr)
    return USAGE_ERROR


@contextlib.contextmanager
def _sigterm_as_ctrl_c() -> Iterator[None]:
    """SIGTERM (a job scheduler, ``kill``) stops the run as Ctrl-C does: the finished inputs are written."""
    def on_term(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, on_term)
    except ValueError:  # not the main thread: leave SIGTERM alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _replay_options(args: argparse.Namespace) -> dict[str, Any]:
    """The replay and timeout fields of BatchOptions (BatchError for a bad --domain-ids, --replay-rate, --frames,
    --cpus-per-task or --timeout)."""
    import math

    from zone_group_ros.batch.replay import parse_domain_ids
    from zone_group_ros.errors import BatchError

    domain_ids = parse_domain_ids(args.domain_ids)
    if not (math.isfinite(args.replay_rate) and args.replay_rate > 0):
        raise BatchError(f'--replay-rate must be a positive number, got {args.replay_rate}')
    if args.cpus_per_task is not None and not (math.isfinite(args.cpus_per_task) and args.cpus_per_task > 0):
        raise BatchError(f'--cpus-per-task must be a positive number, got {args.cpus_per_task}')
    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0):
        raise BatchError(f'--timeout must be a positive number of seconds, got {args.timeout}')
    if not args.replay:
        return {'timeout': args.timeout}
    if args.frames is not None:
        raise BatchError('--frames does not apply to --replay (the pipeline plays the whole bag)')
    return {'replay': True, 'replay_rate': args.replay_rate, 'domain_ids': domain_ids,
            'replay_dir': args.out / 'replay', 'timeout': args.timeout}


def run(args: argparse.Namespace) -> int:
    """Run the batch; print the table, one error line per failed input; return the exit status."""
    from zone_group_ros.batch.jobs import BatchOptions, make_jobs
    from zone_group_ros.batch.render import format_table
    from zone_group_ros.batch.runner import RayConfig, run_batch
    from zone_group_ros.batch.settings import grid, parse_set, validate
    from zone_group_ros.errors import BatchError, ConfigError
    from zone_group_ros.grouping.groups import BOX_METHODS, GroupingParams

    try:
        from zone_group_ros.batch.inputs import expand_inputs

        methods = BOX_METHODS if args.methods == 'all' else tuple(
            m.strip() for m in args.methods.split(',') if m.strip())
        unknown = [m for m in methods if m not in BOX_METHODS]
        if unknown or not methods:
            raise BatchError(f"unknown method(s) {', '.join(unknown) or '(none given)'}; "
                             f"choose from {', '.join(BOX_METHODS)}")
        paths = expand_inputs(args.inputs)
        base = GroupingParams.from_yaml(args.config) if args.config else GroupingParams()
        settings = grid([parse_set(s) for s in args.sets])
        validate(settings, base, args.boxes)
        if args.boxes not in ('gt', 'det'):
            from zone_group_ros.detection.factory import backend_parameters

            backend_parameters(args.boxes)  # an unknown backend is a usage error, not 8 failed inputs
        detector_params = {'weights_path': args.weights_path} if args.weights_path else {}
        options = BatchOptions(boxes=args.boxes, methods=tuple(methods), config=args.config,
                               detector_params=detector_params, device=args.device, labels_dir=args.labels_dir,
                               kitti_images=args.kitti_images, frames=args.frames, apply_filter=not args.no_filter,
                               **_replay_options(args))
        config = RayConfig.for_options(options, cpus_per_task=args.cpus_per_task, gpus_per_task=args.gpus_per_task,
                                       address=args.address, num_cpus=args.num_cpus, max_retries=args.max_retries)
        jobs = make_jobs(paths, settings)
        with _sigterm_as_ctrl_c():
            results = run_batch(jobs, options, args.out, serial=args.serial, resume=args.resume, ray_config=config,
                                progress=not args.no_progress)
    except (BatchError, ConfigError) as exc:
        return _usage(str(exc))
    print(format_table(results))
    for entry in results['inputs']:
        if entry['status'] != 'ok':
            print(f'batch: error: {entry["name"]}: {entry["error"]}', file=sys.stderr)
    run_info = results['run']
    print(f'wrote {args.out / "results.json"} ({run_info["mode"]}, {run_info["seconds"]:.1f} s'
          + (f', {run_info["skipped"]} resumed' if run_info['skipped'] else '') + ')', file=sys.stderr)
    if run_info['interrupted']:
        print(f'batch: interrupted: {len(run_info["pending"])} job(s) not done; --resume finishes them',
              file=sys.stderr)
        return INTERRUPTED
    return 1 if results['overall']['failed'] else 0
