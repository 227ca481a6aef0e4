"""``zone-group evaluate-sequence``: every method on one sequence, scored against group labels, with plots."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``evaluate-sequence``."""
    parser.add_argument('--dataset', required=True, choices=['mot17', 'kitti', 'ethucy'])
    parser.add_argument('--seq', required=True, type=Path,
                        help='MOT/ETH-UCY sequence folder, or a KITTI label_02/<seq>.txt file')
    parser.add_argument('--labels', type=Path,
                        help='group labels CSV (frame,id,group); default: SEQ/groups.csv when it exists')
    parser.add_argument('--methods', default='all',
                        help='comma-separated methods, or all (default: the five single-frame methods and temporal)')
    parser.add_argument('--boxes', default='gt', help='gt (default), det (MOT det/det.txt) or a detector backend')
    parser.add_argument('--out', required=True, type=Path, help='output folder')
    parser.add_argument('--config', type=Path, help='grouping parameters YAML (a /grouping_node section)')
    parser.add_argument('--image-size', help='WxH when the sequence does not say (KITTI default 1242x375)')
    parser.add_argument('--images', type=Path, help='KITTI image folder, for detector boxes')
    parser.add_argument('--frames', help='only frames A:B (inclusive), e.g. 1:10 like the paper\'s ten frames')
    parser.add_argument('--plot-frame', type=int, help='frame of the foot-point scatter (default: most pedestrians)')
    parser.add_argument('--no-filter', action='store_true', help='group every valid box (no object filtering)')


def _frame_range(text: str | None) -> tuple[int, int] | None:
    """``A:B`` (or ``A``) -> (A, B)."""
    if not text:
        return None
    first, _, last = text.partition(':')
    return int(first), int(last or first)


def run(args: argparse.Namespace) -> int:
    """Evaluate and print the table."""
    from zone_group_ros.datasets.sequence import parse_size
    from zone_group_ros.evaluation.sequence import evaluate_to_folder, format_table
    from zone_group_ros.grouping.groups import BOX_METHODS

    methods = list(BOX_METHODS) if args.methods == 'all' else [m.strip() for m in args.methods.split(',') if m.strip()]
    labels_path = args.labels or (args.seq / 'groups.csv' if args.seq.is_dir() else None)
    boxes, summary = evaluate_to_folder(args.dataset, args.seq, labels_path, args.out, args.config, methods,
                                        args.boxes, parse_size(args.image_size), args.images,
                                        _frame_range(args.frames), not args.no_filter, args.plot_frame)
    print(f'{boxes.name}: {boxes.source}, labels {labels_path}')
    print(format_table(summary['methods']))
    print(f'wrote {args.out}/summary.json, per_frame.csv, methods.png, ari_per_frame.png'
          + (f', scatter_frame_{summary["scatter_frame"]}.png' if 'scatter_frame' in summary else ''), file=sys.stderr)
    return 0
