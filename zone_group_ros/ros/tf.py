"""``/tf`` and ``/tf_static`` into a :class:`~zone_group_ros.fusion.frames.TransformBuffer` (the lookup is ROS-free).

Python's ``tf2_ros`` is not on PyPI, so the nodes keep the latest transform of every edge themselves (see
``fusion/frames.py`` for why that is enough for camera mountings). ``/tf_static`` is subscribed reliable and
transient-local (depth 100, tf2's static-listener QoS), so that transforms published before the node started
arrive; ``/tf`` reliable and volatile. The message type ``tf2_msgs/TFMessage`` is not on PyPI either: when it is
not importable, :class:`TfListener` warns once and stays empty (every lookup then fails, and the callers fall
back as they would without a transform). Every callback is guarded (``node_base.guard``): a transform with bad
values is refused with a throttled warning and counted (:attr:`TfListener.refused`); a jump is counted by the
buffer (:attr:`TransformBuffer.jumps`).
"""

from __future__ import annotations

import importlib
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from zone_group_ros.errors import GeometryError
from zone_group_ros.fusion.frames import TransformBuffer
from zone_group_ros.geometry.transform import RigidTransform
from zone_group_ros.ros.node_base import guard, throttled

TF_TOPIC, TF_STATIC_TOPIC = '/tf', '/tf_static'
_WARN = 5.0


def transform_from_msg(msg: Any) -> RigidTransform:
    """A ``geometry_msgs/TransformStamped`` as a RigidTransform (parent = header.frame_id, child =
    child_frame_id; leading slashes of the frame names dropped, as tf2 does).

    Raises
    ------
    GeometryError
        On empty frame names or non-finite values (see :meth:`RigidTransform.from_quaternion`).
    """
    t, q = msg.transform.translation, msg.transform.rotation
    stamp = float(msg.header.stamp.sec) + 1e-9 * float(msg.header.stamp.nanosec)
    return RigidTransform.from_quaternion(str(msg.header.frame_id).lstrip('/'), str(msg.child_frame_id).lstrip('/'),
                                          [t.x, t.y, t.z], [q.x, q.y, q.z, q.w], stamp)


class TfListener:
    """Fills ``buffer`` from ``/tf`` and ``/tf_static`` on ``node``."""

    def __init__(self, node: Node, buffer: TransformBuffer | None = None) -> None:
        self.node = node
        self.buffer = buffer if buffer is not None else TransformBuffer()
        self.refused = 0
        self.available = True
        try:  # by name: the interface package may be absent (and has no type information)
            tf_message = importlib.import_module('tf2_msgs.msg').TFMessage
        except ImportError:
            self.available = False
            node.get_logger().warning('tf2_msgs is not installed (make setup builds it): no /tf, /tf_static, the '
                                      'camera mounting comes from the parameters')
            return
        static_qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(tf_message, TF_TOPIC, guard(node, 'tf')(self._on_tf), 100)
        node.create_subscription(tf_message, TF_STATIC_TOPIC, guard(node, 'tf_static')(self._on_tf_static), static_qos)

    def _on_tf(self, msg: Any) -> None:
        self._add(msg, static=False)

    def _on_tf_static(self, msg: Any) -> None:
        self._add(msg, static=True)

    def _add(self, msg: Any, static: bool) -> None:
        for ts in msg.transforms:
            try:
                transform = transform_from_msg(ts)
            except GeometryError as exc:
                self.refused += 1
                throttled(self.node).warning(f'transform refused ({self.refused} so far): {exc}',
                                             throttle_duration_sec=_WARN)
                continue
            warning = self.buffer.add(transform, static=static)
            if warning:
                throttled(self.node).warning(warning, throttle_duration_sec=_WARN)

    def counters(self) -> dict[str, str]:
        """For /diagnostics: transforms refused, jumps held back, frames known."""
        return {'tf_refused': str(self.refused), 'tf_jumps': str(self.buffer.jumps),
                'tf_frames': ' '.join(sorted(self.buffer.frames()))}
