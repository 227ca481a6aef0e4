"""The ``zone-group`` command: one entry point, one subcommand per job.

Each subcommand lives in its own module that defines ``add_arguments(parser)`` and ``run(args) -> int``.
Modules import their heavy dependencies (rclpy, OpenCV, scikit-learn) inside ``run`` so that
``zone-group --help`` stays fast and works without a ROS environment.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from zone_group_ros import __version__
from zone_group_ros.errors import ZoneGroupError

# name -> (module, one-line help). Order is the order shown by --help.
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    'demo': ('zone_group_ros.cli.demo',
            'the whole pipeline on the synthetic scene: video, contact sheet, scores'),
    'launch': ('zone_group_ros.ros.tools.launcher',
              'start detector, grouping and tracker nodes (+ player, recorder)'),
    'synth': ('zone_group_ros.cli.synth',
             'generate a synthetic street sequence (MOT17 layout + groups.csv)'),
    'convert': ('zone_group_ros.cli.convert',
               'convert a MOT17/KITTI/synthetic sequence to a rosbag2 MCAP bag'),
    'bag-info': ('zone_group_ros.cli.bag_info',
                'topics, types, counts and duration of a bag (like `ros2 bag info`)'),
    'play': ('zone_group_ros.ros.tools.player',
            'replay a bag over DDS at recorded timing (like `ros2 bag play`)'),
    'record': ('zone_group_ros.ros.tools.recorder',
              'record topics to a rosbag2 MCAP bag (like `ros2 bag record`)'),
    'topic': ('zone_group_ros.ros.tools.topic',
             'publish or echo messages on a topic (stand-in for `ros2 topic`)'),
    'detect': ('zone_group_ros.cli.detect',
              'run a detector on MOT17 sequences or images: ms/frame, recall, precision'),
    'group': ('zone_group_ros.cli.group',
             'group the pedestrians of a MOT/KITTI box file, frame by frame'),
    'evaluate': ('zone_group_ros.cli.group',
                'score group labels against true ones (mean ARI, F1@2/3, F1@1)'),
    'label-groups': ('zone_group_ros.cli.label_groups',
                    'propose frame,id,group labels from ground-truth trajectories'),
    'ethucy': ('zone_group_ros.cli.ethucy',
              'convert ETH/UCY scenes with human group labels to MOT boxes + groups.csv'),
    'evaluate-sequence': ('zone_group_ros.cli.evaluate_sequence',
                         'score every grouping method on a sequence against group labels, with plots'),
    'locate': ('zone_group_ros.cli.locate',
               'ground positions (metres) of the pedestrians of a MOT/KITTI box file'),
    'evaluate-locate': ('zone_group_ros.cli.evaluate_locate',
                        'KITTI ground-position errors against the labels\' 3-D locations (table)'),
    'batch': ('zone_group_ros.cli.batch', 'one job over many sequences and bags, on Ray (local or a cluster)'),
    'bench': ('zone_group_ros.cli.bench',
             'run a benchmark (grouping, ...) or all of them'),
    'report': ('zone_group_ros.cli.report',
              'regenerate docs/results.md: every method on every dataset at hand, next to the paper'),
}


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog='zone-group',
        description='Pedestrian group detection (zone-based clustering) and tracking for ROS 2.',
    )
    parser.add_argument('--version', action='version', version=f'zone-group {__version__}')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        module = importlib.import_module(module_name)
        cmd = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(cmd)
        cmd.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``zone-group``; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except ZoneGroupError as exc:
        print(f'zone-group {args.command}: error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    raise SystemExit(main())
