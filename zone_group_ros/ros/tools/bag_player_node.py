"""Bag player node: publish a bag's recorded serialized messages over DDS at recorded timing (``ros2 bag play``).

Reads any rosbag2 bag (MCAP or sqlite3) or a truncated MCAP through :class:`zone_group_ros.bags.reader.BagReader`
and publishes each message's CDR bytes as they are (``Publisher.publish(bytes)``, no decode/encode), at
``recorded time offset / rate``, under the node's namespace if it has one (a recorded ``/camera/image_raw`` is
played on ``/cam1/camera/image_raw`` by a player in ``/cam1``; ``/clock`` stays global). A message type must be
importable here (its rclpy class creates the publisher); topics whose type is not are skipped with a warning. Optionally publishes ``/clock``
(``rosgraph_msgs/Clock``, bag time) for nodes with ``use_sim_time``.

Each topic is published with the QoS its publishers offered when it was recorded (``offered_qos_profiles``
in the bag: reliability, durability, deadline, lifespan), as ``ros2 bag play`` does
(:func:`~zone_group_ros.ros.tools.bag_qos.adapt_offer_to_recorded_offers`), keep-last ``qos_depth``; a
topic without recorded QoS (or with disagreeing publishers) is reliable and volatile, which best-effort
subscribers (the sensor-data QoS of the image nodes) match too. At the end the player waits for every
reliable sample to be acknowledged before it exits (else the last samples die with the process). Playing
no message at all (an empty bag, ``start`` after the end) is an error, never a silent success. Played far above real time, a subscriber slower than
the player loses samples once ``qos_depth`` of them are unacknowledged (``zone-group bench bags`` shows it);
raise ``qos_depth`` or lower ``rate`` when every message matters.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from zone_group_ros.bags.reader import BagReader
from zone_group_ros.errors import BagError, ZoneGroupError
from zone_group_ros.ros.msg_dict import message_class
from zone_group_ros.ros.node_base import declare_parameter_table, run_node, watch_parameters
from zone_group_ros.ros.tools.bag_qos import adapt_offer_to_recorded_offers, describe
from zone_group_ros.settings.spec import Check, ParamSpec, ParamTable, seconds, validate


def _bag_given(values: Mapping[str, Any]) -> str | None:
    return None if values['bag'] else 'bag must name a bag folder or .mcap/.db3 file'


PARAMETERS = ParamTable((
    ParamSpec('bag', '', 'bag to play: rosbag2 folder or .mcap/.db3 file (required); read at start-up',
              read_only=True),
    ParamSpec('rate', 1.0, 'playback speed factor, > 0 (2.0 plays twice as fast); can be changed while playing',
              minimum=0.0, exclusive_minimum=True),
    ParamSpec('loop', False, 'start again from the beginning at the end of the bag'),
    seconds('start', 0.0, 'seconds into the bag to start from, in [0, 1e6]; read at start-up', zero_ok=True,
            read_only=True),
    ParamSpec('clock', False, 'publish /clock (rosgraph_msgs/Clock) with the bag time (held at the start time while '
              'waiting for subscribers and during delay); read at start-up', read_only=True),
    ParamSpec('clock_hz', 100.0, '/clock publishing rate while waiting between messages, hertz, in [0.001, 1e6]',
              minimum=0.001, maximum=1e6),
    ParamSpec('qos_depth', 100, 'publisher queue depth, >= 1; read at start-up', minimum=1, read_only=True),
    seconds('delay', 0.0, 'seconds to wait before playing (after waiting for subscribers), in [0, 1e6]; read at '
            'start-up', zero_ok=True, read_only=True),
    ParamSpec('wait_for_subscribers', 0, 'before playing, wait until every played topic has this many subscribers '
              '(0: do not wait), >= 0; read at start-up', minimum=0, read_only=True),
    seconds('wait_timeout', 30.0, 'give up waiting for subscribers after this many seconds and play anyway, in '
            '(0, 1e6]'),
    ParamSpec('topics', (), 'topics to play (empty: all topics of the bag); read at start-up', kind='string_array',
              read_only=True),
    ParamSpec('wait_topics', (), 'topics whose subscribers wait_for_subscribers counts (empty: every played '
              'topic); read at start-up', kind='string_array', read_only=True),
), (Check('bag given', ('bag',), _bag_given),))


def validate_values(values: dict[str, Any]) -> dict[str, Any]:
    """The player's parameter values checked and converted; raises ConfigError naming the first invalid one."""
    return validate(PARAMETERS, values)


