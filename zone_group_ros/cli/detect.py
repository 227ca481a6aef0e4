"""``zone-group detect``: run a detector backend on MOT17 sequences or image files; time it, score it.

For a MOT sequence folder (``seqinfo.ini``, ``img1/``, ``gt/gt.txt``) it prints, per sequence and in total, the
detection time per frame and recall / precision at IoU 0.5 against the ground truth (pedestrians with the consider
flag; detections on static people, people on vehicles, distractors and reflections ignored). For image files it
prints the time and the detections. ``--size`` resizes the frames first, e.g. to time 960x540 and 1920x1080::

    zone-group detect --backend ssdlite --size 960x540 --step 30 ../shared/data/mot17/MOT17-09-FRCNN
    zone-group detect --backend onnx --weights-path yolo11n.onnx --out dets.txt MOT17-09-FRCNN

``--out`` writes what was detected in MOTChallenge det format, ``frame,-1,x,y,w,h,score,-1,-1,-1`` (boxes in the
stored image's pixels, whatever ``--size``), so that any backend's boxes can be inspected and scored offline (and
replayed: ``zone-group convert mot17 --detections``). Frames are the sequence's frame numbers; image files are
numbered by their name when every name is a number (``000001.jpg``), else 1, 2, ... in the order given. With
several sequences ``--out`` is a folder that gets one ``<sequence>.txt`` each (MOTChallenge's result layout).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from zone_group_ros.detection.base import DEFAULT_BACKEND
from zone_group_ros.errors import ConfigError
from zone_group_ros.types import Box, Pedestrian


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split('x'))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 960x540, got '{text}'") from None
    if w < 1 or h < 1:
        raise argparse.ArgumentTypeError(f"size must be positive, got '{text}'")
    return w, h


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``zone-group detect``."""
    parser.add_argument('inputs', nargs='+', type=Path, help='MOT sequence folders or image files')
    parser.add_argument('--backend', default=DEFAULT_BACKEND,
                        help=f'{DEFAULT_BACKEND} (default), ssdlite, hog, fasterrcnn or onnx')
    parser.add_argument('--score-threshold', type=float, default=None, help="default: the backend's")
    parser.add_argument('--tiling', action='store_true', help='ssdlite: frame + 2x2 overlapping tiles, NMS-merged')
    parser.add_argument('--hog-scale', type=float, default=1.05, help='hog, zone_hog: pyramid step (default 1.05)')
    parser.add_argument('--far-line', type=float, default=0.5,
                        help="zone_hog: the far filter's line, a fraction of the height (default 0.5); the totals "
                        "also count the pedestrians whose feet are below it ('kept')")
    parser.add_argument('--weights-path', default='', help="fasterrcnn: state-dict file ('' torchvision download, "
                        "'none' untrained); onnx: the exported .onnx model")
    parser.add_argument('--device', default='cpu', help='fasterrcnn: cpu or cuda; onnx: cpu, cuda or tensorrt')
    parser.add_argument('--layout', default='auto', help='onnx: auto (default), yolov8 or end2end')
    parser.add_argument('--input-size', type=int, default=0,
                        help="onnx: input side of a dynamic-size model (default 0: the model's, or 640)")
    parser.add_argument('--class-names', default='', metavar='A,B,...',
                        help="onnx: the model's class names by id (default: its metadata, else COCO's)")
    parser.add_argument('--classes', default='person', metavar='A,B,...',
                        help="class names kept (default person; '*': every class)")
    parser.add_argument('--out', type=Path, metavar='DETS.txt',
                        help='write the detections in MOT det format (a folder for several sequences)')
    parser.add_argument('--size', type=_size, default=None, help='resize frames to WxH first (default: as stored)')
    parser.add_argument('--step', type=int, default=1, help='every Nth frame of a sequence (default 1)')
    parser.add_argument('--max-frames', type=int, default=0, help='at most N frames per sequence (0: all)')
    parser.add_argument('--warmup', type=int, default=1, help='untimed runs on the first frame (default 1)')


