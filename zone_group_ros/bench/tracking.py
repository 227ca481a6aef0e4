"""``zone-group bench tracking``: tracker cost and tracked-box quality, groups vs individuals (the paper's Table 5).

Two scenes: the synthetic street of ``zone_group_ros.datasets.synth_scene`` (exact boxes on every frame), and the
real MOT17 frames in ``../shared/data/mot17/*/img1`` (only the first 4-8 images of each sequence are shipped
there, so every sequence is one segment: a keyframe on its first image, then its other images tracked; segments
are timed together; the truth is ``gt/gt.txt``). Each scene is run at every width of ``--widths`` (the synthetic
street rendered at width x 9/16, MOT frames wider than it resized down, never up), and the ground-truth
pedestrians of every keyframe (every ``--interval``-th frame) are grouped with the project's zone-based
clustering (``group_frame``, z-dbscan, default filter plus visibility >= 0.25 so that hidden people are not
tracked). Then, side by side on the same frames, the ``GroupTracker`` follows them with one tracker per group
and (``--modes``) with one tracker per pedestrian, for every backend of ``--backends`` (the node's csrt, kcf,
flow, and the bench-only OpenCV variants of ``BENCH_VARIANTS``) and every scale of ``--scales``. Keyframe groups
are handed over at once (no pipeline latency), so the times are the tracker's own. Printed per configuration:
trackers per frame, ms per tracked frame (wall, and process CPU time, which is steadier on a shared machine),
ms per update per tracker, keyframe (re)start ms, total ms, frames per second, the tracked-box IoU with the
truth between keyframes (a lost group scores 0) and the share of lost group-frames; then the ratios
groups / individuals.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from zone_group_ros.types import Box, Frame, Group, Pedestrian

DEFAULT_MOT = Path(__file__).resolve().parents[2] / '..' / 'shared' / 'data' / 'mot17'


@dataclass(frozen=True, slots=True)
class BenchFrame:
    """One frame of a bench scene: image (resized), stamp, the pedestrians (on keyframes only), and the
    ground-truth pedestrians of every frame (for the tracked-box IoU; None when unknown)."""

    image: NDArray[np.uint8]
    stamp: float
    pedestrians: Frame | None
    truth: Frame | None = None
    groups: tuple[Group, ...] | None = None  # the true groups (crowd scenes): tracked instead of clustering


@dataclass(frozen=True, slots=True)
class BenchResult:
    """Timing of one configuration on one scene."""

    scene: str
    backend: str
    scale: float
    mode: str  # 'groups' or 'individuals'
    frames: int
    tracked_frames: int
    tracks_per_frame: float  # mean number of visual trackers updated per tracked frame
    ms_per_frame: float  # mean tracker wall time on a tracked (non-keyframe) frame
    cpu_ms_per_frame: float  # the same in process CPU time (less disturbed by other loads on the machine)
    ms_per_update: float  # ms_per_frame / trackers per frame
    ms_keyframe: float  # mean time to (re)start the trackers on a keyframe
    total_ms: float
    iou: float = float('nan')  # mean IoU of tracked group boxes with the truth between keyframes (lost = 0)
    lost: float = float('nan')  # fraction of those group-frames where the group was lost


def _resize_frame(frame: Frame, factor: float, width: int, height: int) -> Frame:
    peds = [Pedestrian(p.id, Box(p.box.x * factor, p.box.y * factor, p.box.w * factor, p.box.h * factor),
                       p.score, p.class_name, p.visibility) for p in frame.pedestrians]
    return Frame(frame.index, peds, width, height)


def _resize(image: NDArray[np.uint8], width: int) -> tuple[NDArray[np.uint8], float]:
    import cv2

    factor = width / image.shape[1]
    if factor >= 1.0:  # never upscale
        return image, 1.0
    height = int(round(image.shape[0] * factor))
    return cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA), factor  # type: ignore[return-value]


def synthetic_scene(frames: int, width: int, interval: int, seed: int = 0, crowd: int = 0) -> list[BenchFrame]:
    """The synthetic street (rendered at ``width`` x 9/16 width): exact boxes on every frame, given on keyframes;
    with ``crowd`` > 0 the crowd scene of about that many people."""
    from zone_group_ros.datasets.synth import iter_frame_images
    from zone_group_ros.datasets.synth_scene import SynthConfig, simulate

    height = int(round(width * 9 / 16))
    scene = simulate(SynthConfig(frames=frames, width=width, height=height, seed=seed, fps=10.0, crowd=crowd))
    truth = scene.annotations()
    labels = scene.group_labels()
    out = []
    for index, image in iter_frame_images(scene):
        k = index - 1
        key = k % interval == 0
        groups = _true_groups(truth[index], labels[index]) if crowd > 0 and key else None
        out.append(BenchFrame(image.copy(), k / 10.0, truth[index] if key else None, truth[index], groups))
    return out


def _true_groups(frame: Frame, labels: dict[int, int], min_visibility: float = 0.25) -> tuple[Group, ...]:
    """The scene's groups on a frame (union box of the members at least ``min_visibility`` visible): a crowd
    is tracked as its true groups, since the clustering joins a dense crowd into a few large groups."""
    members: dict[int, list[Pedestrian]] = {}
    for p in frame.pedestrians:
        if p.visibility >= min_visibility and p.id in labels:
            members.setdefault(labels[p.id], []).append(p)
    return tuple(Group(gid, Box.union([p.box for p in peds]), tuple(p.id for p in peds))
                 for gid, peds in sorted(members.items()))


def mot_scene(seq_dir: Path, frames: int, width: int, interval: int) -> list[BenchFrame]:
    """The first ``frames`` consecutive images present of a MOT17 sequence, resized, gt boxes on every frame."""
    from zone_group_ros.datasets.mot import open_mot_sequence
    from zone_group_ros.errors import DatasetError
    from zone_group_ros.sensors.images import read_bgr

    seq = open_mot_sequence(seq_dir)
    out = []
    for k, n in enumerate(seq.frame_numbers[:frames]):
        if n not in seq.images:
            break
        image = read_bgr(seq.images[n])
        if image is None:
            raise DatasetError(f'{seq.images[n]}: cannot read image')
        small, factor = _resize(image, width)
        gt = _resize_frame(seq.boxes.get(n, Frame(n, [], seq.width, seq.height)), factor, small.shape[1],
                           small.shape[0])
        out.append(BenchFrame(small, seq.stamp(n), gt if k % interval == 0 else None, gt))
    return out


# Trackers measured here but not offered to the nodes (docs/tracker.md says why): OpenCV's own MOSSE and
# MedianFlow (cv2.legacy, opencv-contrib) and CSRT with cheaper settings than OpenCV's defaults.
class _LegacyTracker:
    def __init__(self, create: Any) -> None:
        self._tracker = create()

    def init(self, image: NDArray[np.uint8], box: Box) -> None:
        self._tracker.init(image, (float(box.x), float(box.y), max(2.0, float(box.w)), max(2.0, float(box.h))))

    def update(self, image: NDArray[np.uint8]) -> Box | None:
        ok, rect = self._tracker.update(image)
        if not ok:
            return None
        return Box(*(float(v) for v in rect))


class _CheapCSRT:
    """CSRT with fewer ADMM iterations and scales, no segmentation, and a 0.5 x (at least 48 px) template."""

    def __init__(self, scale: float) -> None:
        import cv2

        params = cv2.TrackerCSRT.Params()
        params.template_size = max(48, int(round(params.template_size * scale * 0.5)))
        params.admm_iterations = 2
        params.number_of_scales = 9
        params.use_segmentation = False
        self._tracker = cv2.TrackerCSRT.create(params)

    def init(self, image: NDArray[np.uint8], box: Box) -> None:
        self._tracker.init(image, (int(round(box.x)), int(round(box.y)), max(2, int(round(box.w))),
                                   max(2, int(round(box.h)))))

    def update(self, image: NDArray[np.uint8]) -> Box | None:
        ok, rect = self._tracker.update(image)
        return Box(*(float(v) for v in rect)) if ok else None


def _variant_factory(name: str) -> Any:
    import cv2

    if name == 'mosse':
        return lambda _backend, _scale: _LegacyTracker(cv2.legacy.TrackerMOSSE.create)
    if name == 'medianflow':
        return lambda _backend, _scale: _LegacyTracker(cv2.legacy.TrackerMedianFlow.create)
    if name == 'csrt-cheap':
        return lambda _backend, scale: _CheapCSRT(scale)
    return None


BENCH_VARIANTS: tuple[str, ...] = ('mosse', 'medianflow', 'csrt-cheap')


def _box_quality(out: Any, truth: Frame | None, key_members: dict[int, tuple[int, ...]],
                 ious: list[float]) -> int:
    """Append the IoU of every keyframe group with its true box on this tracked frame (0 when lost).

    The true box of a group is the union of the true boxes of its keyframe members in this frame; returns
    how many groups were lost (scored 0).
    """
    if truth is None:
        return 0
    true_boxes = {p.id: p.box for p in truth.pedestrians}
    tracked = {tg.group.id: tg.group.box for tg in out.groups}
    lost = 0
    for gid, members in key_members.items():
        boxes = [true_boxes[m] for m in members if m in true_boxes]
        if not boxes:
            continue
        if gid in tracked:
            ious.append(tracked[gid].iou(Box.union(boxes)))
        else:
            ious.append(0.0)
            lost += 1
    return lost


def time_tracking(segments: list[list[BenchFrame]], backend: str, scale: float, individuals: bool, interval: int,
                  threads: int = 1, scene_name: str = '') -> BenchResult:
    """Run a fresh GroupTracker over every segment, keyframe groups given at once; time every call.

    ``backend`` is one of the node's (``TRACKER_BACKENDS``) or of ``BENCH_VARIANTS``. The box quality is the
    mean IoU, over every tracked frame with known truth and every group of the latest keyframe, of the
    tracked box with the group's true box (a lost group scores 0).
    """
    from zone_group_ros.grouping.groups import GroupingParams, group_frame
    from zone_group_ros.tracking.group_tracker import GroupTracker, TrackingConfig

    params = GroupingParams(method='z-dbscan', min_visibility=0.25)
    factory = _variant_factory(backend)
    config = TrackingConfig(backend='csrt' if factory is not None else backend, scale=scale, threads=threads,
                            keyframe_interval=interval, buffer_size=max(2, interval),
                            track_individuals=individuals,
                            # every group updated on every frame: the cost per group is what is measured; the node's
                            # per-frame cap (40 by default) is a policy on top of it and would hide it in a crowd
                            max_groups_per_frame=0)
    frame_ms: list[float] = []
    frame_cpu_ms: list[float] = []
    frame_updates: list[int] = []
    key_ms: list[float] = []
    ious: list[float] = []
    lost = 0
    n_frames = 0
    for scene in segments:
        n_frames += len(scene)
        key_members: dict[int, tuple[int, ...]] = {}
        with GroupTracker(config, factory) as tracker:
            for k, bf in enumerate(scene):
                before = tracker.stats.tracker_updates
                t0, c0 = time.perf_counter(), time.process_time()
                outs = tracker.on_frame(bf.stamp, bf.image, tag=k)
                if bf.pedestrians is not None:
                    result = group_frame(bf.pedestrians, params)
                    t1 = time.perf_counter()  # the clustering is not tracking time
                    groups = list(bf.groups) if bf.groups is not None else result.groups
                    outs += tracker.on_keyframe_groups(bf.stamp, groups, 'z-dbscan',
                                                       pedestrians=bf.pedestrians.pedestrians
                                                       if bf.groups is not None else result.pedestrians)
                    key_ms.append(1e3 * (time.perf_counter() - t1))
                else:
                    frame_ms.append(1e3 * (time.perf_counter() - t0))
                    frame_cpu_ms.append(1e3 * (time.process_time() - c0))
                    frame_updates.append(tracker.stats.tracker_updates - before)
                for out in outs:
                    if out.keyframe:
                        key_members = {tg.group.id: tg.group.member_ids for tg in out.groups}
                    else:
                        lost += _box_quality(out, scene[out.tag].truth, key_members, ious)
    per_frame = float(np.mean(frame_ms)) if frame_ms else 0.0
    tracks = float(np.mean(frame_updates)) if frame_updates else 0.0
    return BenchResult(scene=scene_name, backend=backend, scale=scale,
                       mode='individuals' if individuals else 'groups', frames=n_frames,
                       tracked_frames=len(frame_ms), tracks_per_frame=tracks, ms_per_frame=per_frame,
                       cpu_ms_per_frame=float(np.mean(frame_cpu_ms)) if frame_cpu_ms else 0.0,
                       ms_per_update=per_frame / tracks if tracks else 0.0,
                       ms_keyframe=float(np.mean(key_ms)) if key_ms else 0.0,
                       total_ms=float(sum(frame_ms) + sum(key_ms)),
                       iou=float(np.mean(ious)) if ious else float('nan'),
                       lost=lost / len(ious) if ious else float('nan'))


def bench_tracking(scenes: dict[str, list[list[BenchFrame]]], backends: tuple[str, ...] = ('csrt', 'kcf'),
                   scales: tuple[float, ...] = (1.0, 0.5), interval: int = 10, threads: int = 1,
                   modes: tuple[str, ...] = ('groups', 'individuals')) -> list[BenchResult]:
    """Every scene x backend x scale x mode (``groups``, ``individuals``), in that order."""
    results = []
    for name, scene in scenes.items():
        for backend in backends:
            for scale in scales:
                for mode in modes:
                    results.append(time_tracking(scene, backend, scale, mode == 'individuals', interval, threads,
                                                 name))
    return results


def _pairs(results: list[BenchResult]) -> Iterator[tuple[BenchResult, BenchResult]]:
    for g in results:
        if g.mode == 'groups':
            for i in results:
                if (i.mode == 'individuals' and i.scene == g.scene and i.backend == g.backend
                        and i.scale == g.scale):
                    yield g, i


def format_table(results: list[BenchResult]) -> str:
    """The results as a plain-text table, then groups / individuals ratios (when both modes ran)."""
    lines = [f"{'scene':<14} {'tracker':<10} {'scale':>5} {'mode':<11} {'tracks':>6} {'ms/frame':>9} "
             f"{'ms/update':>9} {'cpu/frame':>9} {'ms/keyfr':>8} {'total ms':>9} {'fps':>6} {'IoU':>5} "
             f"{'lost':>5}"]
    for r in results:
        fps = 1e3 / r.ms_per_frame if r.ms_per_frame > 0 else float('inf')
        lines.append(f'{r.scene:<14} {r.backend:<10} {r.scale:>5.2f} {r.mode:<11} {r.tracks_per_frame:>6.1f} '
                     f'{r.ms_per_frame:>9.2f} {r.ms_per_update:>9.2f} {r.cpu_ms_per_frame:>9.2f} '
                     f'{r.ms_keyframe:>8.2f} {r.total_ms:>9.1f} {fps:>6.1f} {r.iou:>5.3f} {100 * r.lost:>4.1f}%')
    pairs = list(_pairs(results))
    if pairs:
        lines.append('')
        lines.append('groups / individuals (wall time per tracked frame, CPU time per tracked frame, wall total '
                     'incl. keyframe starts; "less" = time saved by tracking groups):')
    for g, i in pairs:
        ratios = [a / b if b else float('nan') for a, b in ((g.ms_per_frame, i.ms_per_frame),
                                                               (g.cpu_ms_per_frame, i.cpu_ms_per_frame),
                                                               (g.total_ms, i.total_ms))]
        text = ', '.join(f'{name} {r:.3f} ({100 * (1 - r):.1f}% less)'
                         for name, r in zip(('per frame', 'cpu', 'total'), ratios, strict=True))
        lines.append(f'  {g.scene:<14} {g.backend:<10} scale {g.scale:.2f}: {text}')
    return '\n'.join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``zone-group bench tracking``."""
    parser.add_argument('--frames', type=int, default=30, help='frames per scene (default 30)')
    parser.add_argument('--interval', type=int, default=10, help='keyframe interval (default 10, the paper\'s)')
    parser.add_argument('--widths', default='960', help='comma-separated frame widths: every scene is run at each '
                        '(synthetic rendered at width x 9/16, MOT17 resized down, never up; default 960)')
    parser.add_argument('--threads', type=int, default=1, help='tracker threads (default 1)')
    parser.add_argument('--mot', type=Path, default=DEFAULT_MOT, help='MOT17 folder of sequences, or one sequence (default ../shared/data/mot17)')
    parser.add_argument('--no-synthetic', action='store_true', help='skip the synthetic scene')
    parser.add_argument('--crowd', type=int, nargs='*', default=[], metavar='PEOPLE',
                        help='also the synthetic crowd scene of about PEOPLE people at every width (e.g. '
                        '--crowd 40 200: groups vs cost; 200 people hold about 90 groups)')
    parser.add_argument('--no-mot', action='store_true', help='skip the MOT17 scene')
    parser.add_argument('--backends', default='csrt,kcf,flow,flow-box',
                        help='comma-separated node trackers (csrt, kcf, flow: all groups in one pass, flow-box: '
                        'the same median flow per group) and bench-only variants '
                        f'({", ".join(BENCH_VARIANTS)}); default csrt,kcf,flow,flow-box')
    parser.add_argument('--scales', default='1.0,0.5', help='comma-separated (default 1.0,0.5)')
    parser.add_argument('--modes', default='groups,individuals',
                        help='comma-separated: groups, individuals (default both: the paper\'s comparison)')