@dataclass
class PlayStats:
    """What was played: messages and payload bytes, per topic and in all, and the wall time."""

    messages: int = 0
    bytes: int = 0
    seconds: float = 0.0
    loops: int = 0

    @property
    def mb_per_s(self) -> float:
        """Payload MB (1e6 bytes) per second."""
        return self.bytes / 1e6 / self.seconds if self.seconds > 0 else 0.0


class BagPlayerNode(Node):
    """Publishes a bag; :attr:`done` completes when playback ends (never with ``loop``)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('bag_player', **kwargs)
        self._values = declare_parameter_table(self, PARAMETERS)  # validated
        self._wait_topics: list[str] = list(self._values['wait_topics'])
        watch_parameters(self, self._values, PARAMETERS, self._after_set_parameters)

        self.reader = BagReader(Path(self._values['bag']))
        for warning in self.reader.warnings:
            self.get_logger().warning(warning)
        wanted = self._values['topics'] or sorted(self.reader.topics)
        missing = [t for t in wanted if t not in self.reader.topics]
        if missing:
            raise BagError(f"{self._values['bag']}: no topic {', '.join(missing)} in the bag "
                           f"(topics: {', '.join(sorted(self.reader.topics))})")
        self._topic_pubs: dict[str, Any] = {}
        for topic in wanted:
            info = self.reader.topics[topic]
            try:
                cls = message_class(info.msgtype)
            except ZoneGroupError as exc:
                self.get_logger().warning(f'skipping {topic}: its type {info.msgtype} is not installed here ({exc})')
                continue
            qos = adapt_offer_to_recorded_offers(info.qos, int(self._values['qos_depth']),
                                                 self.get_logger().warning, topic)
            # in a namespace (-r __ns:=/cam1, zone-group play --namespace) the recorded /camera/image_raw plays
            # on /cam1/camera/image_raw: the name is made relative to the node's namespace
            name = topic.lstrip('/') if self.get_namespace() != '/' else topic
            self._topic_pubs[topic] = self.create_publisher(cls, name, qos)
            self.get_logger().debug(f'publishing {topic} [{info.msgtype}] {describe(qos)}')
        if not self._topic_pubs:
            raise BagError(f"{self._values['bag']}: none of the topics to play has an installed message type")
        if not any(self.reader.topics[t].count for t in self._topic_pubs) and self.reader.message_count == 0:
            raise BagError(f"{self._values['bag']}: the bag has no message to play")
        self._clock_pub = None
        if self._values['clock']:
            from rosgraph_msgs.msg import Clock

            self._clock_pub = self.create_publisher(Clock, '/clock', 10)
            self._clock_cls = Clock
        self.stats = PlayStats()
        self.topic_counts: dict[str, int] = dict.fromkeys(self._topic_pubs, 0)
        self.done: Future = Future()
        self._stop = threading.Event()
        self._rate_changed = threading.Event()
        self._thread = threading.Thread(target=self._play, name='bag_player', daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ parameters
    def _after_set_parameters(self, params: list[Parameter]) -> None:
        if any(p.name == 'rate' for p in params):
            self._rate_changed.set()

    # ------------------------------------------------------------------ playback
    def _publish_clock(self, bag_ns: int) -> None:
        if self._clock_pub is not None:
            msg = self._clock_cls()
            msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
            self._clock_pub.publish(msg)

    def _hold_clock(self, seconds: float, bag_ns: int) -> bool:
        """Wait ``seconds`` (publishing /clock at ``bag_ns`` if enabled); False if stopped meanwhile."""
        if self._clock_pub is None:
            return not self._stop.wait(seconds)
        end = time.monotonic() + seconds
        period = 1.0 / float(self._values['clock_hz'])
        while not self._stop.is_set():
            self._publish_clock(bag_ns)
            left = end - time.monotonic()
            if left <= 0:
                return True
            self._stop.wait(min(left, period))
        return False

    def _wait_for_subscribers(self, start_ns: int) -> None:
        """Wait for ``wait_for_subscribers`` on every played topic; /clock holds the start time meanwhile."""
        need = int(self._values['wait_for_subscribers'])
        if need <= 0:
            return
        deadline = time.monotonic() + float(self._values['wait_timeout'])
        while not self._stop.is_set():
            waited = [t for t in self._wait_topics if t in self._topic_pubs] or list(self._topic_pubs)
            short = [t for t in waited if self._topic_pubs[t].get_subscription_count() < need]
            if not short:
                return
            if time.monotonic() > deadline:
                self.get_logger().warning(f'playing although {", ".join(short)} have fewer than {need} subscribers '
                                          f'after {self._values["wait_timeout"]} s')
                return
            self._hold_clock(0.05, start_ns)

    def _sleep_until(self, target_bag_ns: int, anchor: list[float]) -> bool:
        """Sleep until the wall time of ``target_bag_ns``; returns False if stopped. ``anchor`` = [wall, bag_ns]."""
        period = 1.0 / float(self._values['clock_hz'])
        while not self._stop.is_set():
            if self._rate_changed.is_set():  # re-anchor so that the new rate applies from now on
                self._rate_changed.clear()
                now = time.monotonic()
                anchor[1] = anchor[1] + (now - anchor[0]) * anchor[2] * 1e9
                anchor[0] = now
                anchor[2] = float(self._values['rate'])
            due = anchor[0] + (target_bag_ns - anchor[1]) / 1e9 / anchor[2]
            left = due - time.monotonic()
            if left <= 0:
                return True
            if self._clock_pub is not None:
                now_bag = anchor[1] + (time.monotonic() - anchor[0]) * anchor[2] * 1e9
                self._publish_clock(int(now_bag))
                time.sleep(min(left, period))
            else:
                time.sleep(min(left, 0.1))
        return False

    def _play(self) -> None:
        try:
            start_ns = self.reader.start_ns + int(round(float(self._values['start']) * 1e9))
            self._wait_for_subscribers(start_ns)
            if self._values['delay'] > 0 and not self._hold_clock(float(self._values['delay']), start_ns):
                return
            topics = list(self._topic_pubs)
            t0 = time.monotonic()
            while not self._stop.is_set():
                anchor: list[float] = []
                for msg in self.reader.messages(topics, start_ns=start_ns):
                    if not anchor:
                        anchor = [time.monotonic(), float(msg.timestamp), float(self._values['rate'])]
                    elif not self._sleep_until(msg.timestamp, anchor):
                        break
                    self._publish_clock(msg.timestamp)
                    self._topic_pubs[msg.topic].publish(msg.data)
                    self.topic_counts[msg.topic] += 1
                    self.stats.messages += 1
                    self.stats.bytes += len(msg.data)
                self.stats.loops += 1
                if not self._values['loop'] or not anchor:
                    break
            self.stats.seconds = time.monotonic() - t0
            if self.stats.messages == 0 and not self._stop.is_set():
                raise BagError(f"{self._values['bag']}: played no message: none of the "
                               f"{self.reader.message_count} messages of the bag is on the topics played "
                               f"({', '.join(topics)}) at or after start = {self._values['start']} s")
            # A reliable sample not yet acknowledged is lost when the process exits right after the last
            # publish (what `ros2 bag play --wait-for-all-acked` is for): wait for the acknowledgements.
            for pub in self._topic_pubs.values():
                pub.wait_for_all_acked(Duration(seconds=float(self._values['wait_timeout'])))
            self.get_logger().info(
                f'played {self.stats.messages} messages ({self.stats.bytes / 1e6:.1f} MB) in '
                f'{self.stats.seconds:.2f} s ({self.stats.mb_per_s:.1f} MB/s)')
        except Exception as exc:  # noqa: BLE001  (reported through the future, not lost in a thread)
            if not self.done.done():
                self.done.set_exception(exc)
            return
        if not self.done.done():
            self.done.set_result(self.stats)

    def stop(self) -> None:
        """Stop playing and wait for the playback thread."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)

    def finish(self) -> None:
        """At shutdown (``run_node``): a playback failure is raised, not lost in the playback thread."""
        if self.done.done() and self.done.exception() is not None:
            raise self.done.exception()

    def destroy_node(self) -> None:
        """Stop playback, close the bag, destroy the node."""
        self.stop()
        self.reader.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Run the player node until the bag has played (or forever with ``loop``), or until shut down."""
    run_node('bag_player_node', BagPlayerNode, args, done=lambda node: node.done.done())  # type: ignore[attr-defined]


if __name__ == '__main__':
    main()
