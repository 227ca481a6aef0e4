"""``zone-group locate``: ground positions (metres) of the pedestrians of a MOT or KITTI box file.

    zone-group locate --format kitti --boxes ../shared/data/kitti-tracking/training/label_02/0016.txt \\
        --calib ../shared/data/kitti-tracking/training/calib/0016.txt --out positions.csv
    zone-group locate --format mot --boxes gt.txt --camera-info camera.yaml --camera-height auto --out p.csv

Writes ``frame,id,x,z``: x to the right, z forward, in the (rectified) camera frame, as KITTI's own
``location`` columns; frame and id as in the input; one row per pedestrian it could place (a foot line at or
above the horizon gets no row). Only pedestrians are located (KITTI ``Pedestrian``, MOT class 1 with the
consider flag). The camera comes from a KITTI calib file (``P2``) or a ROS camera-info YAML; the mounting from
``--camera-height`` (default 1.65 m, KITTI's) and ``--pitch``, or ``--camera-height auto`` (self-calibrated from
the boxes: Hoiem et al. 2006; the estimate and its spread are printed).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

#: --person-height bounds, metres: a child to the tallest box a standing person draws
PERSON_HEIGHTS = (0.5, 3.0)
#: --ground-sigma upper bound, degrees (beyond it the foot line carries no information anyway)
MAX_GROUND_SIGMA = 45.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``locate`` options."""
    parser.add_argument('--format', choices=('mot', 'kitti'), required=True, help='format of --boxes')
    parser.add_argument('--boxes', type=Path, required=True, help='MOT gt/det .txt or KITTI label_02/<seq>.txt')
    parser.add_argument('--out', type=Path, required=True, help='output CSV (frame,id,x,z)')
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument('--calib', type=Path, help='KITTI tracking calib file (P2 is used)')
    src.add_argument('--camera-info', type=Path, help='ROS camera calibration YAML (camera_matrix / projection_matrix)')
    parser.add_argument('--camera-height', default='1.65',
                        help="camera height above the ground in metres, or 'auto' (default %(default)s)")
    parser.add_argument('--pitch', type=float, default=0.0, help='camera pitch, degrees, positive looking down '
                        '(default %(default)s; ignored with --camera-height auto)')
    parser.add_argument('--roll', type=float, default=0.0, help='camera roll, degrees (default %(default)s)')
    parser.add_argument('--ground-sigma', type=float, default=0.5,
                        help='ground flatness as a ray-angle error, degrees: weights the foot line against the box '
                        'height (default %(default)s; 0: exactly flat)')
    parser.add_argument('--no-height-cue', action='store_true',
                        help='foot line only (exact for a flat ground and a known mounting)')
    parser.add_argument('--person-height', type=float, default=None,
                        help='prior mean person (box) height, metres (default: 1.79 for kitti, 1.70 for mot)')


def run(args: argparse.Namespace) -> int:
    """Read the boxes and the camera, locate, write the CSV, print a summary."""
    from zone_group_ros.datasets import kitti, mot
    from zone_group_ros.errors import ConfigError
    from zone_group_ros.evaluation.locate import KITTI_PERSON_HEIGHT
    from zone_group_ros.geometry.camera import CameraModel, camera_from_kitti, mounting_from_degrees
    from zone_group_ros.geometry.ground import CueModel
    from zone_group_ros.geometry.offline import locate_frames, write_positions
    from zone_group_ros.grouping import filtering

    auto = str(args.camera_height).strip().lower() == 'auto'
    height = 1.65
    if not auto:
        try:
            height = float(args.camera_height)
        except ValueError:
            raise ConfigError(f"--camera-height must be a number of metres or 'auto', got {args.camera_height!r}") \
                from None
    for name, value in (('--pitch', args.pitch), ('--roll', args.roll), ('--ground-sigma', args.ground_sigma)):
        if not math.isfinite(value):
            raise ConfigError(f'{name} must be finite, got {value}')
    if not 0.0 <= args.ground_sigma <= MAX_GROUND_SIGMA:
        raise ConfigError(f'--ground-sigma must be in [0, {MAX_GROUND_SIGMA:g}] degrees, got {args.ground_sigma}')
    if args.person_height is not None and not PERSON_HEIGHTS[0] <= args.person_height <= PERSON_HEIGHTS[1]:
        raise ConfigError(f'--person-height must be in [{PERSON_HEIGHTS[0]:g}, {PERSON_HEIGHTS[1]:g}] m, got '
                          f'{args.person_height}')
    mounting = mounting_from_degrees(height, args.pitch, args.roll)
    person = args.person_height if args.person_height is not None else (
        KITTI_PERSON_HEIGHT if args.format == 'kitti' else 1.70)
    cues = CueModel(person_height=float(person), sigma_ground_deg=float(args.ground_sigma),
                    use_height=not args.no_height_cue)
    if args.calib is not None:
        camera = camera_from_kitti(kitti.read_kitti_calib(args.calib).p2, mounting)
    else:
        camera = CameraModel.from_yaml(args.camera_info, mounting)
    frames = mot.read_mot_boxes(args.boxes) if args.format == 'mot' else kitti.read_kitti_boxes(args.boxes)
    rules = filtering.FilterRules(pedestrian_classes=filtering.DEFAULT_PEDESTRIAN_CLASSES, require_consider=True,
                                  min_visibility=0.0, horizon_ratio=0.0)
    kept = {n: filtering.filter_frame(f, rules) for n, f in frames.items()}
    located = locate_frames(kept, camera, cues, auto=auto)
    if located.boxes_in == 0:
        raise ConfigError(f'{args.boxes}: no pedestrian boxes to locate')
    try:
        write_positions(args.out, located)
    except OSError as exc:  # a directory, no permission, a full disk
        raise ConfigError(f'cannot write {args.out}: {exc.strerror or exc}') from None
    if located.calibration is not None:
        print(f'self-calibration: {located.calibration.describe()}', file=sys.stderr)
    if located.height_scale is not None and located.height_scale.boxes:
        s = located.height_scale
        print(f'person box height {s.height:.2f} +- {s.spread:.2f} m from {s.boxes} boxes nearer than 10 m',
              file=sys.stderr)
    print(f'{args.boxes}: placed {len(located.frame)} of {located.boxes_in} pedestrian boxes; wrote {args.out}')
    return 0
