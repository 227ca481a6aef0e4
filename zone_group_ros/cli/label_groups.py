"""``zone-group label-groups``: propose ``frame,id,group`` labels from ground-truth trajectories.

    zone-group label-groups --format mot --boxes ../shared/data/mot17/MOT17-02-FRCNN/gt/gt.txt --out mot17-02.csv
    zone-group label-groups --format kitti --boxes ../shared/data/kitti-tracking/training/label_02/0013.txt \\
        --out kitti-0013.csv
    zone-group label-groups --format mot --boxes out/ethucy/zara01/gt/gt.txt --out /tmp/z.csv \\
        --truth out/ethucy/zara01/groups.csv        # score against human labels (mean per-frame ARI)

The result approximates human annotation (see :mod:`zone_group_ros.datasets.label_groups`; the file is read and
filtered by :func:`zone_group_ros.evaluation.labels.propose_file_labels`); correct the CSV by
hand where needed. Only pedestrians are labelled (MOT class 1 with the consider flag set, KITTI
``Pedestrian``); the far-away filter is not applied, so labels cover every pedestrian.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def _image_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split('x'))
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected WIDTHxHEIGHT, e.g. 1920x1080, got {text!r}') from None
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f'image size must be positive, got {text!r}')
    return w, h


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``label-groups`` options."""
    from zone_group_ros.datasets.label_groups import DEFAULT_PARAMS, ProposerParams

    parser.add_argument('--format', choices=('mot', 'kitti'), required=True, help='format of --boxes')
    parser.add_argument('--boxes', type=Path, required=True,
                        help='ground-truth trajectories: MOT gt.txt or KITTI label_02/<seq>.txt')
    parser.add_argument('--out', type=Path, required=True, help='output CSV (frame,id,group)')
    parser.add_argument('--image-size', type=_image_size, default=None, metavar='WxH',
                        help='image size (only recorded; MOT reads seqinfo.ini when present)')
    parser.add_argument('--frame-rate', type=float, default=0.0,
                        help='frames per second (default: MOT seqinfo.ini next to gt/, else 30; KITTI 10)')
    parser.add_argument('--classes', default='',
                        help='comma-separated class names to label (default: the filter\'s pedestrian classes)')
    parser.add_argument('--truth', type=Path, default=None,
                        help='human frame,id,group labels: print the mean per-frame ARI of the proposal')
    doc = {
        'max_distance': 'largest foot-point distance, in mean box heights',
        'min_height_ratio': 'smallest height ratio of a pair (similar depth)',
        'max_speed_diff': 'largest velocity difference, box heights per second',
        'velocity_window_s': 'velocity central-difference span, seconds',
        'window_s': 'sliding window for sustained proximity, seconds (0: whole co-visible time)',
        'min_close_fraction': 'fraction of co-visible frames in the window that must be close',
        'min_overlap_s': 'shortest co-visible time in the window, seconds',
        'min_link_fraction': 'split groups of 3+ unless this fraction of cross pairs is linked (0: no split)',
    }
    for name in ProposerParams.__dataclass_fields__:
        parser.add_argument(f'--{name.replace("_", "-")}', type=float, default=getattr(DEFAULT_PARAMS, name),
                            help=f'{doc[name]} (default %(default)s)')


def run(args: argparse.Namespace) -> int:
    """Read the boxes, propose labels, write the CSV and print group-size statistics."""
    import dataclasses
    from collections import Counter

    from zone_group_ros.datasets import groups_csv, label_groups
    from zone_group_ros.evaluation.labels import propose_file_labels

    classes = tuple(c.strip() for c in args.classes.split(',') if c.strip())
    params = label_groups.ProposerParams(**{name: getattr(args, name)
                                            for name in label_groups.ProposerParams.__dataclass_fields__})
    proposed = propose_file_labels(args.format, args.boxes, args.image_size, args.frame_rate, classes, params)
    labels, frame_rate = proposed.labels, proposed.frame_rate
    groups_csv.write_group_labels(args.out, labels)

    sizes = label_groups.group_size_counts(labels)
    people = sum(len(f) for f in labels.values())
    in_groups = sum(size * n for size, n in sizes.items() if size > 1)
    n_groups = sum(n for size, n in sizes.items() if size > 1)
    distinct = len({g for f in labels.values() for g, n in Counter(f.values()).items() if n > 1})
    print(f'{args.boxes}: {len(labels)} frames, {people} pedestrian boxes, {frame_rate:g} fps, '
          f'params {dataclasses.asdict(params)}')
    print(f'groups (size >= 2): {n_groups} group instances over all frames, {distinct} distinct group ids, '
          f'{in_groups / people:.1%} of pedestrian boxes in a group' if people else 'no pedestrians')
    print('group-instance counts by size: ' + ', '.join(f'{s}: {n}' for s, n in sizes.items()))
    if args.truth is not None:
        truth = groups_csv.read_group_labels(args.truth)
        ari, scored = label_groups.mean_ari(labels, truth)
        print(f'mean per-frame ARI against {args.truth}: {ari:.3f} over {scored} frames')
    print(f'wrote {args.out}')
    return 0