def _params(args: argparse.Namespace) -> dict[str, Any]:
    classes = tuple(c.strip() for c in args.classes.split(',') if c.strip())
    params: dict[str, Any] = {'score_threshold': args.score_threshold,
                              'classes': () if classes == ('*',) else classes}
    if args.backend == 'ssdlite':
        params['tiling'] = bool(args.tiling)
    elif args.backend == 'hog':
        params['scale'] = float(args.hog_scale)
    elif args.backend == 'zone_hog':
        params.update(scale=float(args.hog_scale), far_line=float(args.far_line))
    elif args.backend == 'fasterrcnn':
        params.update(weights_path=args.weights_path, device=args.device)
    elif args.backend == 'onnx':
        params.update(weights_path=args.weights_path, device=args.device, layout=args.layout,
                      input_size=args.input_size,
                      class_names=tuple(c.strip() for c in args.class_names.split(',') if c.strip()))
    return params


def mot_det_lines(frame: int, pedestrians: Sequence[Pedestrian]) -> list[str]:
    """One frame's detections as MOTChallenge det rows: ``frame,-1,x,y,w,h,score,-1,-1,-1``."""
    return [f'{frame},-1,{p.box.x:.2f},{p.box.y:.2f},{p.box.w:.2f},{p.box.h:.2f},{p.score:.6g},-1,-1,-1'
            for p in pedestrians]


def image_frame_numbers(paths: Sequence[Path]) -> list[int]:
    """Frame numbers of image files: their names when all are distinct numbers >= 1, else 1, 2, ..."""
    stems = [p.stem for p in paths]
    if all(s.isdigit() and int(s) >= 1 for s in stems) and len({int(s) for s in stems}) == len(stems):
        return [int(s) for s in stems]
    return list(range(1, len(paths) + 1))


def _out_files(args: argparse.Namespace) -> dict[str, Path]:
    """Where --out writes: {sequence name or '': file}; checked before any detection runs."""
    if args.out is None:
        return {}
    seqs = [p for p in args.inputs if p.is_dir()]
    if seqs and len(seqs) != len(args.inputs):
        raise ConfigError('--out takes sequences or image files, not both')
    if len(seqs) <= 1:
        if args.out.is_dir():
            raise ConfigError(f'--out {args.out} is a folder; give a file for one sequence or for image files')
        return {'': args.out}
    if args.out.exists() and not args.out.is_dir():
        raise ConfigError(f'--out {args.out} must be a folder with several sequences (one <sequence>.txt each)')
    args.out.mkdir(parents=True, exist_ok=True)
    return {'dir': args.out}