def _split(text: str, what: str, cast: Any, allowed: tuple[Any, ...] | None = None) -> tuple[Any, ...]:
    from zone_group_ros.errors import ConfigError

    try:
        values = tuple(cast(v.strip()) for v in str(text).split(',') if v.strip())
    except ValueError:
        raise ConfigError(f'--{what}: cannot read {text!r}') from None
    if not values:
        raise ConfigError(f'--{what}: nothing given')
    bad = [v for v in values if allowed is not None and v not in allowed]
    if bad:
        raise ConfigError(f'--{what}: unknown {bad[0]!r} (choose from {", ".join(map(str, allowed or ()))})')
    return values


def run(args: Any) -> int:
    """Build the scenes, time every configuration, print the table."""
    import math

    from zone_group_ros.errors import ConfigError
    from zone_group_ros.tracking.visual import TRACKER_BACKENDS

    widths = _split(args.widths, 'widths', int)
    if args.frames < 2 or args.interval < 1 or min(widths) < 64 or any(n < 1 for n in args.crowd):
        raise ConfigError('need --frames >= 2, --interval >= 1, --widths >= 64 and --crowd >= 1')
    backends = _split(args.backends, 'backends', str, TRACKER_BACKENDS + BENCH_VARIANTS)
    scales = _split(args.scales, 'scales', float)
    if not all(math.isfinite(s) and 0.0 < s <= 1.0 for s in scales):
        raise ConfigError(f'--scales must be in (0, 1], got {args.scales}')
    modes = _split(args.modes, 'modes', str, ('groups', 'individuals'))
    seqs: list[Path] = []
    if not args.no_mot:
        mot = Path(args.mot).resolve()
        seqs = sorted(p for p in mot.glob('MOT17-*') if (p / 'img1').is_dir()) if mot.is_dir() else []
        if (mot / 'img1').is_dir():
            seqs = [mot]
        if not seqs:
            print(f'skipping MOT17: no sequence under {mot} (the shared data folder is only on the project machines)')
    scenes: dict[str, list[list[BenchFrame]]] = {}
    for width in widths:
        if not args.no_synthetic:
            scenes[f'synthetic-{width}'] = [synthetic_scene(args.frames, width, args.interval)]
        for people in args.crowd:
            scenes[f'crowd{people}-{width}'] = [synthetic_scene(args.frames, width, args.interval, crowd=people)]
        if seqs:
            scenes[f'MOT17-{width}'] = [mot_scene(p, args.frames, width, args.interval) for p in seqs]
    if not scenes:
        print('no scene to run')
        return 1
    for name, segments in scenes.items():
        sizes = sorted({f'{seg[0].image.shape[1]}x{seg[0].image.shape[0]}' for seg in segments})
        print(f'{name}: {len(segments)} segment(s), {sum(len(seg) for seg in segments)} frames '
              f'({", ".join(sizes)}), keyframe every {args.interval}')
    results = bench_tracking(scenes, backends, scales, args.interval, args.threads, modes)
    print(format_table(results))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the bench without the ``zone-group`` dispatcher."""
    parser = argparse.ArgumentParser(prog='zone-group bench tracking', description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    raise SystemExit(main())
