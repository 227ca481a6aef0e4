"""What every node of the package does the same way: refuse bad parameter changes, and run until shut down.

Shutting down loses nothing. rclpy's own SIGINT handler shuts the context down at once, after which a node can
neither publish nor wait for acknowledgements: the frames a tracker holds, a detection in flight, the last
messages not yet acknowledged by a recorder, would be lost. So ``init_ros`` turns SIGINT / SIGTERM into a
request that ``spin_node`` sees; it then takes what has already arrived, lets the node finish (its optional
``finish()``), waits until reliable subscribers acknowledged what was published, and only then returns. A
second signal (a second after the first) stops at once.
"""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Callable, Collection, Mapping
from types import FrameType
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import (
    ExternalShutdownException,
    ShutdownException,
    SingleThreadedExecutor,
    TimeoutException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from sensor_msgs.msg import CompressedImage, Image

from zone_group_ros.errors import ConfigError, ZoneGroupError


def declare_parameter_table(node: Node, table: Mapping[str, tuple[Any, str]]) -> dict[str, Any]:
    """Declare ``{name: (default, description)}`` on the node and return the values it starts with."""
    for name, (default, description) in table.items():
        node.declare_parameter(name, default, ParameterDescriptor(description=description))
    return {name: node.get_parameter(name).value for name in table}


def check_parameter_change(params: list[Parameter], current: Mapping[str, Any], startup_only: Collection[str],
                           validate: Callable[[dict[str, Any]], None]) -> SetParametersResult:
    """Accept a parameter change only if the values after it validate and no start-up-only value changes.

    Parameters not in ``current`` (declared elsewhere, e.g. ``use_sim_time``) pass through untouched.
    """
    values = dict(current)
    for p in params:
        if p.name not in values:
            continue
        if p.name in startup_only and p.value != current[p.name]:
            return SetParametersResult(successful=False, reason=f'{p.name} is read at start-up only')
        values[p.name] = p.value
    try:
        validate(values)
    except (ConfigError, TypeError) as exc:
        return SetParametersResult(successful=False, reason=str(exc))
    return SetParametersResult(successful=True)


def image_qos(reliability: str, depth: int) -> QoSProfile:
    """Camera subscription QoS: ``best_effort`` is the sensor-data profile (with the given depth), else reliable."""
    if reliability == 'reliable':
        return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    return QoSProfile(depth=depth, reliability=qos_profile_sensor_data.reliability,
                      durability=qos_profile_sensor_data.durability, history=HistoryPolicy.KEEP_LAST)


def watch_parameters(node: Node, values: dict[str, Any], startup_only: Collection[str],
                     validate: Callable[[dict[str, Any]], None],
                     on_change: Callable[[list[Parameter]], None] | None = None) -> None:
    """Refuse invalid changes (``check_parameter_change``); after an accepted one, update ``values`` in place,
    then call ``on_change(params)`` if given."""
    node.add_on_set_parameters_callback(lambda params: check_parameter_change(params, values, startup_only, validate))

    def after(params: list[Parameter]) -> None:
        for p in params:
            if p.name in values:
                values[p.name] = p.value
        if on_change is not None:
            on_change(params)

    node.add_post_set_parameters_callback(after)


def validate_camera_values(values: Mapping[str, Any]) -> None:
    """Raise ConfigError for a bad ``input_type`` / ``qos_reliability`` / ``qos_depth`` (see subscribe_images)."""
    if values['input_type'] not in ('raw', 'compressed'):
        raise ConfigError(f"input_type must be raw or compressed, got {values['input_type']!r}")
    if values['qos_reliability'] not in ('best_effort', 'reliable'):
        raise ConfigError(f"qos_reliability must be best_effort or reliable, got {values['qos_reliability']!r}")
    if values['qos_depth'] < 1:
        raise ConfigError(f"qos_depth must be at least 1, got {values['qos_depth']}")


def subscribe_images(node: Node, values: Mapping[str, Any], callback: Callable[[Any], None],
                     on_incompatible_qos: Callable[[Any], None] | None = None) -> tuple[str, Subscription]:
    """Subscribe the camera as the ``input_type`` / ``image_topic`` / ``qos_*`` parameters say.

    ``compressed`` subscribes ``<image_topic>/compressed`` (image_transport's naming). A publisher with
    incompatible QoS is warned about (throttled, with the fix), then ``on_incompatible_qos(info)`` is called if
    given. Returns the topic and the subscription.
    """
    reliability = str(values['qos_reliability'])
    qos = image_qos(reliability, int(values['qos_depth']))
    compressed = values['input_type'] == 'compressed'
    topic = f"{str(values['image_topic']).rstrip('/')}/compressed" if compressed else str(values['image_topic'])

    def incompatible(info: Any) -> None:
        node.get_logger().warning(
            f'a publisher on {topic} has incompatible QoS (policy id {int(info.last_policy_kind)}, '
            f'{info.total_count} so far); this node subscribes {reliability}: set qos_reliability to match the '
            f'camera', throttle_duration_sec=5.0)
        if on_incompatible_qos is not None:
            on_incompatible_qos(info)

    events = SubscriptionEventCallbacks(incompatible_qos=incompatible)
    return topic, node.create_subscription(CompressedImage if compressed else Image, topic, callback, qos,
                                           event_callbacks=events)


#: seconds, at shutdown: the drain ends when no message came for DRAIN_QUIET, or after DRAIN_LIMIT; then at
#: most ACK_TIMEOUT for reliable subscribers' acknowledgements
DRAIN_QUIET = 0.1
DRAIN_LIMIT = 5.0
ACK_TIMEOUT = 3.0
_SYSTEM_TOPICS = ('/rosout', '/parameter_events')


class ShutdownRequest:
    """SIGINT and SIGTERM set ``requested`` (checked by ``spin_node``); a signal more than REPEAT_GRACE seconds
    after the first raises KeyboardInterrupt. Ctrl-C under ``ros2 launch`` reaches a node twice at once (from
    the terminal's process group and from launch itself): that counts as one request."""

    REPEAT_GRACE = 1.0

    def __init__(self) -> None:
        self.requested = False
        self._first = 0.0
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        now = time.monotonic()
        if not self.requested:
            self.requested, self._first = True, now
        elif now - self._first > self.REPEAT_GRACE:
            raise KeyboardInterrupt


def init_ros(args: list[str] | None = None) -> ShutdownRequest:
    """``rclpy.init`` without rclpy's signal handlers; SIGINT / SIGTERM become a ShutdownRequest."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    return ShutdownRequest()


def flush_publishers(node: Node, timeout: float = ACK_TIMEOUT) -> list[str]:
    """Wait, at most ``timeout`` seconds in all, until reliable subscribers acknowledged everything the node's
    publishers sent; return the topics still unacknowledged (best-effort publishers never wait)."""
    deadline = time.monotonic() + timeout
    late = []
    for pub in list(node.publishers):
        if pub.topic_name in _SYSTEM_TOPICS:
            continue
        if not pub.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic()))):
            late.append(pub.topic_name)
    return late


def _drain(executor: SingleThreadedExecutor) -> None:
    """Run the callbacks of what has already arrived, until no message has come for DRAIN_QUIET seconds (timers
    run meanwhile but do not count), at most DRAIN_LIMIT seconds. The executor's public custom-executor hook,
    ``wait_for_ready_callbacks``, is used because ``spin_once`` does not say whether it ran anything."""
    end = time.monotonic() + DRAIN_LIMIT
    last_message = time.monotonic()
    while time.monotonic() - last_message < DRAIN_QUIET and time.monotonic() < end:
        try:
            handler, entity, _ = executor.wait_for_ready_callbacks(timeout_sec=DRAIN_QUIET)
        except (TimeoutException, ShutdownException):
            return
        handler()
        if handler.exception() is not None:
            raise handler.exception()  # type: ignore[misc]
        if isinstance(entity, Subscription):
            last_message = time.monotonic()


def spin_node(node: Node, stop: ShutdownRequest, done: Callable[[], bool] | None = None) -> None:
    """Spin until ``done()`` or a shutdown request; then drain, ``node.finish()`` if it has one, and flush."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.requested and rclpy.ok() and not (done is not None and done()):
            executor.spin_once(timeout_sec=0.1)  # returns at once when there is work; wakes to see a signal
        if not rclpy.ok():
            return
        _drain(executor)
        finish = getattr(node, 'finish', None)
        if callable(finish):
            finish()
        late = flush_publishers(node)
        if late:
            node.get_logger().warning(f'shutting down before every subscriber acknowledged {", ".join(late)} '
                                      f'(waited {ACK_TIMEOUT} s)')
    finally:
        executor.shutdown(timeout_sec=1.0)


def run_node(name: str, factory: Callable[[], Node], args: list[str] | None = None,
             done: Callable[[Node], bool] | None = None) -> None:
    """The main loop of every node: init, build the node (a ZoneGroupError exits 1 with its message), spin until
    ``done(node)`` or SIGINT / SIGTERM, shut down without losing what was published (see the module docstring)."""
    stop = init_ros(args)
    try:
        node = factory()
    except ZoneGroupError as exc:
        print(f'{name}: error: {exc}', file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        raise SystemExit(1) from None
    try:
        spin_node(node, stop, (lambda: done(node)) if done is not None else None)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
