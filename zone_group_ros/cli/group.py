"""``zone-group group`` and ``zone-group evaluate``: offline grouping of box files and scoring of group labels.

``group --method METHOD --boxes FILE --out LABELS.csv [--format mot|kitti] [--config YAML] [--image-size WxH]
[--no-filter] [--track-ids associate|given]`` groups every frame of a MOTChallenge or KITTI tracking box file and
writes ``frame,id,group`` rows for every pedestrian that survives filtering (``id`` = the input row's id). The
single-frame methods group each frame independently; ``temporal`` processes the frames in order, each frame's
groups depending only on the frames up to it (keyframe time = frame / frame rate, from ``seqinfo.ini``, KITTI
10 fps), its group ids persistent; ``--track-ids`` sets how it gets track ids (default: the config's
``track_ids``, itself ``associate`` by default: input ids ignored). The image size comes from a
``seqinfo.ini`` beside the file (or one folder up, as for ``<seq>/gt/gt.txt``) when present, else from
``--image-size``, else from the config's ``image_width`` / ``image_height``.

``evaluate --pred LABELS.csv --truth LABELS.csv`` prints the mean ARI, F1 at t = 2/3 and t = 1 and the number of
frames compared, over the pedestrians present in both files.

Both commands live in this module; :func:`add_arguments` and :func:`run` dispatch on the subcommand name, since
the ``zone-group`` dispatcher maps each name to one module.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from zone_group_ros.errors import ConfigError

GROUP = 'group'
EVALUATE = 'evaluate'
#: Methods offered by ``--method`` (kept in step with ``zone_group_ros.grouping.groups.BOX_METHODS``, imported lazily).
METHOD_CHOICES = ('kmeans', 'dbscan', 'grid', 'z-kmeans', 'z-dbscan', 'temporal')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``group`` or ``evaluate``, chosen by the subcommand name in ``parser.prog``."""
    if parser.prog.split()[-1] == EVALUATE:
        add_evaluate_arguments(parser)
    else:
        add_group_arguments(parser)


def add_group_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``zone-group group``."""
    parser.add_argument('--method', required=True, choices=METHOD_CHOICES, help='clustering method')
    parser.add_argument('--boxes', required=True, type=Path, metavar='FILE',
                        help='MOT gt.txt/det.txt or KITTI label_02/<seq>.txt')
    parser.add_argument('--out', required=True, type=Path, metavar='LABELS.csv', help='frame,id,group CSV to write')
    parser.add_argument('--format', choices=('mot', 'kitti'), default='mot', help='box file format (default: mot)')
    parser.add_argument('--config', type=Path, metavar='YAML',
                        help='ROS 2 parameter file; its /grouping_node section sets the grouping parameters')
    parser.add_argument('--image-size', metavar='WxH', help='image size when no seqinfo.ini lies beside the file')
    parser.add_argument('--no-filter', action='store_true',
                        help='group every box (no class, consider, visibility or far-away filtering)')
    parser.add_argument('--track-ids', choices=('associate', 'given'),
                        help='temporal: associate (track ids from the association, input ids ignored) or given '
                             '(the input ids are track ids); default: the config\'s track_ids (associate)')


def add_evaluate_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``zone-group evaluate``."""
    parser.add_argument('--pred', required=True, type=Path, metavar='LABELS.csv', help='predicted frame,id,group CSV')
    parser.add_argument('--truth', required=True, type=Path, metavar='LABELS.csv', help='true frame,id,group CSV')


def parse_image_size(text: str) -> tuple[int, int]:
    """Parse ``WxH`` (e.g. ``1242x375``) into positive integers.

    Raises
    ------
    ConfigError
        When the text is not two positive integers joined by ``x``.
    """
    parts = text.lower().split('x')
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        raise ConfigError(f"--image-size must look like 1920x1080, got '{text}'") from None
    if width <= 0 or height <= 0:
        raise ConfigError(f"--image-size must be positive, got '{text}'")
    return width, height


def find_seqinfo(boxes: Path) -> Path | None:
    """The ``seqinfo.ini`` beside a box file or one folder up (``<seq>/gt/gt.txt``), if any."""
    for folder in (boxes.parent, boxes.parent.parent):
        candidate = folder / 'seqinfo.ini'
        if candidate.is_file():
            return candidate
    return None


