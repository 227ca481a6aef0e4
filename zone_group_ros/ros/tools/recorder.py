"""``zone-group record`` and the recorder node: subscribe to topics and write their serialized messages to MCAP.

Like ``ros2 bag record``: topic types are discovered from the graph (a topic is subscribed once a publisher
of it appears), subscriptions are raw (``raw=True``: the CDR bytes go straight into the bag, nothing is
decoded). The bag (log) time of a message is its receive time (the rmw received timestamp, else the node's
clock), its publish time the sender's source timestamp, as rosbag2 records them. Message definitions,
custom types included, are embedded from the installed ``.msg`` files (see :mod:`zone_group_ros.bags.typestore`);
a type whose definition is missing or cannot be parsed is skipped with a warning.

QoS as ``ros2 bag record`` chooses it (:func:`~zone_group_ros.ros.tools.bag_qos.adapt_request_to_offers`):
with ``qos_reliability: auto`` a topic is subscribed best effort if any of its publishers is best effort
(every camera driver), reliable otherwise, and transient local if all of them are (latched messages
published before the recorder started are recorded). The publishers' offered profiles are written to the
bag (``offered_qos_profiles``), so that the player offers the same QoS again.

The bag is closed cleanly (MCAP summary and footer, ``metadata.yaml``) on SIGINT/SIGTERM or after
``duration``; everything received until then is in it. The bag is written in place and flushed every
``flush_period`` seconds, so even a recorder killed with SIGKILL leaves an MCAP file that
:class:`~zone_group_ros.bags.reader.BagReader` (and ``zone-group play``) can read up to the last flush.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from zone_group_ros.settings.spec import Check, ParamSpec, ParamTable, seconds, validate


def _out_given(values: Mapping[str, Any]) -> str | None:
    return None if values['out'] else 'out must name the bag folder to create'


def _topics_given(values: Mapping[str, Any]) -> str | None:
    return None if values['topics'] or values['all_topics'] else 'give topics to record, or all_topics'


#: Every parameter of the recorder is read at start-up (read-only).
PARAMETERS = ParamTable((
    ParamSpec('out', '', 'bag folder to create (must not exist; required); read at start-up', read_only=True),
    ParamSpec('all_topics', False, 'record every topic seen on the graph (instead of the topics list); read at '
              'start-up', read_only=True),
    seconds('duration', 0.0, 'stop after this many seconds (0: until shut down), in [0, 1e6]; read at start-up',
            zero_ok=True, read_only=True),
    ParamSpec('qos_depth', 1000, 'subscription queue depth, >= 1; read at start-up', minimum=1, read_only=True),
    ParamSpec('qos_reliability', 'auto', 'auto (match the publishers, as ros2 bag record), reliable or best_effort '
              'subscriptions; read at start-up', choices=('auto', 'reliable', 'best_effort'), read_only=True),
    seconds('discovery_period', 0.5, 'seconds between looks at the graph for new topics, in (0, 1e6]; read at '
            'start-up', read_only=True),
    seconds('flush_period', 1.0, 'seconds between flushes of the bag to disk, in (0, 1e6]; read at start-up',
            read_only=True),
    ParamSpec('topics', (), 'topics to record; read at start-up', kind='string_array', read_only=True),
), (Check('out given', ('out',), _out_given), Check('topics given', ('topics', 'all_topics'), _topics_given)))


def validate_values(values: dict[str, Any]) -> dict[str, Any]:
    """The recorder's parameter values checked and converted; raises ConfigError naming the first invalid one."""
    return validate(PARAMETERS, values)


