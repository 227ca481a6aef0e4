"""``zone-group evaluate-locate``: the KITTI ground-position table of docs/results.md (against the labels' own 3-D
``location``), for sequences 0013 and 0016 of a KITTI tracking folder (default ``../shared/data/kitti-tracking``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

DEFAULT_KITTI = Path('../shared/data/kitti-tracking')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options."""
    parser.add_argument('--kitti', type=Path, default=DEFAULT_KITTI,
                        help='KITTI tracking folder with training/label_02 and training/calib (default %(default)s)')
    parser.add_argument('--sequences', default='0013,0016', help='comma-separated sequences (default %(default)s)')


def run(args: argparse.Namespace) -> int:
    """Print the Markdown table."""
    from zone_group_ros.errors import DatasetError
    from zone_group_ros.evaluation.locate import format_table, kitti_table

    scores = kitti_table(args.kitti, [s.strip() for s in args.sequences.split(',') if s.strip()])
    if not scores:
        raise DatasetError(f'{args.kitti}: no training/label_02/<seq>.txt with training/calib/<seq>.txt found')
    print(format_table(scores))
    return 0
