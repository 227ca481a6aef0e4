"""``zone-group convert``: MOT17/16/15 or KITTI tracking sequences to rosbag2 MCAP bags."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

_MOT_KINDS = ('mot17', 'mot16', 'mot15', 'mot')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``convert`` arguments: a ``mot17`` and a ``kitti`` sub-command."""
    sub = parser.add_subparsers(dest='dataset', metavar='DATASET', required=True)
    mot = sub.add_parser('mot17', aliases=list(_MOT_KINDS[1:]),
                         help='a MOTChallenge sequence folder (seqinfo.ini, img1/, gt/gt.txt)',
                         description='Convert a MOTChallenge (MOT17/16/15 or synthetic) sequence folder.')
    mot.add_argument('seq_dir', type=Path, metavar='SEQ_DIR', help='sequence folder')
    mot.add_argument('--gt', default='gt/gt.txt', metavar='FILE',
                     help='boxes file relative to SEQ_DIR (default gt/gt.txt; e.g. det/det.txt)')
    mot.add_argument('--labels', type=Path, metavar='GROUPS.csv',
                     help='frame,id,group CSV (default: SEQ_DIR/groups.csv if it exists)')
    mot.add_argument('--no-labels', action='store_true', help='do not use SEQ_DIR/groups.csv')
    mot.add_argument('--detections', metavar='FILE',
                     help='public detections (MOT det format, relative to SEQ_DIR, e.g. det/det.txt) written as '
                          '/public_detections/pedestrians (replay them with the detector backend recorded)')
    kitti = sub.add_parser('kitti', help='a KITTI tracking sequence (image_02/<seq>/, label_02/<seq>.txt)',
                           description='Convert a KITTI tracking sequence (10 fps).')
    kitti.add_argument('--images', type=Path, metavar='DIR', help='image_02/<seq> folder')
    kitti.add_argument('--labels', type=Path, metavar='FILE', help='label_02/<seq>.txt')
    kitti.add_argument('--calib', type=Path, metavar='FILE', help='calib/<seq>.txt (K and P in CameraInfo)')
    kitti.add_argument('--groups', type=Path, metavar='GROUPS.csv', help='frame,id,group CSV')
    kitti.add_argument('--fps', type=float, default=10.0, help='frame rate (default 10)')
    for p in (mot, kitti):
        p.add_argument('--out', type=Path, required=True, metavar='BAG', help='bag folder to create')
        p.add_argument('--frames', metavar='A:B', help='frame numbers to convert, inclusive (A:, :B, N)')
        p.add_argument('--raw', action='store_true', help='also write decoded sensor_msgs/Image on /camera/image_raw')
        p.add_argument('--frame-id', default='camera', help="header frame_id (default 'camera')")
        p.add_argument('--stamp-offset', type=float, default=0.0, metavar='SEC',
                       help='seconds added to every stamp (default 0: the first frame is at t=0)')
        p.add_argument('--all-frames', action='store_true',
                       help='also write camera info and ground truth for frames whose image is missing')
        p.add_argument('--quiet', action='store_true', help='no progress bar')


def run(args: argparse.Namespace) -> int:
    """Convert; print a summary line."""
    from zone_group_ros.bags.convert import convert_sequence
    from zone_group_ros.datasets.groups_csv import read_group_labels
    from zone_group_ros.datasets.kitti import open_kitti_sequence
    from zone_group_ros.datasets.mot import open_mot_sequence

    labels_path: Path | None
    detections = None
    if args.dataset in _MOT_KINDS:
        seq = open_mot_sequence(args.seq_dir, gt_file=args.gt)
        if not seq.boxes:
            print(f'warning: {args.seq_dir / args.gt}: no ground truth (missing or empty); '
                  f'/ground_truth/pedestrians will carry empty arrays', file=sys.stderr)
        labels_path = args.labels
        if labels_path is None and not args.no_labels and (args.seq_dir / 'groups.csv').is_file():
            labels_path = args.seq_dir / 'groups.csv'
            print(f'using group labels {labels_path}', file=sys.stderr)
        if args.detections:
            detections = open_mot_sequence(args.seq_dir, gt_file=args.detections).boxes
    else:
        seq = open_kitti_sequence(args.images, args.labels, args.calib, frame_rate=args.fps)
        labels_path = args.groups
    labels = read_group_labels(labels_path) if labels_path is not None else None
    stats = convert_sequence(seq, args.out, labels=labels, frames=args.frames, raw_images=args.raw,
                             frame_id=args.frame_id, stamp_offset=args.stamp_offset,
                             include_frames_without_images=args.all_frames, progress=not args.quiet,
                             detections=detections)
    counts = ', '.join(f'{t} {n}' for t, n in stats.messages.items())
    print(f'wrote {stats.bag}: {stats.frames} frames ({counts}); {stats.bytes_written / 1e6:.1f} MB in '
          f'{stats.seconds:.2f} s = {stats.fps:.1f} frames/s, {stats.mb_per_s:.1f} MB/s')
    if stats.unmatched_labels:
        print(f'warning: {stats.unmatched_labels} group labels name pedestrians without a box in their frame',
              file=sys.stderr)
    return 0