def _write(path: Path, lines: list[str]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(''.join(f'{line}\n' for line in lines))
    print(f'wrote {len(lines)} detections to {path}', flush=True)


def _label(args: argparse.Namespace) -> str:
    if args.backend == 'ssdlite' and args.tiling:
        return 'ssdlite+tiles'
    if args.backend == 'hog':
        return f'hog@{args.hog_scale:g}'
    return str(args.backend)


def run(args: argparse.Namespace) -> int:
    """Run ``zone-group detect``; returns the exit code."""
    import cv2
    import numpy as np

    from zone_group_ros.datasets.mot import open_mot_sequence
    from zone_group_ros.detection.factory import make_detector
    from zone_group_ros.errors import DatasetError
    from zone_group_ros.evaluation.detection import (
        DetectionCounts,
        evaluate_detector,
    )
    from zone_group_ros.sensors.images import read_bgr

    if args.step < 1 or args.max_frames < 0 or args.warmup < 0:
        raise ConfigError('--step must be >= 1, --max-frames and --warmup >= 0')
    out_files = _out_files(args)
    detector = make_detector(args.backend, **_params(args))
    total = total_kept = DetectionCounts()
    times: list[float] = []
    image_lines: list[str] = []
    image_numbers = dict(zip([p for p in args.inputs if not p.is_dir()],
                             image_frame_numbers([p for p in args.inputs if not p.is_dir()])))
    for path in args.inputs:
        if path.is_dir():
            seq = open_mot_sequence(path)
            numbers = sorted(seq.images)[::args.step]
            if args.max_frames:
                numbers = numbers[:args.max_frames]
            scale = args.size[0] / seq.width if args.size else 1.0
            result, kept = detect_sequence(detector, seq, numbers, scale, args.far_line, args.warmup)
            total = total + result.counts
            total_kept = total_kept + kept
            times.extend(result.milliseconds)
            size = f'{round(seq.width * scale)}x{round(seq.height * scale)}'
            print(f'{seq.name:16s} {_label(args)} {size:>9s}  frames '
                  f'{result.frames:4d}  ms/frame mean {result.mean_ms:7.1f} median {result.median_ms:7.1f}  '
                  f'dets/frame {result.detections / max(result.frames, 1):5.1f}  recall {result.counts.recall:.3f}  '
                  f'precision {result.counts.precision:.3f}  kept: recall {kept.recall:.3f} precision '
                  f'{kept.precision:.3f}', flush=True)
            if out_files:
                lines = [line for n, peds in zip(numbers, result.pedestrians) for line in mot_det_lines(n, peds)]
                _write(out_files['dir'] / f'{seq.name}.txt' if 'dir' in out_files else out_files[''], lines)
        else:
            original = read_bgr(path)
            if original is None:
                raise DatasetError(f'{path}: cannot read image')
            image = (cv2.resize(original, args.size, interpolation=cv2.INTER_AREA).astype(np.uint8, copy=False)
                     if args.size else original)
            for _ in range(args.warmup):
                detector.detect(image)
            result = evaluate_detector(detector, [(image, [], [])])
            times.extend(result.milliseconds)
            sx, sy = original.shape[1] / image.shape[1], original.shape[0] / image.shape[0]
            image_lines += mot_det_lines(image_numbers[path], [
                Pedestrian(p.id, Box(p.box.x * sx, p.box.y * sy, p.box.w * sx, p.box.h * sy), p.score, p.class_name)
                for p in result.pedestrians[0]])
            print(f'{path}: {image.shape[1]}x{image.shape[0]} {result.mean_ms:.1f} ms, '
                  f'{result.detections} detections', flush=True)
    if '' in out_files and image_numbers:
        _write(out_files[''], image_lines)
    if len(args.inputs) > 1 or total.tp + total.fp + total.fn:
        _print_total(times, total, total_kept, args.far_line)
    return 0


def detect_sequence(detector: Any, seq: Any, numbers: Sequence[int], scale: float = 1.0, far_line: float = 0.5,
                    warmup: int = 1) -> tuple[Any, Any]:
    """Run ``detector`` on the frames ``numbers`` of a MOT sequence (resized by ``scale``; ``warmup`` untimed runs on
    the first): its ``DetectionRun`` against the ground truth, and the counts over what the far filter keeps
    (feet below ``far_line`` x height)."""
    import cv2

    from zone_group_ros.errors import DatasetError
    from zone_group_ros.evaluation.detection import evaluate_detector, mot_truth_and_ignore
    from zone_group_ros.sensors.images import read_bgr

    def samples() -> Any:
        for n in numbers:
            image = read_bgr(seq.images[n])
            if image is None:
                raise DatasetError(f'{seq.images[n]}: cannot read image')
            frame = seq.boxes.get(n)
            truth, ignore = mot_truth_and_ignore(frame.pedestrians if frame else [])
            yield image, truth, ignore

    if warmup and numbers:
        first = next(samples())[0]
        for _ in range(warmup):
            detector.detect(cv2.resize(first, None, fx=scale, fy=scale) if scale != 1.0 else first)
    result = evaluate_detector(detector, samples(), scale=scale)
    return result, _kept_counts(seq, numbers, result.pedestrians, far_line)


def _print_total(times: list[float], total: Any, kept: Any, far_line: float) -> None:
    import numpy as np

    print(f'total: frames {len(times)}  ms/frame mean {float(np.mean(times)):.1f} median '
          f'{float(np.median(times)):.1f}  tp {total.tp} fp {total.fp} fn {total.fn} ignored {total.ignored}  '
          f'recall {total.recall:.3f}  precision {total.precision:.3f}  kept (feet below {far_line:g} x height): '
          f'tp {kept.tp} fp {kept.fp} fn {kept.fn}  recall {kept.recall:.3f}  precision {kept.precision:.3f}')


def _kept_counts(seq: Any, numbers: Sequence[int], found: Sequence[Sequence[Pedestrian]],
                 far_line: float) -> Any:
    """Recall / precision over what the far filter keeps: true pedestrians and detections whose foot line is at
    or below ``far_line`` x height (the grouping's ``horizon_ratio``)."""
    from zone_group_ros.evaluation.detection import DetectionCounts, match_detections, mot_truth_and_ignore

    line = far_line * seq.height
    counts = DetectionCounts()
    for n, peds in zip(numbers, found):
        frame = seq.boxes.get(n)
        truth, ignore = mot_truth_and_ignore(frame.pedestrians if frame else [])
        counts = counts + match_detections([p.box for p in peds if p.box.y + p.box.h >= line],
                                           [b for b in truth if b.y + b.h >= line], ignore)
    return counts