def run(args: argparse.Namespace) -> int:
    """Run ``group`` or ``evaluate``."""
    if getattr(args, 'command', GROUP) == EVALUATE:
        return run_evaluate(args)
    return run_group(args)


def run_group(args: argparse.Namespace) -> int:
    """Group every frame of a box file and write the labels CSV."""
    from dataclasses import replace

    from zone_group_ros.datasets.groups_csv import write_group_labels
    from zone_group_ros.datasets.kitti import KITTI_FRAME_RATE, read_kitti_boxes
    from zone_group_ros.datasets.mot import read_mot_boxes, read_seqinfo
    from zone_group_ros.grouping.groups import TEMPORAL, GroupingParams, group_frame
    from zone_group_ros.grouping.temporal import TemporalGrouper

    params = GroupingParams.from_yaml(args.config) if args.config else GroupingParams()
    if args.track_ids:
        params = replace(params, track_ids=args.track_ids)
    width, height = params.image_width, params.image_height
    frame_rate = KITTI_FRAME_RATE if args.format == 'kitti' else 0.0
    given = parse_image_size(args.image_size) if args.image_size else None
    seqinfo_path = find_seqinfo(args.boxes)
    if seqinfo_path is not None:
        info = read_seqinfo(seqinfo_path)
        width, height = info.width, info.height
        frame_rate = info.frame_rate
        if given is not None and given != (width, height):
            print(f'zone-group group: warning: {seqinfo_path} says {width}x{height}; --image-size '
                  f'{given[0]}x{given[1]} is ignored', file=sys.stderr)
    elif given is not None:
        width, height = given
    reader = read_kitti_boxes if args.format == 'kitti' else read_mot_boxes
    frames = reader(args.boxes, width, height)

    if args.method == TEMPORAL and not frame_rate > 0:
        frame_rate = 1.0
        print('zone-group group: warning: no frame rate known (no seqinfo.ini): temporal assumes 1 frame per second',
              file=sys.stderr)
    start = time.perf_counter()
    labels: dict[int, dict[int, int]] = {}
    groups = pedestrians = 0
    temporal = TemporalGrouper(params) if args.method == TEMPORAL else None
    for number in sorted(frames):
        frame = frames[number]
        if temporal is not None:
            try:
                result = temporal.update(frame, number / frame_rate, apply_filter=not args.no_filter).grouping
            except ValueError as exc:  # an id twice in a frame with --track-ids given
                raise ConfigError(f'frame {number}: {exc}') from None
        else:
            result = group_frame(frame, params, method=args.method, apply_filter=not args.no_filter)
        if result.pedestrians:
            labels[number] = result.label_map()
        groups += len(result.groups)
        pedestrians += len(result.pedestrians)
    elapsed = time.perf_counter() - start
    write_group_labels(args.out, labels)
    size = f'{width}x{height}' if width and height else 'unknown'
    print(f'{args.method}: {len(frames)} frames ({len(labels)} with pedestrians), {pedestrians} pedestrians in '
          f'{groups} groups, image {size}, {elapsed * 1e3:.1f} ms grouping -> {args.out}')
    return 0


def run_evaluate(args: argparse.Namespace) -> int:
    """Print the metrics of a predicted labels CSV against a true one."""
    from zone_group_ros.datasets.groups_csv import read_group_labels
    from zone_group_ros.evaluation.metrics import evaluate

    result = evaluate(read_group_labels(args.pred), read_group_labels(args.truth))
    if result.frames == 0:
        print(f'no frame of {args.pred} shares a pedestrian with {args.truth}: nothing to compare', file=sys.stderr)
        return 1
    counts = result.predicted_groups_per_frame, result.true_groups_per_frame
    print(f'frames compared: {result.frames}')
    print(f'pedestrians compared: {result.pedestrians}')
    print(f'mean ARI: {result.mean_ari:.4f}')
    for name, score in (('F1@2/3', result.f1_two_thirds), ('F1@1', result.f1_one)):
        print(f'{name}: {score.f1:.4f} (precision {score.precision:.4f}, recall {score.recall:.4f}, '
              f'{score.true_positives} matched of {score.predicted} predicted / {score.truth} true groups)')
    print(f'groups per frame: predicted {sum(counts[0].values()) / result.frames:.2f}, '
          f'true {sum(counts[1].values()) / result.frames:.2f}, '
          f'mean |difference| {result.mean_group_count_error:.2f}')
    return 0
