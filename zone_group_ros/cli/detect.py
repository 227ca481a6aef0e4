"""``zone-group detect``: run a detector backend on MOT17 sequences or image files; time it, score it.

For a MOT sequence folder (``seqinfo.ini``, ``img1/``, ``gt/gt.txt``) it prints, per sequence and in total, the
detection time per frame and recall / precision at IoU 0.5 against the ground truth (pedestrians with the consider
flag; detections on static people, people on vehicles, distractors and reflections ignored). For image files it
prints the time and the detections. ``--size`` resizes the frames first, e.g. to time 960x540 and 1920x1080::

    zone-group detect --backend ssdlite --size 960x540 --step 30 ../shared/data/mot17/MOT17-09-FRCNN
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from zone_group_ros.errors import ConfigError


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
    parser.add_argument('--backend', default='ssdlite', help='ssdlite (default), hog or fasterrcnn')
    parser.add_argument('--score-threshold', type=float, default=None, help="default: the backend's")
    parser.add_argument('--tiling', action='store_true', help='ssdlite: frame + 2x2 overlapping tiles, NMS-merged')
    parser.add_argument('--hog-scale', type=float, default=1.05, help='hog: pyramid step (default 1.05)')
    parser.add_argument('--weights-path', default='', help="fasterrcnn: state-dict file ('' torchvision download, "
                        "'none' untrained)")
    parser.add_argument('--device', default='cpu', help='fasterrcnn: cpu or cuda')
    parser.add_argument('--size', type=_size, default=None, help='resize frames to WxH first (default: as stored)')
    parser.add_argument('--step', type=int, default=1, help='every Nth frame of a sequence (default 1)')
    parser.add_argument('--max-frames', type=int, default=0, help='at most N frames per sequence (0: all)')
    parser.add_argument('--warmup', type=int, default=1, help='untimed runs on the first frame (default 1)')


def _params(args: argparse.Namespace) -> dict[str, Any]:
    params: dict[str, Any] = {'score_threshold': args.score_threshold}
    if args.backend == 'ssdlite':
        params['tiling'] = bool(args.tiling)
    elif args.backend == 'hog':
        params['scale'] = float(args.hog_scale)
    elif args.backend == 'fasterrcnn':
        params.update(weights_path=args.weights_path, device=args.device)
    return params


def _label(args: argparse.Namespace) -> str:
    if args.backend == 'ssdlite' and args.tiling:
        return 'ssdlite+tiles'
    if args.backend == 'hog':
        return f'hog@{args.hog_scale:g}'
    return str(args.backend)


def run(args: argparse.Namespace) -> int:
    """Run ``zone-group detect``; returns the exit code."""
    import cv2

    from zone_group_ros.datasets.readers import open_mot_sequence
    from zone_group_ros.detection.evaluation import (
        DetectionCounts,
        evaluate_detector,
        mot_truth_and_ignore,
    )
    from zone_group_ros.detection.factory import make_detector
    from zone_group_ros.errors import DatasetError

    if args.step < 1 or args.max_frames < 0 or args.warmup < 0:
        raise ConfigError('--step must be >= 1, --max-frames and --warmup >= 0')
    detector = make_detector(args.backend, **_params(args))
    total = DetectionCounts()
    times: list[float] = []
    for path in args.inputs:
        if path.is_dir():
            seq = open_mot_sequence(path)
            numbers = sorted(seq.images)[::args.step]
            if args.max_frames:
                numbers = numbers[:args.max_frames]
            scale = args.size[0] / seq.width if args.size else 1.0

            def samples(seq: Any = seq, numbers: list[int] = numbers) -> Any:
                for n in numbers:
                    image = cv2.imread(str(seq.images[n]))
                    if image is None:
                        raise DatasetError(f'{seq.images[n]}: cannot read image')
                    frame = seq.boxes.get(n)
                    truth, ignore = mot_truth_and_ignore(frame.pedestrians if frame else [])
                    yield image, truth, ignore

            if args.warmup:
                first = next(samples())
                for _ in range(args.warmup):
                    detector.detect(cv2.resize(first[0], None, fx=scale, fy=scale) if scale != 1.0 else first[0])
            result = evaluate_detector(detector, samples(), scale=scale)
            total = total + result.counts
            times.extend(result.milliseconds)
            size = f'{round(seq.width * scale)}x{round(seq.height * scale)}'
            print(f'{seq.name:16s} {_label(args)} {size:>9s}  frames '
                  f'{result.frames:4d}  ms/frame mean {result.mean_ms:7.1f} median {result.median_ms:7.1f}  '
                  f'dets/frame {result.detections / max(result.frames, 1):5.1f}  recall {result.counts.recall:.3f}  '
                  f'precision {result.counts.precision:.3f}', flush=True)
        else:
            image = cv2.imread(str(path))
            if image is None:
                raise DatasetError(f'{path}: cannot read image')
            if args.size:
                image = cv2.resize(image, args.size, interpolation=cv2.INTER_AREA)
            for _ in range(args.warmup):
                detector.detect(image)
            result = evaluate_detector(detector, [(image, [], [])])
            times.extend(result.milliseconds)
            print(f'{path}: {image.shape[1]}x{image.shape[0]} {result.mean_ms:.1f} ms, '
                  f'{result.detections} detections', flush=True)
    if len(args.inputs) > 1 or total.tp + total.fp + total.fn:
        import numpy as np

        print(f'total: frames {len(times)}  ms/frame mean {float(np.mean(times)):.1f} median '
              f'{float(np.median(times)):.1f}  tp {total.tp} fp {total.fp} fn {total.fn} ignored {total.ignored}  '
              f'recall {total.recall:.3f}  precision {total.precision:.3f}')
    return 0
