"""What every node of the package does the same way: refuse bad parameter changes, and run until shut down."""

from __future__ import annotations

import sys
from collections.abc import Callable, Collection, Mapping
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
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


def subscribe_images(node: Node, values: Mapping[str, Any], callback: Callable[[Any], None],
                     on_incompatible_qos: Callable[[Any], None]) -> tuple[str, Subscription]:
    """Subscribe the camera as the ``input_type`` / ``image_topic`` / ``qos_*`` parameters say.

    ``compressed`` subscribes ``<image_topic>/compressed`` (image_transport's naming). Returns the topic and the
    subscription.
    """
    qos = image_qos(str(values['qos_reliability']), int(values['qos_depth']))
    events = SubscriptionEventCallbacks(incompatible_qos=on_incompatible_qos)
    if values['input_type'] == 'compressed':
        topic = f"{str(values['image_topic']).rstrip('/')}/compressed"
        return topic, node.create_subscription(CompressedImage, topic, callback, qos, event_callbacks=events)
    topic = str(values['image_topic'])
    return topic, node.create_subscription(Image, topic, callback, qos, event_callbacks=events)


def run_node(name: str, factory: Callable[[], Node], args: list[str] | None = None,
             spin: Callable[[Node], None] = rclpy.spin) -> None:
    """The Jazzy main loop: init, build the node (a ZoneGroupError exits 1 with its message), spin, shut down."""
    rclpy.init(args=args)
    try:
        node = factory()
    except ZoneGroupError as exc:
        print(f'{name}: error: {exc}', file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        raise SystemExit(1) from None
    try:
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
