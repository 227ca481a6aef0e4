"""``zone-group bench pipeline``: detection + grouping + tracking time per ten-frame window (the paper's Table 5).

The paper (Section V.E, Table 5) detects pedestrians on one frame, tracks them over the next nine, and compares
one tracker per group with one tracker per pedestrian, five tests per method, averaged. This bench does the same
with the project's core code (the code the nodes run): for every window of ``--frames`` frames, the first frame is
the keyframe; the detector runs on it (timed once per window and repeat, shared by every method, since detection
does not depend on the method), ``group_frame`` clusters the detections with each method (timed per method), and a
fresh ``GroupTracker`` (``keyframe_interval`` = window length) is started on the keyframe's groups and updated on
the other frames, once with ``track_individuals=False`` (one visual tracker per group) and once with
``track_individuals=True`` (one per pedestrian); the tracking time of a window includes the keyframe (re)start.
The two modes alternate which goes first from one repeat to the next. Times are wall clock, in ms per window,
averaged over windows and repeats; the tracking part is also given in process CPU time (steadier on a shared
machine).

Scenes
------
- ``synthetic``: the synthetic street of :mod:`zone_group_ros.datasets.synth_scene`, rendered at ``--size`` (960x540 by
  default), ``--windows`` consecutive windows, detector ``hog`` (the synthetic config's detector).
- ``MOT17``: the real frames in ``../shared/data/mot17/*/img1`` when that folder exists. Only the first 4-8 images
  of each sequence are shipped there, so each sequence is one window of as many frames as it has (up to
  ``--frames``); frames wider than the ``--size`` width are resized to it. Detector ``ssdlite``.

``--boxes gt`` replaces the detector with the ground-truth boxes of the keyframe (detection time 0) to isolate the
tracking part; the grouping then also drops boxes less than 25% visible (as ``bench tracking`` does), so hidden
people are not tracked. The grouping parameters are read from ``config/synthetic.yaml`` and ``config/mot17.yaml``
(the pipeline's), or are the defaults when those files are absent; so are the detector settings (HOG pyramid
step 1.05 on the synthetic scene, SSDLite with 2x2 tiling on MOT17). The tracker runs on the frame scaled by
``--scale`` (0.5 by default, as the tracker node in those configs).

JSON (``--json FILE``)
----------------------
::

    {"bench": "pipeline",
     "settings": {"frames", "windows", "repeats", "tracker", "scale", "threads", "size": [w, h], "boxes",
                  "methods": [...]},
     "scenes": {"<scene>": {"detector": "hog" | "ssdlite" | "gt", "windows": int, "frames": [per window],
                            "image_size": [w, h] (of the first window), "note": str,
                            "methods": {"<method>": {
                                "detect_ms", "group_ms",                        # per window
                                "track_ms_groups", "track_ms_individuals",      # per window, keyframe included
                                "track_cpu_ms_groups", "track_cpu_ms_individuals",
                                "total_ms_groups", "total_ms_individuals",      # detect + group + track
                                "trackers_groups", "trackers_individuals",      # visual trackers per window
                                "ratio_total", "ratio_track"}}}}}               # groups / individuals

Every time is a mean in milliseconds per window; ``trackers_*`` are the mean numbers of visual trackers started
on a keyframe; ``total_ms_* = detect_ms + group_ms + track_ms_*``.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from zone_group_ros.bench.tracking import DEFAULT_MOT, BenchFrame, mot_scene
from zone_group_ros.grouping.groups import METHODS, GroupingParams, group_frame
from zone_group_ros.types import Frame

CONFIGS = {'synthetic': 'synthetic.yaml', 'MOT17': 'mot17.yaml'}  # the pipeline's parameter files
GT_MIN_VISIBILITY = 0.25  # --boxes gt: as in bench tracking, people hidden by more than 3/4 are not tracked


@dataclass(frozen=True, slots=True)
class Scene:
    """The windows of one scene, the detector that finds the keyframe pedestrians and the grouping parameters."""

    name: str
    detector: str  # a detector backend name, or 'gt'
    windows: list[list[BenchFrame]]
    params: GroupingParams
    note: str = ''


@dataclass(slots=True)
class MethodTimes:
    """Per-window means for one method on one scene (the JSON's per-method record)."""

    detect_ms: float
    group_ms: float
    track_ms_groups: float
    track_ms_individuals: float
    track_cpu_ms_groups: float
    track_cpu_ms_individuals: float
    total_ms_groups: float
    total_ms_individuals: float
    trackers_groups: float
    trackers_individuals: float
    ratio_total: float
    ratio_track: float


@dataclass(slots=True)
class _Samples:
    group_ms: list[float] = field(default_factory=list)
    track_ms: dict[bool, list[float]] = field(default_factory=lambda: {False: [], True: []})
    track_cpu_ms: dict[bool, list[float]] = field(default_factory=lambda: {False: [], True: []})
    trackers: dict[bool, list[int]] = field(default_factory=lambda: {False: [], True: []})


def parse_size(text: str) -> tuple[int, int]:
    """``'960x540'`` -> (960, 540).

    Raises
    ------
    ConfigError
        When the text is not WIDTHxHEIGHT with both at least 64.
    """
    from zone_group_ros.errors import ConfigError

    parts = text.lower().split('x')
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        raise ConfigError(f'--size must be WIDTHxHEIGHT, got {text!r}') from None
    if width < 64 or height < 64:
        raise ConfigError(f'--size must be at least 64x64, got {text!r}')
    return width, height


def grouping_params(config_name: str, gt_boxes: bool) -> GroupingParams:
    """The pipeline's grouping parameters from the shipped ``config/<config_name>``."""
    import dataclasses

    from zone_group_ros.settings.files import find_config

    params = GroupingParams.from_yaml(find_config(config_name))
    return dataclasses.replace(params, min_visibility=GT_MIN_VISIBILITY) if gt_boxes else params


def detector_kwargs(config_name: str, backend: str) -> dict[str, Any]:
    """``make_detector`` keywords from the ``/detector_node`` section of ``config/<config_name>``.

    The settings are used only when that section names the same backend (else the backend's defaults). The node's
    parameter names are mapped here rather than through ``ros.detector_node.detector_params``, which would pull
    rclpy into a core benchmark.
    """
    import yaml

    from zone_group_ros.detection.factory import backend_parameters
    from zone_group_ros.settings.files import find_config, node_section_key

    data = yaml.safe_load(find_config(config_name).read_text(encoding='utf-8')) or {}
    section = data.get(node_section_key(data, 'detector_node') or '/detector_node', {}) or {}
    values = section.get('ros__parameters', {}) or {}
    if values.get('backend') != backend:
        return {}
    renamed = {'hog_scale': 'scale', 'hog_upscale': 'upscale'}
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        name = renamed.get(key, key)
        if name in backend_parameters(backend) and name not in ('model_path', 'weights_path', 'device'):
            kwargs[name] = value
    if 'score_threshold' in kwargs and float(kwargs['score_threshold']) < 0:
        kwargs['score_threshold'] = None  # negative: the backend's default
    if 'classes' in kwargs:
        kwargs['classes'] = tuple(str(c) for c in kwargs['classes'])
    if 'tile_grid' in kwargs:
        kwargs['tile_grid'] = tuple(int(v) for v in kwargs['tile_grid'])
    return kwargs


def synthetic_windows(windows: int, frames: int, width: int, height: int, seed: int = 0) -> list[list[BenchFrame]]:
    """``windows`` consecutive windows of ``frames`` synthetic frames; ground truth on each window's first frame.

    (``bench_tracking.synthetic_scene`` renders at a 16:9 size from the width only; ``--size`` gives both here.)
    """
    from zone_group_ros.datasets.synth import iter_frame_images
    from zone_group_ros.datasets.synth_scene import SynthConfig, simulate

    config = SynthConfig(frames=windows * frames, width=width, height=height, seed=seed, fps=10.0)
    scene = simulate(config)
    truth = scene.annotations()
    out: list[list[BenchFrame]] = []
    for index, image in iter_frame_images(scene):
        k = index - 1
        if k % frames == 0:
            out.append([])
        out[-1].append(BenchFrame(image.copy(), k / config.fps, truth[index] if k % frames == 0 else None))
    return out


def mot_windows(mot: Path, frames: int, width: int) -> tuple[list[list[BenchFrame]], list[str]]:
    """One window per MOT17 sequence under ``mot`` (or ``mot`` itself): its first ``frames`` images present."""
    mot = mot.resolve()
    seqs = [mot] if (mot / 'img1').is_dir() else sorted(p for p in mot.glob('MOT17-*') if (p / 'img1').is_dir())
    return [mot_scene(p, frames, width, frames) for p in seqs], [p.name for p in seqs]


def _track_window(window: list[BenchFrame], groups: Any, pedestrians: Any, method: str, backend: str, scale: float,
                  threads: int, individuals: bool) -> tuple[float, float]:
    """Wall and CPU ms to start the trackers on the keyframe and follow them through the window."""
    from zone_group_ros.errors import TrackingError
    from zone_group_ros.tracking.group_tracker import GroupTracker, TrackingConfig

    config = TrackingConfig(backend=backend, scale=scale, threads=threads, keyframe_interval=len(window),
                            buffer_size=max(2, len(window)), track_individuals=individuals)
    with GroupTracker(config) as tracker:
        key = window[0]
        t0, c0 = time.perf_counter(), time.process_time()
        outputs = len(tracker.on_frame(key.stamp, key.image))
        outputs += len(tracker.on_keyframe_groups(key.stamp, groups, method, pedestrians=pedestrians))
        for bf in window[1:]:
            outputs += len(tracker.on_frame(bf.stamp, bf.image))
        wall, cpu = 1e3 * (time.perf_counter() - t0), 1e3 * (time.process_time() - c0)
    if outputs != len(window):  # the tracker must emit one output per frame, else the timing is not of a window
        raise TrackingError(f'tracker emitted {outputs} outputs for a {len(window)}-frame window')
    return wall, cpu


def bench_scene(scene: Scene, detector: Any, methods: tuple[str, ...], repeats: int, backend: str = 'csrt',
                scale: float = 1.0, threads: int = 1) -> dict[str, MethodTimes]:
    """Time every window ``repeats`` times: detection once, then per method grouping and both tracking modes.

    ``detector`` is a :class:`~zone_group_ros.detection.base.Detector`, or None for the keyframe's ground truth.
    """
    from zone_group_ros.errors import ConfigError

    if not scene.windows or repeats < 1:
        raise ConfigError(f'scene {scene.name}: need at least one window and one repeat')
    detect_ms: list[float] = []
    samples = {m: _Samples() for m in methods}
    for repeat in range(repeats):
        for window in scene.windows:
            key = window[0]
            height, width = key.image.shape[:2]
            if detector is None:
                frame = key.pedestrians if key.pedestrians is not None else Frame(0, [], width, height)
                detect_ms.append(0.0)
            else:
                t0 = time.perf_counter()
                found = detector.detect(key.image)
                detect_ms.append(1e3 * (time.perf_counter() - t0))
                frame = Frame(0, found, width, height)
            for method in methods:
                s = samples[method]
                t0 = time.perf_counter()
                result = group_frame(frame, scene.params, method=method)
                s.group_ms.append(1e3 * (time.perf_counter() - t0))
                # alternate the order of the modes so neither always runs on a warmer cache
                for individuals in ((False, True) if repeat % 2 == 0 else (True, False)):
                    wall, cpu = _track_window(window, result.groups, result.pedestrians, method, backend, scale,
                                              threads, individuals)
                    s.track_ms[individuals].append(wall)
                    s.track_cpu_ms[individuals].append(cpu)
                    s.trackers[individuals].append(len(result.pedestrians) if individuals else len(result.groups))
    det = float(np.mean(detect_ms))
    out: dict[str, MethodTimes] = {}
    for method, s in samples.items():
        grp = float(np.mean(s.group_ms))
        trk = {mode: float(np.mean(v)) for mode, v in s.track_ms.items()}
        tot = {mode: det + grp + trk[mode] for mode in trk}
        out[method] = MethodTimes(
            detect_ms=det, group_ms=grp, track_ms_groups=trk[False], track_ms_individuals=trk[True],
            track_cpu_ms_groups=float(np.mean(s.track_cpu_ms[False])),
            track_cpu_ms_individuals=float(np.mean(s.track_cpu_ms[True])),
            total_ms_groups=tot[False], total_ms_individuals=tot[True],
            trackers_groups=float(np.mean(s.trackers[False])), trackers_individuals=float(np.mean(s.trackers[True])),
            ratio_total=tot[False] / tot[True] if tot[True] else float('nan'),
            ratio_track=trk[False] / trk[True] if trk[True] else float('nan'))
    return out


def format_table(name: str, results: dict[str, MethodTimes]) -> str:
    """One scene's figures as a plain-text table (ms per window), with groups / individuals ratios."""
    lines = [f"{name}: ms per window (wall; 'cpu' = process CPU time of tracking)",
             f"{'method':<9} {'detect':>8} {'group':>6} {'track grp':>9} {'track ind':>9} {'cpu grp':>8} "
             f"{'cpu ind':>8} {'total grp':>9} {'total ind':>9} {'trackers g/i':>12} {'total g/i':>16} "
             f"{'track g/i':>16}"]
    for method, r in results.items():
        lines.append(
            f'{method:<9} {r.detect_ms:>8.1f} {r.group_ms:>6.2f} {r.track_ms_groups:>9.1f} '
            f'{r.track_ms_individuals:>9.1f} {r.track_cpu_ms_groups:>8.1f} {r.track_cpu_ms_individuals:>8.1f} '
            f'{r.total_ms_groups:>9.1f} {r.total_ms_individuals:>9.1f} '
            f'{f"{r.trackers_groups:.1f}/{r.trackers_individuals:.1f}":>12} '
            f'{f"{r.ratio_total:.3f} ({100 * (1 - r.ratio_total):.1f}%)":>16} '
            f'{f"{r.ratio_track:.3f} ({100 * (1 - r.ratio_track):.1f}%)":>16}')
    lines.append("  g/i = groups / individuals; (x%) = time saved by tracking groups instead of individuals")
    return '\n'.join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``zone-group bench pipeline``."""
    parser.add_argument('--frames', type=int, default=10, help="frames per window (default 10, the paper's: "
                        'detect on 1, track 9)')
    parser.add_argument('--windows', type=int, default=3, help='synthetic windows (default 3)')
    parser.add_argument('--repeats', type=int, default=2, help='times every window is run (default 2; the '
                        'paper ran 5 tests, fewer keep the default run near 3 minutes on 2 cores)')
    parser.add_argument('--tracker', choices=('csrt', 'kcf'), default='csrt', help="visual tracker (default csrt, "
                        "the paper's)")
    parser.add_argument('--scale', type=float, default=0.5, help='track on frames resized by this factor '
                        "(default 0.5, the tracker node's setting in config/*.yaml; 1.0 is about 1.5x slower)")
    parser.add_argument('--threads', type=int, default=1, help='tracker threads (default 1)')
    parser.add_argument('--methods', default='all', help=f"comma-separated, or all (default: {','.join(METHODS)})")
    parser.add_argument('--size', default='960x540', help='synthetic frame size; MOT frames wider than its width '
                        'are resized to it (default 960x540)')
    parser.add_argument('--boxes', choices=('det', 'gt'), default='det', help='det: run the detectors; gt: '
                        'ground-truth boxes, detection time 0 (default det)')
    parser.add_argument('--synthetic-detector', default='hog', help='detector backend on the synthetic scene '
                        '(default hog)')
    parser.add_argument('--mot-detector', default='ssdlite', help='detector backend on MOT17 (default ssdlite)')
    parser.add_argument('--mot', type=Path, default=DEFAULT_MOT, help='MOT17 folder of sequences, or one sequence '
                        '(default ../shared/data/mot17)')
    parser.add_argument('--no-synthetic', action='store_true', help='skip the synthetic scene')
    parser.add_argument('--no-mot', action='store_true', help='skip the MOT17 scene')
    parser.add_argument('--seed', type=int, default=0, help='synthetic scene seed (default 0)')
    parser.add_argument('--json', type=Path, default=None, help='also write the figures to this JSON file')


def _describe_detector(detector: Any) -> str:
    if detector is None:
        return 'ground-truth boxes (no detector, detection time 0)'
    name = getattr(detector, 'name', type(detector).__name__)
    if name == 'hog':
        return f'hog (OpenCV HOG + linear SVM, pyramid scale {detector.scale}, upscale {detector.upscale})'
    if name == 'ssdlite':
        tiles = f'frame + {detector.tile_grid[0]}x{detector.tile_grid[1]} tiles' if detector.tiling else 'no tiling'
        return (f'ssdlite (SSDLite-MobileNetV2 ONNX, onnxruntime CPU, model {detector.model_path.name}, {tiles})')
    return str(name)


def run(args: Any) -> int:
    """Build the scenes, time them, print one table per scene and write the JSON when asked."""
    from zone_group_ros.detection.factory import make_detector
    from zone_group_ros.errors import ConfigError

    if args.frames < 2 or args.windows < 1 or args.repeats < 1 or args.threads < 1:
        raise ConfigError('need --frames >= 2, --windows >= 1, --repeats >= 1 and --threads >= 1')
    if not 0.0 < args.scale <= 1.0:
        raise ConfigError(f'--scale must be in (0, 1], got {args.scale}')
    width, height = parse_size(args.size)
    methods = METHODS if args.methods == 'all' else tuple(m.strip() for m in args.methods.split(','))
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise ConfigError(f"unknown method(s) {', '.join(unknown)} (known: {', '.join(METHODS)})")
    gt = args.boxes == 'gt'
    scenes: list[Scene] = []
    if not args.no_synthetic:
        scenes.append(Scene('synthetic', 'gt' if gt else args.synthetic_detector,
                            synthetic_windows(args.windows, args.frames, width, height, args.seed),
                            grouping_params('synthetic.yaml', gt),
                            f'{args.windows} consecutive windows of {args.frames} frames'))
    if not args.no_mot:
        windows, names = mot_windows(Path(args.mot), args.frames, width) if Path(args.mot).is_dir() else ([], [])
        if windows:
            lengths = ', '.join(f'{n} {len(w)}' for n, w in zip(names, windows, strict=True))
            scenes.append(Scene('MOT17', 'gt' if gt else args.mot_detector, windows, grouping_params('mot17.yaml', gt),
                                f'one window per sequence, as long as the shipped frames allow '
                                f'(at most {args.frames}): {lengths}'))
        else:
            print(f'skipping MOT17: no sequence under {args.mot} (the shared data folder is only on the project '
                  'machines)')
    if not scenes:
        print('no scene to run')
        return 1
    print(f'tracker: {args.tracker} (OpenCV), scale {args.scale}, threads {args.threads}; methods: '
          f'{", ".join(methods)}; {args.repeats} repeat(s) per window; keyframe = first frame of each window')
    report: dict[str, Any] = {'bench': 'pipeline', 'settings': {
        'frames': args.frames, 'windows': args.windows, 'repeats': args.repeats, 'tracker': args.tracker,
        'scale': args.scale, 'threads': args.threads, 'size': [width, height], 'boxes': args.boxes,
        'methods': list(methods)}, 'scenes': {}}
    for scene in scenes:
        detector = None if scene.detector == 'gt' else make_detector(
            scene.detector, **detector_kwargs(CONFIGS[scene.name], scene.detector))
        h, w = scene.windows[0][0].image.shape[:2]
        print(f'\n{scene.name}: detector {_describe_detector(detector)}; {len(scene.windows)} window(s), '
              f'{scene.note}; frames {w}x{h}', flush=True)
        results = bench_scene(scene, detector, methods, args.repeats, args.tracker, args.scale, args.threads)
        print(format_table(scene.name, results), flush=True)
        report['scenes'][scene.name] = {
            'detector': scene.detector, 'windows': len(scene.windows), 'frames': [len(x) for x in scene.windows],
            'image_size': [w, h], 'note': scene.note, 'methods': {m: asdict(r) for m, r in results.items()}}
    if args.json is not None:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(report, indent=2) + '\n', encoding='utf-8')
        print(f'\nwrote {path}')
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the bench without the ``zone-group`` dispatcher."""
    parser = argparse.ArgumentParser(prog='zone-group bench pipeline', description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    raise SystemExit(main())
