"""``zone-group topic``: publish or echo any message type over DDS (a stand-in for ``ros2 topic``).

``echo`` prints one JSON object per received message; ``pub`` publishes a message given as YAML/JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # rclpy only when a topic command runs (`zone-group --help` does not load it)
    from rclpy.node import Node


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``topic`` subcommands."""
    sub = parser.add_subparsers(dest='topic_command', metavar='ACTION', required=True)
    echo = sub.add_parser('echo', help='print received messages as JSON lines')
    echo.add_argument('topic')
    echo.add_argument('type', help='message type, e.g. zone_group_msgs/msg/GroupArray')
    echo.add_argument('--count', type=int, default=0, help='exit after N messages (0: run until Ctrl-C)')
    echo.add_argument('--timeout', type=float, default=0.0,
                      help='exit with code 1 after S seconds without all messages')
    echo.add_argument('--qos', choices=['reliable', 'best_effort'], default='reliable',
                      help='subscription reliability, depth 100 (default reliable; best_effort also hears '
                           'sensor-data publishers such as camera drivers)')
    lst = sub.add_parser('list', help='print the topics seen on the graph with their types')
    lst.add_argument('--wait', type=float, default=2.0, help='seconds to let discovery run before listing')
    lst.add_argument('--expect', action='append', default=[],
                     help='keep discovering (up to --timeout) until this topic is seen; repeatable')
    lst.add_argument('--timeout', type=float, default=30.0, help='give up on --expect after S seconds (exit 1)')
    pub = sub.add_parser('pub', help='publish a message given as YAML or JSON')
    pub.add_argument('topic')
    pub.add_argument('type')
    pub.add_argument('values', help='message fields as YAML/JSON, e.g. "{method: z-dbscan}"; @FILE reads a file')
    pub.add_argument('--count', type=int, default=1, help='number of messages to publish')
    pub.add_argument('--rate', type=float, default=10.0, help='messages per second')
    pub.add_argument('--wait-subscribers', type=int, default=1,
                     help='wait until this many subscribers are matched before publishing (0: do not wait)')
    pub.add_argument('--wait-timeout', type=float, default=30.0, help='give up waiting for subscribers after S seconds')
    pub.add_argument('--qos', choices=['reliable', 'best_effort'], default='reliable',
                     help='publisher reliability, depth 100 (default reliable)')


def _list_topics(node: Node, args: argparse.Namespace) -> int:
    import rclpy

    start = time.monotonic()
    while True:
        rclpy.spin_once(node, timeout_sec=0.1)
        topics = dict(node.get_topic_names_and_types())
        waited = time.monotonic() - start
        if waited >= args.wait and all(t in topics for t in args.expect):
            break
        if waited > max(args.timeout, args.wait):
            missing = [t for t in args.expect if t not in topics]
            print(f'topic list: not seen after {args.timeout} s: {", ".join(missing)}', file=sys.stderr)
            return 1
    for name in sorted(topics):
        print(f'{name} [{", ".join(topics[name])}]')
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``topic echo`` or ``topic pub``."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from zone_group_ros.ros.msg_dict import (
        dict_to_message,
        message_class,
        message_to_dict,
    )
    from zone_group_ros.ros.node_base import callback_errors, guard

    cls = message_class(args.type) if args.topic_command != 'list' else None
    best_effort = getattr(args, 'qos', '') == 'best_effort'
    reliability = ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE
    qos = QoSProfile(depth=100, reliability=reliability)
    rclpy.init()
    node = rclpy.create_node(f'zone_group_topic_{args.topic_command}')
    try:
        if args.topic_command == 'list':
            return _list_topics(node, args)
        if args.topic_command == 'echo':
            received = 0

            def on_msg(msg: object) -> None:
                nonlocal received
                received += 1
                print(json.dumps(message_to_dict(msg)), flush=True)

            # guarded: a message that cannot be printed is logged and counted, the echo goes on (exit status 1)
            node.create_subscription(cls, args.topic, guard(node, 'echo')(on_msg), qos)
            deadline = time.monotonic() + args.timeout if args.timeout > 0 else None
            while rclpy.ok() and (args.count <= 0 or received < args.count):
                rclpy.spin_once(node, timeout_sec=0.1)
                if deadline is not None and time.monotonic() > deadline:
                    print(f'topic echo: timed out after {args.timeout} s with {received} message(s)', file=sys.stderr)
                    return 1
            failed = callback_errors(node).total
            if failed:
                print(f'topic echo: {failed} message(s) could not be printed (see the log)', file=sys.stderr)
            return 1 if failed else 0

        import yaml

        text = args.values
        if text.startswith('@'):
            with open(text[1:], encoding='utf-8') as fh:
                text = fh.read()
        data = yaml.safe_load(text) or {}
        assert cls is not None  # (only `list` has no type)
        msg = dict_to_message(cls, data)
        publisher = node.create_publisher(cls, args.topic, qos)
        deadline = time.monotonic() + args.wait_timeout
        while publisher.get_subscription_count() < args.wait_subscribers:
            rclpy.spin_once(node, timeout_sec=0.1)
            if time.monotonic() > deadline:
                print(f'topic pub: no {args.wait_subscribers} subscriber(s) on {args.topic} '
                      f'after {args.wait_timeout} s', file=sys.stderr)
                return 1
        for i in range(args.count):
            publisher.publish(msg)
            if i + 1 < args.count:
                time.sleep(1.0 / args.rate)
        # Give reliable delivery a moment before the participant goes away.
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
