"""``zone-group play``: replay a bag over DDS (a stand-in for ``ros2 bag play``), via :mod:`bag_player_node`."""

from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``ros2 bag play``-like options; each maps onto a ``bag_player_node`` parameter."""
    parser.add_argument('bag', metavar='BAG', help='rosbag2 folder, or a .mcap/.db3 file (truncated MCAP works)')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1.0)')
    parser.add_argument('--loop', action='store_true', help='play again from the start at the end')
    parser.add_argument('--topics', nargs='+', default=[], metavar='TOPIC', help='topics to play (default: all)')
    parser.add_argument('--start', type=float, default=0.0, metavar='S', help='start S seconds into the bag')
    parser.add_argument('--clock', action='store_true', help='publish /clock with the bag time')
    parser.add_argument('--clock-hz', type=float, default=100.0, help='/clock rate between messages (default 100)')
    parser.add_argument('--delay', type=float, default=0.0, metavar='S', help='wait S seconds before playing')
    parser.add_argument('--wait-subscribers', type=int, default=0, metavar='N',
                        help='wait until every played topic has N subscribers (default 0: do not wait)')
    parser.add_argument('--wait-topics', nargs='+', default=[], metavar='TOPIC',
                        help='count --wait-subscribers on these topics only (default: every played topic)')
    parser.add_argument('--wait-timeout', type=float, default=30.0, metavar='S',
                        help='play anyway after waiting S seconds for subscribers (default 30)')
    parser.add_argument('--qos-depth', type=int, default=100, help='publisher queue depth (default 100)')
    parser.add_argument('--namespace', default='', metavar='NS',
                        help='play the recorded topics under /NS (/camera/image_raw on /NS/camera/image_raw)')


def run(args: argparse.Namespace) -> int:
    """Play the bag; print what was played."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.parameter import Parameter

    from zone_group_ros.ros.node_base import init_ros, spin_node
    from zone_group_ros.ros.tools.bag_player_node import BagPlayerNode

    overrides = [
        Parameter('bag', value=str(args.bag)), Parameter('rate', value=float(args.rate)),
        Parameter('loop', value=bool(args.loop)), Parameter('start', value=float(args.start)),
        Parameter('clock', value=bool(args.clock)), Parameter('clock_hz', value=float(args.clock_hz)),
        Parameter('delay', value=float(args.delay)), Parameter('qos_depth', value=int(args.qos_depth)),
        Parameter('wait_for_subscribers', value=int(args.wait_subscribers)),
        Parameter('wait_timeout', value=float(args.wait_timeout)),
    ]
    if args.wait_topics:
        overrides.append(Parameter('wait_topics', Parameter.Type.STRING_ARRAY, list(args.wait_topics)))
    if args.topics:
        overrides.append(Parameter('topics', Parameter.Type.STRING_ARRAY, list(args.topics)))
    stop = init_ros()
    node = None
    try:
        namespace = {'namespace': '/' + args.namespace.strip('/')} if args.namespace.strip('/') else {}
        node = BagPlayerNode(parameter_overrides=overrides, **namespace)
        spin_node(node, stop, node.done.done)  # raises what failed the playback (BagPlayerNode.finish)
        if node.done.done():
            s = node.stats
            counts = ', '.join(f'{t} {n}' for t, n in node.topic_counts.items())
            print(f'played {s.messages} messages ({counts}); {s.bytes / 1e6:.1f} MB in {s.seconds:.2f} s, '
                  f'{s.mb_per_s:.1f} MB/s', file=sys.stderr)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
