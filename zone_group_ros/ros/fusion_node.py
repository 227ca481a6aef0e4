"""Fusion node: the groups of N namespaced pipelines fused around the vehicle (issue 18, item 5).

Subscribes ``<camera>/<groups_topic>`` (GroupArray, default ``/cam1/pedestrian_groups`` and
``/cam2/pedestrian_groups``) for every namespace in ``cameras``, brings every group's ground point from its
message's ``ground_frame_id`` (or, when empty, the header's optical frame) into ``vehicle_frame`` through
``/tf_static`` / ``/tf`` (``ros/tf.py``), gathers the messages of one time step (``fusion/steps.py``: stamps
within ``sync_tolerance``), merges the same group seen by several cameras and keeps fused ids
(``fusion/fuse.py``), and publishes per step:

* ``output_topic`` (default ``/pedestrian_groups_fused``, GroupArray): header frame and ``ground_frame_id`` =
  ``vehicle_frame``, stamp = the step's first stamp, method ``fused``; per group the fused ground point, its
  velocity (mean of the sources' known ones), extent, and ``source_cameras`` / ``source_group_ids`` (index by
  index); ``member_ids`` are those of the source with the most members (the pipelines' ids are separate id
  spaces); ``box`` is left empty (the fused group lives on the ground, not in one image); ``source`` is DETECTED
  if any source was, else TRACKED, else COASTED; ``age_frames`` counts steps;
* ``markers_topic`` (default ``/pedestrian_groups_fused/markers``, MarkerArray): as the markers node draws them.

Bad input is warned about (throttled), counted in ``/diagnostics`` and skipped, and the node goes on: a camera
whose ground frame has no transform to ``vehicle_frame`` (its groups are left out of the step), a transform
that jumps (held back, ``fusion/frames.py``), a camera namespace that sends nothing for ``camera_timeout``
seconds (not waited for; a camera not heard from yet is waited for that long after the first message of any
camera), a message older than the steps handed out (late). Every callback and timer is
guarded (``node_base.guard``).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray
from zone_group_msgs.msg import Group, GroupArray

from zone_group_ros.errors import ZoneGroupError
from zone_group_ros.fusion.frames import TransformBuffer
from zone_group_ros.fusion.fuse import CameraGroup, FusedGroup, FusionParams, GroupFuser
from zone_group_ros.fusion.steps import Step, StepCollector
from zone_group_ros.ros.markers_node import group_markers
from zone_group_ros.ros.node_base import callback_errors, declare_parameter_table, guard, run_node, throttled
from zone_group_ros.ros.tf import TfListener
from zone_group_ros.settings.spec import ParamSpec, ParamTable, seconds, validate

PARAMETERS = ParamTable((
    ParamSpec('cameras', ('/cam1', '/cam2'), 'namespaces of the camera pipelines to fuse, in merge order; read at '
              'start-up', kind='string_array', read_only=True),
    ParamSpec('groups_topic', 'pedestrian_groups', "each pipeline's groups (GroupArray), under its namespace; read "
              'at start-up', read_only=True),
    ParamSpec('output_topic', '/pedestrian_groups_fused', 'fused groups (GroupArray in vehicle_frame); read at '
              'start-up', read_only=True),
    ParamSpec('markers_topic', '/pedestrian_groups_fused/markers', 'RViz markers of the fused groups '
              '(visualization_msgs/MarkerArray); read at start-up', read_only=True),
    ParamSpec('vehicle_frame', 'base_link', 'frame of the fused output; every ground point is brought into it '
              'through /tf_static and /tf; read at start-up', read_only=True),
    ParamSpec('merge_distance', 1.5, 'two cameras\' groups further apart on the ground never merge, metres, > 0',
              minimum=0.0, exclusive_minimum=True),
    ParamSpec('merge_sigmas', 1.0, 'the merge distance grows by this many combined one-sigma errors of the two '
              'ground points (far groups are less certain), >= 0', minimum=0.0),
    ParamSpec('size_weight', 0.5, 'metres of merge cost per unit of relative member-count difference, >= 0',
              minimum=0.0),
    ParamSpec('id_distance', 2.0, 'a fused group with no source in common with the previous step keeps the id of '
              'the nearest previous group within this distance, metres, > 0', minimum=0.0, exclusive_minimum=True),
    ParamSpec('max_missed_steps', 5, 'steps a fused group is remembered unseen (for its id), >= 0', minimum=0),
    ParamSpec('edge_weight', 0.2, 'weight in (0, 1] of a group whose box touches its image border in the fused '
              'position (its foot line may be cut off)', minimum=0.0, maximum=1.0, exclusive_minimum=True),
    seconds('sync_tolerance', 0.02, 'messages of the cameras whose stamps differ by at most this are one time '
            'step, seconds, in [0, 1e6]', zero_ok=True),
    seconds('max_wait', 0.5, 'a time step is published at the latest this long after its first message, seconds, '
            'in (0, 1e6]'),
    seconds('camera_timeout', 3.0, 'a camera silent this long is warned about (does its namespace exist?) and not '
            'waited for, seconds, in (0, 1e6]'),
    ParamSpec('max_jump_m', 0.5, 'a /tf transform moving more than this from the previous one is held back until '
              'confirmed, metres, > 0', minimum=0.0, exclusive_minimum=True),
    ParamSpec('max_jump_deg', 10.0, 'the same for rotation, degrees, > 0', minimum=0.0, exclusive_minimum=True),
))
#: seconds between flushes of waiting steps / camera checks, and between /diagnostics messages
TICK, DIAGNOSTICS_PERIOD = 0.05, 1.0
_WARN = 5.0


def validate_values(values: dict[str, Any]) -> dict[str, Any]:
    """The node's parameter values checked and converted; raises ConfigError naming the first bad one."""
    return validate(PARAMETERS, values)