def _make_node_class() -> type:
    """Build the node class (deferred so that ``zone-group --help`` does not import rclpy).

    Long because: the function is the ``RecorderNode`` class, whose base class needs rclpy imported first; its
    methods are short. (Moving the class into a module of its own that ``run`` and ``main`` import lazily would
    end this; deferred while issue 17's branches edit its parameter and callback code.)
    """
    from rclpy.node import Node
    from rclpy.qos import ReliabilityPolicy
    from rclpy.task import Future

    from zone_group_ros.bags.writer import BagWriter
    from zone_group_ros.errors import ZoneGroupError
    from zone_group_ros.ros.msg_dict import message_class
    from zone_group_ros.ros.node_base import callback_errors, declare_parameter_table, guard
    from zone_group_ros.ros.tools.bag_qos import adapt_request_to_offers, describe, to_bag_qos

    class RecorderNode(Node):
        """Records topics into an MCAP bag; :attr:`done` completes after ``duration``."""

        def __init__(self, **kwargs: Any) -> None:
            super().__init__('bag_recorder', **kwargs)
            self._values = declare_parameter_table(self, PARAMETERS)  # validated; integers accepted for doubles
            v = self._values
            self.writer = BagWriter(Path(v['out']), atomic=False)
            self.writer.open()
            self.received: dict[str, int] = {}
            self._skipped: set[str] = set()
            self._last_flush = time.monotonic()
            self._closed = False
            self.done: Future = Future()
            # a callback never lets an exception escape (a failed write, an odd graph): logged and counted
            self.callback_errors = callback_errors(self)
            self._discover()
            self.create_timer(float(v['discovery_period']), guard(self, 'discover')(self._discover))
            self.create_timer(float(v['flush_period']), guard(self, 'flush')(self._flush))
            if v['duration'] > 0:
                self.create_timer(float(v['duration']), guard(self, 'finish')(self._finish))
            self.get_logger().info(f"recording to {v['out']}: "
                                   + (', '.join(v['topics']) if v['topics'] else 'all topics'))

        def _discover(self) -> None:
            wanted = set(self._values['topics'])
            for topic, types in self.get_topic_names_and_types():
                if topic in self.received or topic in self._skipped:
                    continue
                if not self._values['all_topics'] and topic not in wanted:
                    continue
                if topic == '/rosout' and self._values['all_topics']:
                    continue
                if len(types) != 1:
                    self.get_logger().warning(f'skipping {topic}: published with several types {types}')
                    self._skipped.add(topic)
                    continue
                offers = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
                qos = adapt_request_to_offers(offers, int(self._values['qos_depth']), self.get_logger().warning,
                                              topic)
                if self._values['qos_reliability'] != 'auto':
                    qos.reliability = ReliabilityPolicy.RELIABLE if self._values['qos_reliability'] == 'reliable' \
                        else ReliabilityPolicy.BEST_EFFORT
                try:
                    cls = message_class(types[0])
                    self.writer.add_topic(topic, types[0], qos=[to_bag_qos(o) for o in offers])
                except ZoneGroupError as exc:
                    self.get_logger().warning(f'skipping {topic}: {exc}')
                    self._skipped.add(topic)
                    continue
                except Exception as exc:  # noqa: BLE001  (one strange type must not stop the recording)
                    self.get_logger().warning(f'skipping {topic} [{types[0]}]: {type(exc).__name__}: {exc}')
                    self._skipped.add(topic)
                    continue
                self.received[topic] = 0
                self.create_subscription(cls, topic, self._callback(topic), qos, raw=True)
                self.get_logger().info(f'subscribed {topic} [{types[0]}] {describe(qos)} '
                                       f'({len(offers)} publishers)')

        def _callback(self, topic: str) -> Any:
            def on_message(data: bytes, info: dict[str, Any]) -> None:  # two arguments: rclpy passes MessageInfo
                self._on_message(topic, data, info)
            return guard(self, f'message {topic}')(on_message)

        def _on_message(self, topic: str, data: bytes, info: dict[str, Any] | None = None) -> None:
            if self._closed:
                return
            received = int((info or {}).get('received_timestamp', 0) or 0) or self.get_clock().now().nanoseconds
            source = int((info or {}).get('source_timestamp', 0) or 0) or received
            self.writer.write(topic, received, data, publish_time_ns=source)
            self.received[topic] += 1

        def _flush(self) -> None:
            if not self._closed:
                self.writer.flush()

        def _finish(self) -> None:
            if not self.done.done():
                self.done.set_result(dict(self.received))

        def close_bag(self) -> None:
            """Write the MCAP footer and metadata.yaml (idempotent)."""
            if not self._closed:
                self._closed = True
                self.writer.close()
                total = sum(self.received.values())
                self.get_logger().info(f"closed {self._values['out']}: {total} messages "
                                       f"({', '.join(f'{t} {n}' for t, n in self.received.items())})")

        def destroy_node(self) -> None:
            """Close the bag, then destroy the node."""
            self.close_bag()
            super().destroy_node()

    return RecorderNode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--topics ... --out BAG [--duration S]``."""
    parser.add_argument('--topics', nargs='+', default=[], metavar='TOPIC', help='topics to record')
    parser.add_argument('--all', action='store_true', help='record every topic seen (except /rosout)')
    parser.add_argument('--out', required=True, type=Path, metavar='BAG', help='bag folder to create')
    parser.add_argument('--duration', type=float, default=0.0, metavar='S',
                        help='stop after S seconds (default: until Ctrl-C / SIGTERM)')
    parser.add_argument('--qos-depth', type=int, default=1000, help='subscription queue depth (default 1000)')
    parser.add_argument('--best-effort', action='store_true',
                        help='best-effort subscriptions (default: match the publishers, as ros2 bag record)')


def _overrides(args: argparse.Namespace) -> list[Any]:
    from rclpy.parameter import Parameter

    out = [Parameter('out', value=str(args.out)), Parameter('all_topics', value=bool(args.all)),
           Parameter('duration', value=float(args.duration)), Parameter('qos_depth', value=int(args.qos_depth)),
           Parameter('qos_reliability', value='best_effort' if args.best_effort else 'auto')]
    if args.topics:
        out.append(Parameter('topics', Parameter.Type.STRING_ARRAY, list(args.topics)))
    return out


def run(args: argparse.Namespace) -> int:
    """Record until ``--duration`` or SIGINT/SIGTERM; the bag is closed cleanly either way."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from zone_group_ros.ros.node_base import init_ros, spin_node

    stop = init_ros()
    node = None
    try:
        node = _make_node_class()(parameter_overrides=_overrides(args))
        spin_node(node, stop, node.done.done)  # on SIGINT / SIGTERM, what has arrived is still written
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
            counts = ', '.join(f'{t} {n}' for t, n in node.received.items())
            print(f'recorded {sum(node.received.values())} messages to {args.out} ({counts})', file=sys.stderr)
        rclpy.try_shutdown()
    return 0


def main(args: list[str] | None = None) -> None:
    """Run the recorder node (parameters from ``--ros-args``) until shut down or ``duration``."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from zone_group_ros.ros.node_base import init_ros, spin_node

    stop = init_ros(args)
    node = _make_node_class()()
    try:
        spin_node(node, stop, node.done.done)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
