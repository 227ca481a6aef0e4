"""Grouping node: keyframe pedestrians in, keyframe groups out.

Subscribes ``input_topic`` (default ``pedestrians``, ``zone_group_msgs/PedestrianArray``; with ``input_format``
``vision_msgs`` a ``vision_msgs/Detection2DArray`` of any detector, converted by
:func:`~zone_group_ros.ros.conversions.detections_to_msg`) and publishes one
``zone_group_msgs/GroupArray`` on ``output_topic`` (default ``keyframe_groups``) for every message received: the
header copied from the input, ``method`` set, ``keyframe`` true, the image size of the input (or of the
``image_width`` / ``image_height`` parameters when the input has none) and one group per cluster found by
:func:`zone_group_ros.grouping.groups.group_frame`. No pedestrians (or none left after filtering) gives an empty
array, never silence. The tracker node subscribes this topic and publishes ``pedestrian_groups`` every frame.

Malformed pedestrians (NaN or infinite coordinates, non-positive sizes) are dropped from their message with a
throttled warning and counted; the rest of the message is grouped. A message that cannot be grouped (image size
needed but unknown) is answered with an empty array and a throttled warning, and counted. Anything else a
callback meets is caught by :func:`~zone_group_ros.ros.node_base.guard` (logged, counted as
``callback_errors`` in ``/diagnostics``); the node goes on with the next message.

Method ``temporal`` (:mod:`zone_group_ros.grouping.temporal`) keeps state across messages: pedestrian tracks and
pair evidence. Its group ids persist (``GroupArray.persistent_ids`` true, which the tracker keeps), and the
pedestrians it saw are published on ``pedestrians_output_topic`` (default ``tracked_pedestrians``) with their
``track_id`` and foot-point velocity (px/s); for the other methods that topic carries the input pedestrians with
``track_id`` -1. Keyframe times are the header stamps. The state is reset by any accepted parameter change (set
``reset`` to reset without changing anything else) and, with a warning, by a stamp earlier than the previous one
(a replay restarting). A message with the same stamp as the previous one adds no evidence.

Every grouping parameter of :class:`~zone_group_ros.grouping.groups.GroupingParams` is a ROS parameter of the same
name, with the same default (doubles also take integers); changes are validated as a whole and a bad value is
refused with the reason.
``/diagnostics`` carries message and drop counts and the grouping latency about once per ``diagnostics_period``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Header
from zone_group_msgs.msg import GroupArray, PedestrianArray

from zone_group_ros.errors import ZoneGroupError
from zone_group_ros.grouping.filtering import split_valid
from zone_group_ros.grouping.groups import TEMPORAL, GroupingParams, group_frame
from zone_group_ros.grouping.parameters import GROUPING_PARAMETERS
from zone_group_ros.grouping.temporal import TemporalGrouper
from zone_group_ros.ros import ground as ground_ros
from zone_group_ros.ros.conversions import (
    detection_array_type,
    detections_to_msg,
    frame_from_msg,
    groups_to_msg,
    predicted_pedestrians_to_msg,
    stamp_to_sec,
    tracked_pedestrians_to_msg,
)
from zone_group_ros.ros.node_base import (
    QOS_OVERRIDES,
    callback_errors,
    check_parameter_change,
    declare_parameter_table,
    guard,
    run_node,
    status_level,
    throttled,
)
from zone_group_ros.sensors.watchdog import Watchdog
from zone_group_ros.settings.spec import ParamSpec, ParamTable, seconds

PEDESTRIAN_ARRAY = 'pedestrian_array'
VISION_MSGS = 'vision_msgs'
#: Node-only parameters, read at start-up (the grouping ones are GROUPING_PARAMETERS, GroupingParams' spec).
NODE_PARAMETERS = ParamTable((
    ParamSpec('input_topic', 'pedestrians', 'keyframe pedestrians (zone_group_msgs/PedestrianArray, or '
              'vision_msgs/Detection2DArray with input_format vision_msgs); read at start-up', read_only=True),
    ParamSpec('input_format', PEDESTRIAN_ARRAY, 'what input_topic carries: pedestrian_array (zone_group_msgs/'
              'PedestrianArray) or vision_msgs (vision_msgs/Detection2DArray of any detector: the hypothesis of a '
              'class in pedestrian_classes with the highest score gives class and score; set image_width / '
              'image_height, which Detection2DArray does not carry); read at start-up',
              choices=(PEDESTRIAN_ARRAY, VISION_MSGS), read_only=True),
    ParamSpec('output_topic', 'keyframe_groups', 'keyframe groups (zone_group_msgs/GroupArray); read at start-up',
              read_only=True),
    ParamSpec('pedestrians_output_topic', 'tracked_pedestrians', 'the grouped pedestrians with track ids, '
              'velocities and ground points (zone_group_msgs/PedestrianArray), one per input; read at start-up',
              read_only=True),
    ParamSpec('qos_depth', 10, 'queue depth of the reliable subscription and publisher, >= 1; read at start-up',
              minimum=1, read_only=True),
    seconds('diagnostics_period', 1.0, 'seconds between /diagnostics messages, in (0, 1e6]; read at start-up',
            read_only=True),
))
#: Set to any value to reset the temporal state (a trigger: its value means nothing).
RESET_PARAMETER = ParamTable((
    ParamSpec('reset', False, 'set (to any value) to reset the temporal state: tracks, pair evidence, group ids'),
))
#: Everything the grouping node declares itself (the camera parameters, ros/ground.py, come beside them).
PARAMETERS: ParamTable = GROUPING_PARAMETERS + NODE_PARAMETERS + RESET_PARAMETER
_WARN_PERIOD = 5.0  # seconds between repeated warnings of one kind
#: After a message with (or a keyframe dropping the tracks of) at least this many pedestrians the freed heap is
#: given back to the system (_trim_heap).
_TRIM_ABOVE = 500


def _trim_heap() -> None:
    """Give the freed heap back to the system (glibc ``malloc_trim``; nothing elsewhere). After a crowd message
    the grouping's arrays are freed, but glibc, which raises its mmap threshold once big blocks are freed, keeps
    them in the process: a 2000-person message left 80 MB resident for good without this."""
    try:
        import ctypes

        ctypes.CDLL('libc.so.6').malloc_trim(0)
    except (OSError, AttributeError):
        pass


class GroupingNode(Node):
    """PedestrianArray in, GroupArray out, one for one."""

    def __init__(self) -> None:
        super().__init__('grouping_node')
        self._params = GroupingParams.from_mapping(declare_parameter_table(self, GROUPING_PARAMETERS))
        node_values = declare_parameter_table(self, NODE_PARAMETERS + RESET_PARAMETER)
        self._ground = ground_ros.attach(self)  # CameraInfo + mounting -> GroundPoint fields (ros/ground.py)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)

        self.messages_in = 0
        self.messages_out = 0
        self.dropped_pedestrians = 0
        self.dropped_detections = 0  # input_format vision_msgs: detections left out of the conversion
        self.failed_messages = 0
        self._groups_last = 0
        self._latency_last_ms = 0.0
        self._latency_total_ms = 0.0
        self._problems_since_report = 0
        self.callback_errors = callback_errors(self)  # shared with ros/ground.py's guards
        self.resets = 0
        self._temporal = TemporalGrouper(self._params)
        self._fresh = True   # nothing since the last reset
        self._watchdog = Watchdog(time.monotonic())  # keyframe pedestrians: judged once they came (sensors/watchdog.py)
        self._watchdog.watch('pedestrians', required=False)
        self._without_camera_reported = 0

        depth = int(node_values['qos_depth'])
        self._input_topic = str(node_values['input_topic'])
        self._pub = self.create_publisher(GroupArray, str(node_values['output_topic']), depth,
                                          qos_overriding_options=QOS_OVERRIDES)
        self._ped_pub = self.create_publisher(PedestrianArray, str(node_values['pedestrians_output_topic']), depth,
                                              qos_overriding_options=QOS_OVERRIDES)
        self._input_format = str(node_values['input_format'])
        input_type, on_input = PedestrianArray, self._on_pedestrians
        if self._input_format == VISION_MSGS:
            input_type, on_input = detection_array_type(), self._on_detections
        input_sub = self.create_subscription(input_type, self._input_topic, guard(self, 'pedestrians')(on_input),
                                             depth, qos_overriding_options=QOS_OVERRIDES)
        self._input_topic = input_sub.topic_name  # resolved: namespace and remapping applied
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(float(node_values['diagnostics_period']),
                          guard(self, 'diagnostics')(self._report))
        self.get_logger().info(f"grouping {self._input_topic} with {self._params.method}, publishing "
                               f"{self._pub.topic_name}")

    # ------------------------------------------------------------------ parameters

    def _candidate(self, params: list[Parameter]) -> GroupingParams:
        changes = {p.name: p.value for p in params if p.name in GROUPING_PARAMETERS}
        return GroupingParams.from_mapping(changes, base=self._params)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        mine = [p for p in params if p.name in GROUPING_PARAMETERS]
        return check_parameter_change(mine, self._params.to_dict(), GROUPING_PARAMETERS)

    def _after_set_parameters(self, params: list[Parameter]) -> None:
        if not any(p.name in GROUPING_PARAMETERS or p.name in RESET_PARAMETER for p in params):
            return  # the camera parameters (ros/ground.py) do not touch the grouping state
        self._params = self._candidate(params)
        self._reset_state()

    def _reset_state(self) -> None:
        """Forget the temporal state (tracks, evidence, group ids); the next message starts afresh."""
        if not self._fresh:
            self.resets += 1
        self._temporal.reset(self._params)
        self._fresh = True

    # ------------------------------------------------------------------ grouping

    def _on_pedestrians(self, msg: PedestrianArray) -> None:
        """Group one message and publish its answer. Whatever fails on the way (a bug, an input nobody foresaw)
        is caught by the guard, and still answered with an empty array (one output per input)."""
        self.messages_in += 1
        self._watchdog.watch('pedestrians').on_message(stamp_to_sec(msg.header), time.monotonic())
        try:
            self._group_and_publish(msg)
        except Exception:
            self._publish_empty(msg)
            raise

    def _on_detections(self, msg: Any) -> None:
        """input_format vision_msgs: a Detection2DArray as a PedestrianArray (the detections that cannot be
        pedestrians left out, counted and warned about), then grouped like one."""
        converted, problems = detections_to_msg(msg, self._params.pedestrian_classes, self._params.image_width,
                                                self._params.image_height)
        if problems:
            self.dropped_detections += len(problems)
            self._problems_since_report += 1
            throttled(self).warning(
                f'left out {len(problems)} detection(s) of a Detection2DArray on {self._input_topic} '
                f'({self.dropped_detections} so far): {problems[0]}', throttle_duration_sec=_WARN_PERIOD)
        self._on_pedestrians(converted)

    def _publish_empty(self, msg: PedestrianArray) -> None:
        self._problems_since_report += 1
        self._groups_last = 0
        self._pub.publish(groups_to_msg((), msg.header, self._params.method, keyframe=True,
                                        image_width=msg.image_width, image_height=msg.image_height))
        self.messages_out += 1

    def _group_and_publish(self, msg: PedestrianArray) -> None:
        params = self._params
        frame, problems = split_valid(frame_from_msg(msg, index=self.messages_in))
        if problems:
            self.dropped_pedestrians += len(problems)
            self._problems_since_report += 1
            throttled(self).warning(
                f'dropped {len(problems)} malformed pedestrian(s) of a message ({self.dropped_pedestrians} so far): '
                f'{problems[0]}', throttle_duration_sec=_WARN_PERIOD)
        start = time.perf_counter()
        groups: tuple[Any, ...] = ()
        tracks: dict[int, tuple[int, float, float]] = {}   # index in frame.pedestrians -> track id, vx, vy
        kept: Any = None   # temporal: the keyframe's result (missed tracks kept in their groups)
        temporal = params.method == TEMPORAL
        estimate = self._ground.locate_pedestrians(frame.boxes_xywh())
        ground = None if estimate is None else np.where(estimate.valid[:, None], estimate.position, np.nan)
        try:
            if temporal:
                groups, tracks, kept = self._group_temporal(frame, stamp_to_sec(msg.header))
            else:
                groups = group_frame(frame, params, ground=ground).groups
        except (ZoneGroupError, ValueError) as exc:
            self.failed_messages += 1
            self._problems_since_report += 1
            throttled(self).warning(f'could not group a message ({self.failed_messages} so far), publishing no '
                                    f'groups: {exc}', throttle_duration_sec=_WARN_PERIOD)
        self._latency_last_ms = (time.perf_counter() - start) * 1e3
        self._latency_total_ms += self._latency_last_ms
        self._groups_last = len(groups)
        out = groups_to_msg(groups, msg.header, params.method, keyframe=True,
                            image_width=msg.image_width or params.image_width,
                            image_height=msg.image_height or params.image_height, persistent_ids=temporal)
        self._ground.fill_groups_from_members(out, frame.ids(), estimate)
        if kept is not None and kept.predicted_members:   # tracks through misses
            for g in out.groups:
                g.predicted_member_ids = [int(m) for m in kept.predicted_members.get(int(g.id), ())]
        self._pub.publish(out)
        located = tracked_pedestrians_to_msg(frame, msg.header, tracks)  # frame order = estimate order
        self._ground.fill_pedestrians(located, estimate)
        if kept is not None:
            located.pedestrians.extend(predicted_pedestrians_to_msg(kept.missed))   # after the estimate's rows
        self._ped_pub.publish(located)
        self.messages_out += 1
        if len(frame.pedestrians) >= _TRIM_ABOVE or (kept is not None and len(kept.association.dropped) >= _TRIM_ABOVE):
            _trim_heap()   # a crowd came, or its tracks were just dropped

    def _group_temporal(self, frame: Any, stamp: float) -> tuple[tuple[Any, ...], dict[int, tuple[int, float, float]],
                                                                  Any]:
        """One keyframe of the temporal grouping (groups, tracks, the result); resets (with a warning) when the
        stamp goes back."""
        last = self._temporal.last_time
        if last is not None and stamp < last:
            self.get_logger().warning(f'stamp went back from {last:.3f} to {stamp:.3f} s (replay restarted?): '
                                      'temporal grouping state reset')
            self._problems_since_report += 1
            self._reset_state()
        self._fresh = False
        result = self._temporal.update(frame, stamp)
        kept = result.grouping.pedestrians
        index = {id(p): i for i, p in enumerate(frame.pedestrians)}
        assoc = result.association
        tracks = {index[id(p)]: (int(assoc.track_ids[k]), float(assoc.velocities[k, 0]), float(assoc.velocities[k, 1]))
                  for k, p in enumerate(kept)}
        return result.grouping.groups, tracks, result

    # ------------------------------------------------------------------ diagnostics

    def _report(self) -> None:
        mean = self._latency_total_ms / self.messages_in if self.messages_in else 0.0
        values = {
            'method': self._params.method,
            'input_topic': self._input_topic,
            'messages_in': str(self.messages_in),
            'messages_out': str(self.messages_out),
            'dropped_pedestrians': str(self.dropped_pedestrians),
            'input_format': self._input_format,
            'dropped_detections': str(self.dropped_detections),
            'failed_messages': str(self.failed_messages),
            'temporal_resets': str(self.resets),
            'temporal_tracks': str(len(self._temporal.associator.tracks)),
            'groups_last_message': str(self._groups_last),
            'grouping_latency_ms_last': f'{self._latency_last_ms:.3f}',
            'grouping_latency_ms_mean': f'{mean:.3f}',
            **self.callback_errors.values(),
            'bad_camera_infos': str(self._ground.bad_camera_infos),
            'messages_without_camera': str(self._ground.invalid_messages),
            'mounting_from_parameters': str(self._ground.tf_fallbacks),  # messages with no TF transform (fallback)
        }
        problems, self._problems_since_report = self._problems_since_report, 0
        now = time.monotonic()
        values.update(self._watchdog.values(now))
        level, watch = self._watchdog.check(now)
        texts = [f'{problems} message(s) with malformed or ungroupable input'] if problems else []
        without = self._ground.invalid_messages - self._without_camera_reported
        self._without_camera_reported = self._ground.invalid_messages
        texts += [f'{without} message(s) without CameraInfo: ground positions invalid'] if without > 0 else []
        texts += [w.text for w in watch]
        status = DiagnosticStatus(
            level=status_level(max(level, 1 if texts else 0)),
            name=f'{self.get_fully_qualified_name()}: grouping', hardware_id=self._input_topic,
            message='; '.join(texts) if texts else 'ok',
            values=[KeyValue(key=k, value=v) for k, v in values.items()])
        self._diag_pub.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()),
                                               status=[status]))


def main(args: list[str] | None = None) -> None:
    """Run the grouping node until shut down."""
    run_node('grouping_node', GroupingNode, args)


if __name__ == '__main__':
    main()