def _topic(camera: str, name: str) -> str:
    return name if name.startswith('/') else f"{camera.rstrip('/')}/{name}"


def _touches_border(msg: GroupArray, g: Group, margin: float = 2.0) -> bool:
    b = g.box
    if b.x <= margin or b.y <= margin:
        return True
    return (msg.image_width > 0 and b.x + b.width >= msg.image_width - margin) or \
        (msg.image_height > 0 and b.y + b.height >= msg.image_height - margin)


class FusionNode(Node):
    """N cameras' GroupArrays in, one fused GroupArray (vehicle frame) + markers per time step out."""

    def __init__(self) -> None:
        super().__init__('fusion_node')
        v = self._values = declare_parameter_table(self, PARAMETERS)  # validated; all read at start-up
        self.cameras = [str(c) for c in v['cameras']]
        if not self.cameras or len(set(self.cameras)) != len(self.cameras):
            raise ZoneGroupError(f'cameras must name distinct namespaces, got {self.cameras}')
        buffer = TransformBuffer(float(v['max_jump_m']), float(v['max_jump_deg']))
        self.tf = TfListener(self, buffer)
        self.fuser = GroupFuser(self.cameras, FusionParams(float(v['merge_distance']), float(v['size_weight']),
                                                           float(v['id_distance']), int(v['max_missed_steps']),
                                                           float(v['merge_sigmas'])))
        self.steps: StepCollector[GroupArray] = StepCollector(float(v['sync_tolerance']), float(v['max_wait']))
        self.callback_errors = callback_errors(self)
        self.counts = {'messages_in': 0, 'steps_out': 0, 'no_transform': 0, 'silent_camera_warnings': 0,
                       'bad_groups': 0}
        self._started = time.monotonic()
        self._last_seen: dict[str, float] = {}
        self._warned: dict[str, float] = {}
        self._first: float | None = None  # the first message of any camera: a camera's silence counts from then
        self._shown: set[int] = set()
        self._pub = self.create_publisher(GroupArray, str(v['output_topic']), 10)
        self._markers_pub = self.create_publisher(MarkerArray, str(v['markers_topic']), 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.topics = [_topic(c, str(v['groups_topic'])) for c in self.cameras]
        for camera, topic in zip(self.cameras, self.topics, strict=True):
            self.create_subscription(GroupArray, topic, guard(self, f'groups{camera}')(self._handler(camera)), 30)
        self.create_timer(TICK, guard(self, 'tick')(self._tick))
        self.create_timer(DIAGNOSTICS_PERIOD, guard(self, 'diagnostics')(self._report))
        self.get_logger().info(f"fusing {', '.join(self.topics)} in {v['vehicle_frame']} on {v['output_topic']}")

    def _handler(self, camera: str) -> Any:
        def on_groups(msg: GroupArray) -> None:
            now = time.monotonic()
            self.counts['messages_in'] += 1
            self._last_seen[camera] = now
            if self._first is None:
                self._first = now
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            if not self.steps.add(camera, stamp, msg, now):
                throttled(self).warning(f'late message from {camera} (stamp {stamp:.3f}) dropped '
                                        f'({self.steps.late} so far)', throttle_duration_sec=_WARN)
            self._flush(now)
        return on_groups

    def _alive(self, now: float) -> list[str]:
        timeout = float(self._values['camera_timeout'])
        return [c for c in self.cameras if now - self._last_seen.get(c, self._first or self._started) < timeout]

    def _tick(self) -> None:
        now = time.monotonic()
        self._flush(now)
        timeout = float(self._values['camera_timeout'])
        for camera, topic in zip(self.cameras, self.topics, strict=True):
            silent = now - self._last_seen.get(camera, self._first or self._started)
            if silent >= timeout and now - self._warned.get(camera, -_WARN) >= _WARN:  # throttled per camera
                self._warned[camera] = now
                self.counts['silent_camera_warnings'] += 1
                self.get_logger().warning(
                    f'no GroupArray on {topic} for {silent:.1f} s (does the namespace {camera} exist? is its '
                    f'pipeline running?): fusing without it')

    def _flush(self, now: float) -> None:
        for step in self.steps.ready(self._alive(now), now):
            self._publish(step)

    def _camera_groups(self, camera: str, msg: GroupArray) -> list[CameraGroup]:
        """One camera's groups with a valid ground point, in the vehicle frame ([] without a transform)."""
        frame = (msg.ground_frame_id or msg.header.frame_id).lstrip('/')
        vehicle = str(self._values['vehicle_frame'])
        try:
            transform = self.tf.buffer.lookup(vehicle, frame)
        except ZoneGroupError as exc:
            self.counts['no_transform'] += 1
            throttled(self).warning(f'{camera}: {exc}; its groups are left out ({self.counts["no_transform"]} '
                                    'messages so far)', throttle_duration_sec=_WARN)
            return []
        out = []
        for index, g in enumerate(msg.groups):
            if not g.ground.valid:
                continue
            p = g.ground.position
            numbers = [p.x, p.y, p.z, g.ground.sigma_range, g.ground.sigma_lateral, g.extent_radius]
            if not all(math.isfinite(float(v)) for v in numbers):  # another publisher's NaN / inf would poison
                self.counts['bad_groups'] += 1                       # the whole step's assignment
                throttled(self).warning(f'{camera}: group {g.id} has a non-finite ground point, sigma or extent; '
                                        f'left out ({self.counts["bad_groups"]} so far)', throttle_duration_sec=_WARN)
                continue
            pos = transform.apply([p.x, p.y, p.z])[0]
            vel = None
            if g.ground.velocity_valid:
                w = g.ground.velocity
                vel = transform.apply_vectors([w.x, w.y, w.z])[0]
            sigma = max(abs(float(g.ground.sigma_range)), abs(float(g.ground.sigma_lateral)), 0.05)
            weight = float(self._values['edge_weight']) if _touches_border(msg, g) else 1.0
            out.append(CameraGroup(camera, int(g.id), pos, max(len(g.member_ids), 1), float(g.extent_radius), sigma,
                                   weight, vel, index))
        return out

    def _publish(self, step: Step[GroupArray]) -> None:
        groups = [g for camera, msg in step.items.items() for g in self._camera_groups(camera, msg)]
        fused = self.fuser.fuse(groups, step.stamp)
        first = min(step.items.values(), key=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
        vehicle = str(self._values['vehicle_frame'])
        out = GroupArray(method='fused', ground_frame_id=vehicle, persistent_ids=True,
                         keyframe=any(m.keyframe for m in step.items.values()),
                         state=min(m.state for m in step.items.values()),
                         keyframe_age_sec=min(m.keyframe_age_sec for m in step.items.values()))
        out.header.stamp = first.header.stamp
        out.header.frame_id = vehicle
        out.groups = [self._group(f, step) for f in fused]
        self._pub.publish(out)
        markers, self._shown = group_markers(out, self._shown, 1.8)
        if markers.markers:
            self._markers_pub.publish(markers)
        self.counts['steps_out'] += 1

    def _group(self, f: FusedGroup, step: Step[GroupArray]) -> Group:
        g = Group(id=int(f.id), zone=-1, age_frames=int(f.age_steps), extent_radius=float(f.extent_radius))
        stamp = step.stamp
        g.age_sec = float(max(stamp - f.first_stamp, 0.0))
        sources = [step.items[s.camera].groups[s.index] for s in f.sources]
        richest = max(sources, key=lambda s: len(s.member_ids))
        g.member_ids = list(richest.member_ids)
        g.predicted_member_ids = list(richest.predicted_member_ids)
        kinds = {int(s.source) for s in sources}
        g.source = min(kinds)  # DETECTED (0) < TRACKED (1) < COASTED (2)
        g.coasted_frames = min(int(s.coasted_frames) for s in sources)
        g.ground.valid = True
        g.ground.position.x, g.ground.position.y, g.ground.position.z = (float(c) for c in f.position)
        g.ground.sigma_range = g.ground.sigma_lateral = f.sigma
        vel = f.velocity
        if vel is not None and np.all(np.isfinite(vel)):
            g.ground.velocity_valid = True
            g.ground.velocity.x, g.ground.velocity.y, g.ground.velocity.z = (float(c) for c in vel)
        g.source_cameras = [s.camera for s in f.sources]
        g.source_group_ids = [int(s.group_id) for s in f.sources]
        return g

    def _report(self) -> None:
        now = time.monotonic()
        alive = set(self._alive(now))
        values = {**{k: str(n) for k, n in self.counts.items()}, 'late_messages': str(self.steps.late),
                  'cameras_silent': ' '.join(c for c in self.cameras if c not in alive),
                  **self.tf.counters(), **self.callback_errors.values()}
        new_errors = self.callback_errors.new_since_last_report()
        problems = [c for c in self.cameras if c not in alive]
        level = DiagnosticStatus.WARN if new_errors or problems else DiagnosticStatus.OK
        message = 'ok' if level == DiagnosticStatus.OK else \
            f'silent: {" ".join(problems) or "none"}; {new_errors} callback error(s) (see the log)'
        status = DiagnosticStatus(level=level, name=f'{self.get_name()}: fusion', hardware_id=str(self._values[
            'output_topic']), message=message, values=[KeyValue(key=k, value=val) for k, val in values.items()])
        self._diag_pub.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()),
                                               status=[status]))


def main(args: list[str] | None = None) -> None:
    """Run the fusion node until shut down."""
    run_node('fusion_node', FusionNode, args)


if __name__ == '__main__':
    main()
