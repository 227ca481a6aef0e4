"""``zone-group bench realtime``: the launched pipeline (three node processes over DDS) at camera rates.

For every tracker x image size x frame rate: the synthetic street scene (``zone_group_ros.datasets.synth_scene``,
generated at that size and rate, cached under ``--work``) is converted to a bag and played at 1x into
``zone-group launch`` (detector, grouping and tracker nodes, the player, the recorder and the launcher's monitor,
which times every message by header stamp). Per run it reports: images played, ``/pedestrian_groups`` messages
(answered), images the tracker skipped and coasted (from the tracker's ``/diagnostics``), output fps, latency
median / p95 per stage (detector: image -> /pedestrians, grouping: /pedestrians -> /keyframe_groups, total: image
-> /pedestrian_groups), CPU per node process (share of one core, from /proc/<pid>/stat) and the tracked-box IoU
against the scene's truth (frames between keyframes, coasted ones included). ``--long`` adds one 60 s run at
30 fps 1080p of the first tracker and reports the p95 latency of its first and last 10 s (bounded latency does
not grow with the bag). ``--crowd`` runs the crowd scene instead (``zone-group synth --crowd``, 200 people or
``--crowd-size``) at 1920x1080, 30 fps, with the ``ground_truth`` detector (the recorded truth published on every
keyframe), so that the figures are those of grouping and tracking a crowd.

Timings depend on the machine and on what else runs on it: the load average is printed with the table.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from zone_group_ros.evaluation.realtime import NODES, format_table, tracked_box_iou

DEFAULT_TRACKERS = ('flow', 'csrt')
DEFAULT_RATES = (10.0, 15.0, 30.0)
DEFAULT_SIZES = ('960x540', '1920x1080')
TRACKER_STATUS = 'tracker_node: tracking'


def _tracker_defaults() -> dict[str, Any]:
    """The tracker node's parameter defaults, ROS form (imported here: the node module imports rclpy)."""
    from zone_group_ros.ros.tracker_node import PARAMETERS

    return PARAMETERS.ros_defaults()

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``zone-group bench realtime`` (all have defaults; the defaults take 4-5 minutes on an idle
    2-core machine, twice that under load)."""
    parser.add_argument('--duration', type=float, default=6.0, help='seconds of scene per run (default 6)')
    parser.add_argument('--rates', type=float, nargs='+', default=list(DEFAULT_RATES), help='camera fps (default 10 15 30)')
    parser.add_argument('--sizes', nargs='+', default=list(DEFAULT_SIZES), help='WxH (default 960x540 1920x1080)')
    parser.add_argument('--trackers', nargs='+', default=list(DEFAULT_TRACKERS),
                        help='tracker_node tracker values side by side (default flow csrt)')
    parser.add_argument('--detector', default='hog', help='detector backend (default hog; on images wider than 960 '
                        'it runs on a 960-wide copy: hog_upscale = 960 / width, unless --set says otherwise)')
    parser.add_argument('--config', type=Path, help='parameter YAML (default: config/synthetic.yaml)')
    parser.add_argument('--set', nargs='*', default=[], metavar='NODE.PARAM=VALUE',
                        help='extra parameter overrides, e.g. tracker_node.max_latency=0.0')
    parser.add_argument('--long', action='store_true', help='also one 60 s run at 30 fps 1920x1080 (first tracker)')
    parser.add_argument('--long-duration', type=float, default=60.0, help='seconds of the --long run (default 60)')
    parser.add_argument('--crowd', action='store_true', help='the crowd scene instead (zone-group synth --crowd, '
                        '200 people, 50+ groups): 1920x1080 at 30 fps with the ground_truth detector, so that the '
                        'figures are grouping and tracking only (--sizes, --rates and --detector are ignored)')
    parser.add_argument('--crowd-size', type=int, default=200, metavar='N', help='people in the --crowd scene '
                        '(default 200)')
    parser.add_argument('--work', type=Path, default=Path('out/bench_realtime'), help='scenes, bags, logs')
    parser.add_argument('--json', type=Path, help='write the figures as JSON here (zone-group report reads it)')


def _scene_bag(work: Path, width: int, height: int, fps: float, frames: int, crowd: int = 0) -> tuple[Path, Path]:
    """(scene folder, bag) of the synthetic scene (``crowd`` > 0: the crowd of that many people) at this size and
    rate, generated once and cached."""
    from zone_group_ros.bags.convert import convert_sequence
    from zone_group_ros.datasets.groups_csv import read_group_labels
    from zone_group_ros.datasets.mot import open_mot_sequence
    from zone_group_ros.datasets.synth import generate_sequence
    from zone_group_ros.datasets.synth_scene import SynthConfig

    name = f'{width}x{height}_{fps:g}fps_{frames}' + (f'_crowd{crowd}' if crowd > 0 else '')
    scene, bag = work / 'scenes' / name, work / 'bags' / name
    if not (scene / 'done').is_file():
        shutil.rmtree(scene, ignore_errors=True)
        shutil.rmtree(bag, ignore_errors=True)
        print(f'bench realtime: generating {name}', file=sys.stderr, flush=True)
        generate_sequence(scene, SynthConfig(frames=frames, width=width, height=height, fps=fps, crowd=crowd))
        (scene / 'done').write_text('')
    if not bag.exists():
        seq = open_mot_sequence(scene)
        convert_sequence(seq, bag, labels=read_group_labels(scene / 'groups.csv'))
    return scene, bag


def _percentiles(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {'median_ms': None, 'p95_ms': None}
    arr = np.asarray(values)
    return {'median_ms': round(float(np.median(arr)), 1), 'p95_ms': round(float(np.percentile(arr, 95)), 1)}


def run_one(args: argparse.Namespace, tracker: str, size: tuple[int, int], fps: float, duration: float,
            tag: str) -> dict[str, Any]:
    """One launched run; the figures of one table row."""
    from zone_group_ros.datasets.groups_csv import read_group_labels
    from zone_group_ros.datasets.mot import open_mot_sequence
    from zone_group_ros.evaluation.recording import read_recording
    from zone_group_ros.ros.tools.launcher import NODES as LAUNCHED
    from zone_group_ros.ros.tools.scripts import console_script
    from zone_group_ros.settings.files import config_or_default, parse_overrides, write_params

    frames = max(1, int(round(duration * fps)))
    crowd = args.crowd_size if getattr(args, 'crowd', False) else 0
    scene, bag = _scene_bag(args.work, size[0], size[1], fps, frames, crowd)
    tag += f'_crowd{crowd}' if crowd else ''
    run_dir = args.work / 'runs' / f'{tracker}_{size[0]}x{size[1]}_{fps:g}fps{tag}'
    shutil.rmtree(run_dir, ignore_errors=True)
    run_dir.mkdir(parents=True)
    overrides = parse_overrides(args.set, LAUNCHED)
    tracker_defaults = _tracker_defaults()
    overrides.setdefault('tracker_node', {})['tracker'] = tracker
    # A camera's pipeline: the tracker node's own overload defaults (the replay config holds keyframes back).
    for name in ('max_latency', 'overload_policy'):
        overrides['tracker_node'].setdefault(name, tracker_defaults[name])
    overrides.setdefault('detector_node', {})['backend'] = args.detector
    if args.detector == 'hog' and size[0] > 960:  # HOG on a 960-wide copy: the walkers are big enough there
        overrides['detector_node'].setdefault('hog_upscale', round(960 / size[0], 4))
    params = write_params(config_or_default(args.config), run_dir / 'params.yaml', overrides)
    stats_file = run_dir / 'stats.json'
    started = time.monotonic()
    proc = subprocess.run([console_script('zone-group'), 'launch', '--config', str(params), '--bag', str(bag), '--record',
                           str(run_dir / 'record'), '--stats', str(stats_file), '--log-dir', str(run_dir / 'logs'),
                           '--no-progress', '--expected-frames', str(frames)],
                          check=False, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    row: dict[str, Any] = {'tracker': tracker, 'size': f'{size[0]}x{size[1]}', 'fps': fps, 'frames': frames,
                           'exit_code': proc.returncode, 'wall_s': round(time.monotonic() - started, 1)}
    if not stats_file.is_file():
        row['error'] = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else 'no statistics'
        return row
    stats = json.loads(stats_file.read_text())
    diag = stats.get('diagnostics', {}).get(TRACKER_STATUS, {})
    series = stats.get('tracker_series', [])
    seq = open_mot_sequence(scene)
    outputs, _, _ = read_recording(run_dir / 'record', seq.frame_rate, seq.first_frame)
    iou = tracked_box_iou(outputs, seq.boxes, read_group_labels(scene / 'groups.csv'))
    row.update({
        'images_seen': stats.get('images_seen'),
        'published': stats.get('group_messages'),
        'skipped': int(diag['skipped_frames']) if 'skipped_frames' in diag else None,
        'coasted': int(diag['coasted_frames']) if 'coasted_frames' in diag else None,
        'output_fps': stats.get('output_fps'),
        'latency': {k: stats.get(k) for k in ('detector', 'grouping', 'tracker')},
        'cpu_percent': {n: (stats.get('cpu', {}).get(n) or {}).get('cpu_percent') for n in NODES},
        'tracked_box_iou': None if iou is None else round(iou, 3),
        'first_10s': _percentiles([ms for t, ms in series if t < 10.0]),
        'last_10s': _percentiles([ms for t, ms in series if t >= max(0.0, series[-1][0] - 10.0)] if series else []),
    })
    if proc.returncode != 0:
        row['error'] = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else f'exit {proc.returncode}'
    return row


def _loadavg() -> str:
    try:
        return ' '.join(Path('/proc/loadavg').read_text().split()[:3])
    except OSError:
        return '?'


def run(args: argparse.Namespace) -> int:
    """Run every configuration, print the table, write --json."""
    from zone_group_ros.datasets.sequence import parse_size

    sizes = []
    for text in args.sizes:
        size = parse_size(text)
        if size is None:
            raise SystemExit(f'zone-group bench realtime: error: bad size {text!r} (want WxH)')
        sizes.append(size)
    if args.duration <= 0 or any(not r > 0 for r in args.rates) or args.crowd_size < 1:
        raise SystemExit('zone-group bench realtime: error: --duration, --rates and --crowd-size must be positive')
    if args.crowd:  # grouping and tracking of a crowd only: recorded truth instead of a detector
        sizes, args.rates, args.detector = [(1920, 1080)], [30.0], 'ground_truth'
    result: dict[str, Any] = {'detector': args.detector, 'duration_s': args.duration, 'rows': [],
                              'when': time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime()),
                              'machine': {'cpus': os.cpu_count(), 'loadavg_before': _loadavg()}}
    for size in sizes:
        for fps in args.rates:
            for tracker in args.trackers:
                row = run_one(args, tracker, size, fps, args.duration, '')
                print(f"bench realtime: {tracker} {size[0]}x{size[1]} {fps:g} fps: {row.get('published')} of "
                      f"{row['frames']} answered, p95 {(row.get('latency') or {}).get('tracker', {}).get('p95_ms')} ms"
                      f"{' ERROR ' + row['error'] if 'error' in row else ''}", file=sys.stderr, flush=True)
                result['rows'].append(row)
    if args.long:
        result['long'] = run_one(args, args.trackers[0], (1920, 1080), 30.0, args.long_duration, '_long')
    result['machine']['loadavg_after'] = _loadavg()
    print(format_table(result))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))
    return 0 if all('error' not in r for r in result['rows']) else 1
