"""Tracker node: follow the keyframe groups through every image and publish them on /pedestrian_groups.

Subscribes the camera images and the grouping node's ``/keyframe_groups`` (and ``/pedestrians`` in
``track_individuals`` mode); publishes one ``zone_group_msgs/GroupArray`` on ``/pedestrian_groups`` for every
image (header = the image's), with stable group ids, and optionally an annotated debug image. The tracking
itself, and the hold-back policy that makes the one-output-per-image promise, are in
``zone_group_ros.tracking.group_tracker``: frames from a keyframe on wait for that keyframe's groups, at most
``buffer_size`` frames or ``keyframe_wait_timeout`` seconds (then they are tracked with the previous groups).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CompressedImage, Image
from std_msgs.msg import Header
from zone_group_msgs.msg import GroupArray, PedestrianArray

from zone_group_ros.errors import ConfigError, ImageDecodeError, TrackingError
from zone_group_ros.ros import ground as ground_ros
from zone_group_ros.ros.conversions import (
    frame_from_msg,
    groups_from_msg,
    image_from_msg,
    image_to_msg,
    stamp_to_sec,
    tracked_frame_to_msg,
)
from zone_group_ros.ros.node_base import (
    declare_parameter_table,
    run_node,
    subscribe_images,
    validate_camera_values,
    watch_parameters,
)
from zone_group_ros.tracking.draw import draw_groups
from zone_group_ros.tracking.group_tracker import (
    GroupTracker,
    TrackedFrame,
    TrackingConfig,
)
from zone_group_ros.types import Group, Pedestrian

# name -> (default, description); the tracking ones map one to one onto TrackingConfig fields.
PARAMETERS: dict[str, tuple[Any, str]] = {
    'input_type': ('raw', 'raw (sensor_msgs/Image) or compressed (sensor_msgs/CompressedImage); read at start-up'),
    'image_topic': ('/camera/image_raw', 'camera topic; with input_type compressed, <image_topic>/compressed is '
                    'subscribed (image_transport naming); read at start-up'),
    'qos_reliability': ('best_effort', 'image subscription reliability: best_effort (sensor-data QoS) or reliable; '
                        'read at start-up'),
    'qos_depth': (30, 'image subscription queue depth; deeper than sensor-data QoS (5) so that images arriving while '
                  'the tracker catches up after a keyframe are queued, not lost; read at start-up'),
    'keyframe_groups_topic': ('/keyframe_groups', 'groups of the grouping node (GroupArray); read at start-up'),
    'pedestrians_topic': ('/pedestrians', 'keyframe pedestrians, used for the member boxes in track_individuals '
                          'mode; read at start-up'),
    'output_topic': ('/pedestrian_groups', 'tracked groups, one GroupArray per image; read at start-up'),
    'output_qos_depth': (100, 'output publisher queue depth (reliable, keep-last); the frames held back for a '
                         'keyframe go out in one burst, and a reliable subscriber loses any that fall out of this '
                         'queue before it acknowledges them, so keep it above buffer_size; read at start-up'),
    'tracker': ('csrt', 'visual tracker: csrt (the paper\'s) or kcf (faster); new trackers use it'),
    'scale': (0.5, 'track on the image resized by this factor, in (0, 1]; new trackers use it (0.5 by default so '
              'that CSRT keeps up with a 10 fps camera on two cores; 1.0 is the paper\'s full-resolution tracking)'),
    'threads': (2, 'threads updating the trackers of one frame in parallel (OpenCV releases the GIL)'),
    'max_misses': (3, 'retire a group id after this many keyframes in a row without a match'),
    'min_match_score': (0.3, 'least member_weight * Jaccard + (1 - member_weight) * IoU that keeps a group id'),
    'member_weight': (0.5, 'weight of member-id overlap vs box IoU in the id matching, in [0, 1]'),
    'velocity_smoothing': (0.5, 'exponential smoothing factor of the image-plane velocity, in (0, 1]'),
    'buffer_size': (30, 'frames buffered for catching up; also the most frames held back waiting for keyframe groups'),
    'keyframe_wait_timeout': (2.0, 'seconds to wait for a keyframe\'s groups before tracking the held frames with '
                              'the previous groups; 0 waits only for buffer_size frames'),
    'track_individuals': (False, 'one tracker per pedestrian instead of per group (the paper\'s Table 5 '
                          'comparison); needs the pedestrians topic'),
    'keyframe_interval': (10, 'the first image and every Nth after it are keyframes (frame counter % N == 0, as '
                          'the detector node counts); 0: do not hold frames back'),
    'publish_debug_image': (False, 'publish an annotated image on <output_topic>/debug_image'),
    'horizon_ratio': (0.5, 'far-away foot line drawn on the debug image at horizon_ratio * height, in [0, 1]'),
}
_TRACKING_FIELDS = {
    'tracker': 'backend', 'scale': 'scale', 'threads': 'threads', 'max_misses': 'max_misses',
    'min_match_score': 'min_match_score', 'member_weight': 'member_weight',
    'velocity_smoothing': 'velocity_smoothing', 'buffer_size': 'buffer_size',
    'track_individuals': 'track_individuals', 'keyframe_interval': 'keyframe_interval',
}
_STARTUP_ONLY = ('input_type', 'image_topic', 'qos_reliability', 'qos_depth', 'keyframe_groups_topic',
                 'pedestrians_topic', 'output_topic', 'output_qos_depth')
_KEEP_PEDESTRIANS = 30  # keyframe pedestrian arrays (and groups waiting for them) kept, by stamp


def tracking_config(values: dict[str, Any]) -> TrackingConfig:
    """TrackingConfig from parameter values (names as in PARAMETERS); validated."""
    config = TrackingConfig(**{field: values[name] for name, field in _TRACKING_FIELDS.items()})
    config.validate()
    return config


def validate_values(values: dict[str, Any]) -> None:
    """Raise ConfigError naming the first invalid parameter value."""
    validate_camera_values(values)
    if values['output_qos_depth'] < 1:
        raise ConfigError(f"output_qos_depth must be at least 1, got {values['output_qos_depth']}")
    if values['keyframe_wait_timeout'] < 0:
        raise ConfigError(f"keyframe_wait_timeout must be 0 or more seconds, got {values['keyframe_wait_timeout']}")
    if not 0.0 <= values['horizon_ratio'] <= 1.0:
        raise ConfigError(f"horizon_ratio must be in [0, 1], got {values['horizon_ratio']}")
    tracking_config(values)


class TrackerNode(Node):
    """Keyframe groups + images in, one tracked GroupArray per image out."""

    def __init__(self) -> None:
        super().__init__('tracker_node')
        self._values = declare_parameter_table(self, PARAMETERS)
        validate_values(self._values)
        watch_parameters(self, self._values, _STARTUP_ONLY, validate_values, self._after_set_parameters)
        self._tracker = GroupTracker(tracking_config(self._values))
        self._ground = ground_ros.attach(self)  # CameraInfo + mounting -> GroundPoint fields (ros/ground.py)
        self._pedestrians: OrderedDict[float, list[Pedestrian]] = OrderedDict()
        self._groups_waiting: OrderedDict[float, tuple[list[Group], str]] = OrderedDict()
        self._pending_since: tuple[int, float] | None = None
        self.dropped_images = 0

        v = self._values
        self._image_topic, _ = subscribe_images(self, v, self._on_image)
        self.create_subscription(GroupArray, v['keyframe_groups_topic'], self._on_keyframe_groups, 10)
        self.create_subscription(PedestrianArray, v['pedestrians_topic'], self._on_pedestrians, 10)
        self._pub = self.create_publisher(GroupArray, v['output_topic'], int(v['output_qos_depth']))
        self._debug_pub = self.create_publisher(Image, f"{v['output_topic'].rstrip('/')}/debug_image",
                                                qos_profile_sensor_data)
        self.create_timer(0.05, self._check_wait)
        self._started = time.monotonic()
        self._frames_seen = 0
        self.create_timer(1.0, self._check_input)
        self.get_logger().info(
            f"tracking {v['tracker']} (scale {v['scale']}, threads {v['threads']}) on {self._image_topic} "
            f"with groups from {v['keyframe_groups_topic']}, publishing {v['output_topic']}")

    # ------------------------------------------------------------------ parameters

    def _after_set_parameters(self, params: list[Parameter]) -> None:
        self._publish(self._tracker.reconfigure(tracking_config(self._values)))

    # ------------------------------------------------------------------ callbacks

    def _check_input(self) -> None:
        """Warn (throttled) while no image has come and no publisher is on the image topic."""
        if self._frames_seen == 0 and time.monotonic() - self._started > 3.0 \
                and self.count_publishers(self._image_topic) == 0:
            self.get_logger().warning(f'no publisher on {self._image_topic}; check image_topic and input_type',
                                      throttle_duration_sec=10.0)

    def _on_image(self, msg: Image | CompressedImage) -> None:
        self._frames_seen += 1
        try:
            image = image_from_msg(msg)
        except ImageDecodeError as exc:
            self.dropped_images += 1
            self.get_logger().warning(f'dropped an image ({self.dropped_images} so far): {exc}',
                                      throttle_duration_sec=5.0)
            return
        tag = (msg.header, image) if self._values['publish_debug_image'] else (msg.header, None)
        try:
            out = self._tracker.on_frame(stamp_to_sec(msg.header), image, tag=tag)
        except TrackingError as exc:
            self.dropped_images += 1
            self.get_logger().warning(f'dropped an image ({self.dropped_images} so far): {exc}',
                                      throttle_duration_sec=5.0)
            return
        self._publish(out)

    def _on_pedestrians(self, msg: PedestrianArray) -> None:
        if not self._values['track_individuals']:
            return
        stamp = stamp_to_sec(msg.header)
        self._pedestrians[stamp] = frame_from_msg(msg).pedestrians
        while len(self._pedestrians) > _KEEP_PEDESTRIANS:
            self._pedestrians.popitem(last=False)
        waiting = self._groups_waiting.pop(stamp, None)
        if waiting is not None:
            self._apply_groups(stamp, *waiting)

    def _on_keyframe_groups(self, msg: GroupArray) -> None:
        stamp = stamp_to_sec(msg.header)
        groups = groups_from_msg(msg)
        if self._values['track_individuals'] and stamp not in self._pedestrians:
            self._groups_waiting[stamp] = (groups, msg.method)  # the pedestrians are on their way
            while len(self._groups_waiting) > _KEEP_PEDESTRIANS:
                self._groups_waiting.popitem(last=False)
            return
        self._apply_groups(stamp, groups, msg.method)

    def _apply_groups(self, stamp: float, groups: list[Group], method: str) -> None:
        peds = self._pedestrians.get(stamp) if self._values['track_individuals'] else None
        try:
            out = self._tracker.on_keyframe_groups(stamp, groups, method, pedestrians=peds)
        except TrackingError as exc:
            self.get_logger().warning(f'ignored keyframe groups at {stamp:.3f}: {exc}', throttle_duration_sec=5.0)
            return
        self._publish(out)

    def _check_wait(self) -> None:
        """Give up waiting for a keyframe's groups after keyframe_wait_timeout seconds (wall clock)."""
        pending = self._tracker.pending_index
        if pending is None:
            self._pending_since = None
            return
        now = time.monotonic()
        if self._pending_since is None or self._pending_since[0] != pending:
            self._pending_since = (pending, now)
            return
        timeout = float(self._values['keyframe_wait_timeout'])
        if timeout > 0 and now - self._pending_since[1] >= timeout:
            self.get_logger().warning(
                f'no groups for keyframe {pending} after {timeout} s: tracking its frames with the previous groups',
                throttle_duration_sec=5.0)
            self._pending_since = None
            self._publish(self._tracker.release_pending())

    # ------------------------------------------------------------------ output

    def _publish(self, frames: list[TrackedFrame]) -> None:
        for frame in frames:
            header, image = frame.tag if frame.tag is not None else (Header(), None)
            msg = tracked_frame_to_msg(frame, header)
            self._ground.fill_groups_from_boxes(msg, stamp_to_sec(header))
            self._pub.publish(msg)
            if image is not None and self._values['publish_debug_image']:
                caption = f"{frame.method or '?'} {'keyframe' if frame.keyframe else 'tracked'} #{frame.index}"
                annotated = draw_groups(image, frame.groups, horizon_ratio=float(self._values['horizon_ratio']),
                                        lost_ids=frame.lost_ids, caption=caption)
                self._debug_pub.publish(image_to_msg(annotated, header))

    def finish(self) -> None:
        """At shutdown (``run_node``): the frames still held for a keyframe's groups are tracked with the
        previous groups and published, so that every image received gets its message."""
        self._publish(self._tracker.release_pending())

    def destroy_node(self) -> None:
        """Stop the tracker threads, then the node."""
        self._tracker.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Run the tracker node until shut down."""
    run_node('tracker_node', TrackerNode, args)


if __name__ == '__main__':
    main()
