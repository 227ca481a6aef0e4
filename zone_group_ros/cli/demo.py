"""``zone-group demo``: the whole system on the embedded synthetic scene, end to end over DDS.

1. generate the synthetic street scene (``zone-group synth``), unless it is already there;
2. convert it to an MCAP bag (``zone-group convert``), unless it is already there;
3. run the pipeline (``zone-group launch``: detector, grouping and tracker nodes as processes, the player and
   the recorder) with a real detector, recording ``/pedestrian_groups``, ``/keyframe_groups`` and ``/pedestrians``;
4. score the recording against the scene's truth (ARI / F1 on keyframes, group-id switches, box IoU) and write
   ``out/demo/``: ``demo.mp4`` (annotated video), ``contact_sheet.png``, ``birds_eye.png`` (the groups' ground
   positions over time, from the GroundPoint fields), ``summary.json``, and print a table.

Reading, scoring and drawing the recording is :mod:`zone_group_ros.evaluation.recording`'s. Nothing is
downloaded: the scene is generated, the detectors are OpenCV's HOG or the packaged SSDLite model.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from zone_group_ros.errors import ZoneGroupError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``zone-group demo``."""
    parser.add_argument('--out', type=Path, help='output folder (default out/demo, with --cameras 2 '
                        'out/demo_cameras)')
    parser.add_argument('--cameras', type=int, choices=(1, 2), default=1,
                        help='1 (default): one camera through zone-group launch; 2: the scene from two cameras, two '
                        'namespaced pipelines and the fusion node (cli/demo_cameras.py)')
    parser.add_argument('--frames', type=int, default=150, help='frames of the synthetic scene (default 150)')
    parser.add_argument('--size', default='960x540', help='image size WxH (default 960x540)')
    parser.add_argument('--seed', type=int, default=0, help='scene seed (default 0)')
    parser.add_argument('--detector', default='zone_hog',
                        help='detector backend: zone_hog (default), hog, ssdlite, fasterrcnn, ground_truth')
    parser.add_argument('--method', help="grouping method (default: the config's, temporal in config/synthetic.yaml)")
    parser.add_argument('--rate', type=float, default=1.0, help='bag playback rate (default 1.0 = 10 fps)')
    parser.add_argument('--config', type=Path, help='parameter YAML (default: config/synthetic.yaml)')
    parser.add_argument('--fresh', action='store_true', help='regenerate the scene and the bag')
    parser.add_argument('--set', nargs='*', default=[], metavar='NODE.PARAM=VALUE',
                        help='parameter overrides on top of --config, e.g. tracker_node.max_latency=0.1 (the live '
                        'budget; with --rate 3 the scene plays at 30 fps)')


def run(args: argparse.Namespace) -> int:
    """Run the demo."""
    import shutil

    from zone_group_ros.bags.convert import convert_sequence
    from zone_group_ros.datasets.groups_csv import read_group_labels
    from zone_group_ros.datasets.mot import open_mot_sequence
    from zone_group_ros.datasets.sequence import parse_size
    from zone_group_ros.datasets.synth_scene import SynthConfig
    from zone_group_ros.evaluation.recording import format_summary, summarise
    from zone_group_ros.ros.tools.launcher import NODES as LAUNCHED
    from zone_group_ros.ros.tools.scripts import console_script
    from zone_group_ros.settings.files import config_or_default, parse_overrides, write_params

    if args.cameras == 2:
        from zone_group_ros.cli import demo_cameras

        if args.set:
            raise ZoneGroupError('--set is for the one-camera demo; give --cameras 2 a --config instead')

        args.out = args.out or Path('out/demo_cameras')
        return demo_cameras.run(args)
    overrides = parse_overrides(args.set, LAUNCHED)  # a bad item fails before minutes of scene and bag
    size = parse_size(args.size)
    assert size is not None
    out: Path = args.out or Path('out/demo')
    out.mkdir(parents=True, exist_ok=True)
    scene_dir = out / 'scene'
    bag = out / 'scene_bag'
    record = out / 'pedestrian_groups_bag'
    started = time.monotonic()
    timings: dict[str, float] = {}

    cfg = SynthConfig(frames=args.frames, width=size[0], height=size[1], seed=args.seed)
    _make_scene(out, cfg, args.fresh, timings)
    seq = open_mot_sequence(scene_dir)
    labels = read_group_labels(scene_dir / 'groups.csv')
    if not bag.exists():
        t0 = time.monotonic()
        convert_sequence(seq, bag, labels=labels, progress=True)
        timings['convert_s'] = round(time.monotonic() - t0, 1)

    overrides.setdefault('detector_node', {})['backend'] = args.detector
    if args.method:
        overrides.setdefault('grouping_node', {})['method'] = args.method
    params = write_params(config_or_default(args.config), out / 'params.yaml', overrides)
    shutil.rmtree(record, ignore_errors=True)
    stats_file = out / 'launch_stats.json'
    t0 = time.monotonic()
    launch = subprocess.run([console_script('zone-group'), 'launch', '--config', str(params), '--bag', str(bag),
                             '--record', str(record), '--rate', str(args.rate), '--stats', str(stats_file),
                             '--log-dir', str(out / 'logs')], check=False)
    timings['pipeline_s'] = round(time.monotonic() - t0, 1)
    if launch.returncode != 0:
        raise ZoneGroupError(f'the pipeline failed (exit {launch.returncode}); node logs are in {out / "logs"}')

    import yaml

    grouping = (yaml.safe_load(params.read_text()) or {}).get('/grouping_node', {}).get('ros__parameters', {})
    summary = summarise(seq, labels, record, json.loads(stats_file.read_text()), out, seed=args.seed,
                        detector=args.detector, method=args.method,
                        horizon_ratio=float(grouping.get('horizon_ratio', 0.5)),
                        camera_height=float(grouping.get('camera_height', 1.5)),
                        camera_pitch_deg=float(grouping.get('camera_pitch', 0.0)))
    summary['timings'] = {**timings, 'total_s': round(time.monotonic() - started, 1)}
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    print(format_summary(summary))
    print(f'\nwrote {out}/demo.mp4, contact_sheet.png, birds_eye.png, summary.json', file=sys.stderr)
    return 0


def _make_scene(out: Path, cfg: Any, fresh: bool, timings: dict[str, float]) -> None:
    """``out/scene`` for ``cfg`` (a SynthConfig), made again (and its bag removed) when ``fresh`` or when the
    scene there was made with other settings (``out/scene.json``)."""
    import shutil

    from tqdm import tqdm

    from zone_group_ros.datasets.synth import generate_sequence

    stamp_file = out / 'scene.json'
    wanted = {'frames': cfg.frames, 'width': cfg.width, 'height': cfg.height, 'seed': cfg.seed}
    if fresh or not stamp_file.is_file() or json.loads(stamp_file.read_text()) != wanted:
        shutil.rmtree(out / 'scene', ignore_errors=True)
        shutil.rmtree(out / 'scene_bag', ignore_errors=True)
        t0 = time.monotonic()
        with tqdm(total=cfg.frames, desc='synth', unit='frame', file=sys.stderr) as bar:
            generate_sequence(out / 'scene', cfg, progress=bar.update)
        timings['synth_s'] = round(time.monotonic() - t0, 1)
        stamp_file.write_text(json.dumps(wanted))
