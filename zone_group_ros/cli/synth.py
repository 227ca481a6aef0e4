"""``zone-group synth``: generate the synthetic street sequence (MOT17 layout plus ``groups.csv``).

Default size and length (1280x720, 10 fps, 150 frames = 15 s): people up to about 16 m away are over the
~100 px that OpenCV's HOG people detector needs, and HOG (~0.4-1 s a 720p frame here) plus grouping and
CSRT tracking between keyframes still finish a demo on this 2-core CPU in well under 5 minutes.
"""

from __future__ import annotations

import argparse
import re
import time
from pathlib import Path

from zone_group_ros.errors import ConfigError


def _size(text: str) -> tuple[int, int]:
    match = re.fullmatch(r'(\d+)[xX](\d+)', text.strip())
    if match is None:
        raise argparse.ArgumentTypeError(f'size must look like 1280x720, got {text!r}')
    return int(match.group(1)), int(match.group(2))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``zone-group synth``."""
    parser.add_argument('--out', type=Path, required=True, help='sequence folder to create (must be empty or new)')
    parser.add_argument('--frames', type=int, default=150, help='number of frames (default: 150)')
    parser.add_argument('--seed', type=int, default=0, help='random seed; a seed gives identical output (default: 0)')
    parser.add_argument('--size', type=_size, default=(1280, 720), metavar='WxH',
                        help='image size (default: 1280x720)')
    parser.add_argument('--fps', type=float, default=10.0, help='frame rate written to seqinfo.ini (default: 10)')
    parser.add_argument('--groups', type=int, default=9,
                        help='walking groups kept in the scene at once, alone walkers included (default: 9)')
    parser.add_argument('--crowd', type=int, default=0, metavar='PEOPLE',
                        help='a crowd scene instead: about PEOPLE people in view (e.g. 200 or 1000, 50+ groups; '
                             'use --size 1920x1080), walking anywhere on the street; --groups is then ignored '
                             '(default: 0, the street scene)')
    parser.add_argument('--quality', type=int, default=90, help='JPEG quality 1-100 (default: 90)')
    parser.add_argument('--noise', type=float, default=3.0, help='sensor noise sigma in grey levels (default: 3)')
    parser.add_argument('--name', default='SYNTH-01', help='sequence name in seqinfo.ini (default: SYNTH-01)')
    parser.add_argument('--hog-check', type=int, default=0, metavar='K',
                        help='afterwards run OpenCV HOG on K evenly spaced frames and print its recall at IoU 0.5 '
                             'on people at least 100 px tall (default: 0, no check)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')


def run(args: argparse.Namespace) -> int:
    """Generate the sequence; print what was written, the time taken and, if asked, HOG's recall."""
    from tqdm import tqdm

    from zone_group_ros.datasets.mot import read_mot_boxes
    from zone_group_ros.datasets.synth import (
        generate_sequence,
        hog_people,
        recall_at_iou,
    )
    from zone_group_ros.datasets.synth_scene import SynthConfig
    from zone_group_ros.errors import DatasetError
    from zone_group_ros.sensors.images import read_bgr

    if args.hog_check < 0:
        raise ConfigError(f'--hog-check must be >= 0, got {args.hog_check}')
    width, height = args.size
    config = SynthConfig(frames=args.frames, width=width, height=height, fps=args.fps, seed=args.seed,
                         groups=args.groups, crowd=args.crowd, jpeg_quality=args.quality, noise_sigma=args.noise, name=args.name)
    start = time.perf_counter()
    with tqdm(total=config.frames, unit='frame', desc='synth', disable=args.no_progress) as bar:
        result = generate_sequence(args.out, config, progress=bar.update)
    seconds = time.perf_counter() - start
    print(f'wrote {result.out_dir}: {result.frames} frames {width}x{height}, {result.pedestrians} pedestrians, '
          f'{result.groups} groups, {result.boxes} boxes in {seconds:.1f} s '
          f'({result.frames / seconds:.1f} frames/s)')
    if args.hog_check:
        gt = read_mot_boxes(args.out / 'gt' / 'gt.txt', width, height)
        k = min(args.hog_check, config.frames)
        picks = sorted({1 + round(i * (config.frames - 1) / max(k - 1, 1)) for i in range(k)})
        totals = {0.0: [0, 0], 0.9: [0, 0]}
        for n in picks:
            image = read_bgr(args.out / 'img1' / f'{n:06d}.jpg')
            if image is None:
                raise DatasetError(f"{args.out / 'img1' / f'{n:06d}.jpg'}: cannot read image")
            dets = hog_people(image)
            truth = gt[n].pedestrians if n in gt else []
            for min_vis, tot in totals.items():
                r = recall_at_iou(dets, truth, min_height=100.0, min_visibility=min_vis)
                tot[0] += r.considered
                tot[1] += r.found
        for min_vis, (considered, found) in totals.items():
            recall = found / considered if considered else 0.0
            print(f'HOG recall at IoU 0.5, people >= 100 px tall, visibility >= {min_vis:g}: '
                  f'{found}/{considered} = {recall:.2f} over frames {picks}')
    return 0
