"""``zone-group ethucy``: convert ETH/UCY scenes (human group labels) into MOT-format sequence folders.

    zone-group ethucy ../shared/data/eth-ucy-groups/UCY/zara01 --out out/ethucy/zara01
    zone-group ethucy ../shared/data/eth-ucy-groups --out out/ethucy      # every scene below, OUT/<scene>/

Each output folder holds ``gt/gt.txt`` (synthetic boxes), ``seqinfo.ini``, ``groups.csv`` (``frame,id,group``,
the human groups; everyone else a singleton), ``frames.csv``, ``homography.txt``, ``reference.png`` and
``img1/000001.png`` (the same reference frame, the only image: the videos are not in the data). See
:mod:`zone_group_ros.datasets.ethucy` for the homography conventions and the box model.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``ethucy`` options."""
    from zone_group_ros.datasets import ethucy  # light: numpy only at import

    parser.add_argument('scene', type=Path,
                        help='a scene folder (obsmat.txt, groups.txt, H.txt, reference.png) or a folder above '
                             'several; then every scene below it is converted into OUT/<scene name>/')
    parser.add_argument('--out', type=Path, required=True, help='output sequence folder')
    parser.add_argument('--homography', choices=('auto', 'h', 'vsp'), default='auto',
                        help="'h': H.txt as image (row, col) -> world; 'vsp': fit to annotation.vsp; "
                             "'auto' (default): H.txt if positions land in the image, else the fit")
    parser.add_argument('--height-m', type=float, default=ethucy.PERSON_HEIGHT_M,
                        help='assumed person height in metres (default %(default)s)')
    parser.add_argument('--width-m', type=float, default=ethucy.PERSON_WIDTH_M,
                        help='assumed person width in metres (default %(default)s)')
    parser.add_argument('--upright-factor', type=float, default=ethucy.UPRIGHT_FACTOR,
                        help='image height of a person relative to a side-on view, for the oblique cameras '
                             '(default %(default)s)')
    parser.add_argument('--keep-outside', action='store_true',
                        help='keep people whose foot point projects outside the reference frame')
    parser.add_argument('--frame-rate', type=float, default=ethucy.ANNOTATION_RATE_HZ,
                        help='frameRate written to seqinfo.ini (annotation rate, default %(default)s Hz)')


def run(args: argparse.Namespace) -> int:
    """Convert the scene(s) and print one summary line per scene."""
    from zone_group_ros.datasets import ethucy
    from zone_group_ros.errors import ConfigError

    for name in ('height_m', 'width_m', 'upright_factor', 'frame_rate'):
        if not getattr(args, name) > 0:
            raise ConfigError(f'--{name.replace("_", "-")} must be positive, got {getattr(args, name)}')
    for scene, out in ethucy.find_scenes(args.scene, args.out):
        conv = ethucy.convert_scene(scene, homography=args.homography, height_m=args.height_m,
                                    width_m=args.width_m, upright_factor=args.upright_factor,
                                    keep_outside=args.keep_outside)
        ethucy.write_mot_sequence(conv, out, reference=scene / 'reference.png', frame_rate=args.frame_rate)
        n_boxes = sum(len(f.pedestrians) for f in conv.frames.values())
        grouped = sum(n for size, n in ethucy.group_sizes(conv.labels).items() if size > 1)
        print(f'{conv.name}: {len(conv.frames)} frames, {n_boxes} boxes, {grouped} group instances (size >= 2), '
              f'homography from {conv.homography_source}, {conv.inside_fraction:.1%} inside the '
              f'{conv.width}x{conv.height} frame, {conv.dropped_outside} dropped -> {out}')
    return 0
