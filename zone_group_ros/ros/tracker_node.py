"""Tracker node: follow the keyframe groups through every image and publish them on /pedestrian_groups.

Subscribes the camera images and the grouping node's ``/keyframe_groups`` (and ``/pedestrians`` in
``track_individuals`` mode); publishes one ``zone_group_msgs/GroupArray`` on ``/pedestrian_groups`` for every
image (header = the image's), with stable group ids, optionally an annotated debug image, and ``/diagnostics``.
The tracking itself and the hold-back policy are in ``zone_group_ros.tracking.group_tracker``.

Threads: the ROS callbacks only queue the messages (no decoding), so that DDS queues never back up; one worker
thread takes them in arrival order, decodes and tracks. That makes the lag measurable (time in the node's own
queue) and the overload policy possible (docs/tracker.md, "Overload"): with a latency budget ``max_latency``,
frames held for a keyframe's groups wait at most half of it, and a frame that already waited more than half of
it is coasted (published at once with the last known boxes, source COASTED, not decoded) or, with
``overload_policy: drop``, skipped and counted. Every image gets exactly one message or is counted as skipped.
The queue and those decisions are ROS-free, in ``zone_group_ros.tracking.overload``; this node asks and acts.
Every callback, timer and the worker's handling of one event are guarded (``node_base.guarded``): an unexpected
exception is logged and counted in ``/diagnostics`` (``callback_errors``), and the node goes on.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict, deque
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CompressedImage, Image
from std_msgs.msg import Header
from zone_group_msgs.msg import GroupArray, PedestrianArray

from zone_group_ros.errors import ImageDecodeError, TrackingError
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
    QOS_OVERRIDES,
    CallbackErrors,
    callback_errors,
    declare_parameter_table,
    guard,
    image_input_parameters,
    message_loss,
    run_node,
    status_level,
    subscribe_images,
    throttled,
    watch_parameters,
)
from zone_group_ros.sensors.images import decode_compressed_reduced, jpeg_size, reduction_for_scale
from zone_group_ros.sensors.watchdog import Watchdog
from zone_group_ros.settings.spec import ParamSpec, ParamTable, seconds, validate
from zone_group_ros.tracking.config import TRACKING_PARAMETERS
from zone_group_ros.tracking.draw import draw_groups
from zone_group_ros.tracking.group_tracker import GroupTracker, TrackedFrame, TrackingConfig
from zone_group_ros.tracking.live import LiveOutput
from zone_group_ros.tracking.overload import Action, ArrivalQueue, LatencyBudget, OverloadConfig
from zone_group_ros.tracking.velocity import PlausibleVelocity, VelocityConfig
from zone_group_ros.types import Group, Pedestrian

_TOPICS = ParamTable((
    ParamSpec('keyframe_groups_topic', 'keyframe_groups', 'groups of the grouping node (GroupArray); read at '
              'start-up', read_only=True),
    ParamSpec('pedestrians_topic', 'pedestrians', 'keyframe pedestrians, used for the member boxes in '
              'track_individuals mode; read at start-up', read_only=True),
    ParamSpec('output_topic', 'pedestrian_groups', 'tracked groups, one GroupArray per image; read at start-up',
              read_only=True),
    ParamSpec('output_qos_depth', 100, 'output publisher queue depth (reliable, keep-last), >= 1; held frames go '
              'out in a burst, and a reliable subscriber loses any that fall out of this queue before it '
              'acknowledges them, so keep it above buffer_size; read at start-up', minimum=1, read_only=True),
))
_NODE = ParamTable((
    ParamSpec('keyframe_wait_timeout', 2.0, 'seconds to wait for a keyframe\'s groups before tracking the held '
              'frames with the previous groups, >= 0 and finite; 0 waits only for buffer_size frames (and '
              'max_latency)', minimum=0.0),
    ParamSpec('max_latency', 0.1, 'latency budget in seconds (image arrival -> /pedestrian_groups), >= 0 and '
              'finite: frames held for keyframe groups wait at most half of it, a frame that waited more than half '
              'of it in the node\'s queue is shed (overload_policy); 0: no budget (hold until the groups come, '
              'never shed: the paper\'s hold-back, for offline replays)', minimum=0.0),
    ParamSpec('overload_policy', 'coast', 'what a frame over the latency budget gets: coast (published at once with '
              'the last known boxes, source COASTED, not decoded) or drop (no message, counted as skipped; '
              'keyframes are never dropped)', choices=('coast', 'drop')),
    ParamSpec('max_queue', 60, 'images queued in the node at most; when more come, the oldest is skipped '
              '(counted), >= 1', minimum=1),
    ParamSpec('decode_reduced', True, 'decode JPEG images at the tracking scale (1/2, 1/4, 1/8; cheaper than '
              'decoding and resizing); off, or with publish_debug_image, they are decoded full size'),
    seconds('diagnostics_period', 1.0, 'seconds between /diagnostics messages, in (0, 1e6]; read at start-up',
            read_only=True),
    ParamSpec('publish_debug_image', False, 'publish an annotated image on <output_topic>/debug_image'),
    ParamSpec('horizon_ratio', 0.5, 'far-away foot line drawn on the debug image at horizon_ratio * height, in '
              '[0, 1]', minimum=0.0, maximum=1.0),
    ParamSpec('max_coast_frames', 15, 'a group whose visual tracker fails between keyframes is published COASTED '
              '(its box moved by its last image velocity) for at most this many frames, or until the next keyframe, '
              'instead of vanishing; 0: dropped at once, >= 0', minimum=0),
    ParamSpec('max_speed', 4.0, 'ground velocities faster than this, m/s, are never marked valid (a walking group is '
              'under 2 m/s), > 0 and finite; read at start-up', minimum=0.0, exclusive_minimum=True, read_only=True),
    ParamSpec('velocity_window', 1.0, 'seconds of ground positions (by stamp) that a group\'s ground velocity is '
              'fitted over (least squares; re-anchoring jumps on keyframes taken out), > 0 and finite; read at '
              'start-up', minimum=0.0, exclusive_minimum=True, read_only=True),
    ParamSpec('camera_info_required', True, 'ground positions are wanted: /diagnostics warns while no CameraInfo '
              'comes (false: image-only use, no warning); read at start-up', read_only=True),
))
#: The tracker node's own parameters: the camera input, its topics, the tracking (TrackingConfig's, with its
#: defaults) and the latency budget. The camera parameters (ros/ground.py) are declared beside them.
PARAMETERS: ParamTable = (
    image_input_parameters(30, 'image subscription queue depth (the node takes images off it at once into its own '
                           'queue, see max_queue), >= 1; read at start-up')
    + _TOPICS + TRACKING_PARAMETERS + _NODE)
_KEEP_PEDESTRIANS = 30  # keyframe pedestrian arrays (and groups waiting for them) kept, by stamp
_WARN_PERIOD = 5.0  # seconds between repeats of one warning
_LATENCIES_KEPT = 300  # output latencies kept for the /diagnostics percentiles
_COST_SMOOTHING = 0.1  # of the tracking cost estimate
_ALL_FRAMES = 1_000_000  # catch-up frames when catchup_frames is 0
_Event = tuple[str, Any]  # (kind: image, groups, pedestrians, reconfigure or finish; payload), queued by callbacks


def tracking_config(values: dict[str, Any]) -> TrackingConfig:
    """TrackingConfig from parameter values (names as in PARAMETERS); validated."""
    return TrackingConfig.from_params(values)


def validate_values(values: dict[str, Any]) -> dict[str, Any]:
    """The node's parameter values checked and converted (:func:`zone_group_ros.settings.spec.validate`); raises
    ConfigError naming the first invalid one (NaN and inf are invalid everywhere)."""
    return validate(PARAMETERS, values)


def overload_config(values: dict[str, Any]) -> OverloadConfig:
    """The latency budget's settings from parameter values (names as in PARAMETERS)."""
    return OverloadConfig(max_latency=float(values['max_latency']), overload_policy=values['overload_policy'],
                          max_queue=int(values['max_queue']),
                          keyframe_wait_timeout=float(values['keyframe_wait_timeout']),
                          catchup_frames=int(values['catchup_frames']))


class _Counters:
    """What the node did with its input (the /diagnostics values)."""

    def __init__(self, errors: CallbackErrors, queue: ArrivalQueue[_Event]) -> None:
        self.received = 0  # images the callback got
        self.published = 0  # /pedestrian_groups messages
        self.shed = 0  # dropped by overload_policy drop
        self.dropped_images = 0  # undecodable or refused images
        self.time_resets = 0
        self.ignored_groups = 0  # keyframe GroupArrays refused
        self._errors = errors
        self._queue = queue

    @property
    def skipped_overload(self) -> int:
        """Images shed: by overload_policy drop, or the oldest when more than max_queue were queued."""
        return self.shed + self._queue.dropped

    @property
    def callback_errors(self) -> int:
        """Unexpected exceptions the guards caught (every callback, timer and worker step)."""
        return self._errors.total


class TrackerNode(Node):
    """Keyframe groups + images in, one tracked GroupArray per image out (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__('tracker_node')
        self._values = declare_parameter_table(self, PARAMETERS)  # validated
        self._ground = ground_ros.attach(self)  # CameraInfo + mounting -> GroundPoint fields (ros/ground.py)
        watch_parameters(self, self._values, PARAMETERS, self._after_set_parameters)
        self._tracker = GroupTracker(tracking_config(self._values))
        self._pedestrians: OrderedDict[float, list[Pedestrian]] = OrderedDict()
        self._groups_waiting: OrderedDict[float, tuple[list[Group], str]] = OrderedDict()
        self._queue: ArrivalQueue[_Event] = ArrivalQueue()  # callbacks -> worker (tracking/overload.py)
        self._budget = LatencyBudget(overload_config(self._values))  # the worker's overload decisions
        self.counts = _Counters(callback_errors(self), self._queue)
        self._latencies: deque[float] = deque(maxlen=_LATENCIES_KEPT)
        self._lag = 0.0
        self._track_cost = 0.0  # seconds the tracker update of one decoded frame takes (no decode), smoothed
        self._live = LiveOutput(int(self._values['max_coast_frames']))  # state, late keyframe flag, coasting
        self._ground.velocity_filter = PlausibleVelocity(VelocityConfig(
            max_speed=float(self._values['max_speed']), window=float(self._values['velocity_window'])))
        self._watch_lock = threading.Lock()  # the watchdog is fed by callbacks, read by the worker and the timer
        self._watchdog = Watchdog(time.monotonic())  # input rates, gaps, silence (sensors/watchdog.py)
        self._watchdog.watch('image')
        self._watchdog.watch('keyframe_groups', required=False)  # judged once the first ones came
        self._losses_reported = (0, 0)  # (input_gaps, messages_lost) at the last /diagnostics
        if self._values['camera_info_required']:
            self._watchdog.watch('camera_info')
            self._ground.on_camera_info = self._on_camera_info

        v = self._values
        self._image_topic, self._image_sub = subscribe_images(self, v, guard(self, 'image')(self._on_image))
        groups_sub = self.create_subscription(GroupArray, v['keyframe_groups_topic'],
                                              guard(self, 'keyframe_groups')(self._on_keyframe_groups), 10,
                                              qos_overriding_options=QOS_OVERRIDES)
        self.create_subscription(PedestrianArray, v['pedestrians_topic'],
                                 guard(self, 'pedestrians')(self._on_pedestrians), 10,
                                 qos_overriding_options=QOS_OVERRIDES)
        self._pub = self.create_publisher(GroupArray, v['output_topic'], int(v['output_qos_depth']),
                                          qos_overriding_options=QOS_OVERRIDES)
        self._debug_pub = self.create_publisher(Image, f"{v['output_topic'].rstrip('/')}/debug_image",
                                                qos_profile_sensor_data)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._started = time.monotonic()
        self.create_timer(1.0, guard(self, 'check_input')(self._check_input))
        self.create_timer(float(v['diagnostics_period']), self._report)  # guarded inside (finish() calls it too)
        self._worker = threading.Thread(target=self._work, name='tracker-worker', daemon=True)
        self._worker.start()
        self.get_logger().info(
            f"tracking {v['tracker']} (scale {v['scale']}, threads {v['threads']}, max_latency {v['max_latency']} s, "
            f"{v['overload_policy']}) on {self._image_topic} with groups from {groups_sub.topic_name}, "
            f"publishing {self._pub.topic_name}")

    @property
    def dropped_images(self) -> int:
        """Images dropped because they could not be decoded or were refused."""
        return self.counts.dropped_images

    # ------------------------------------------------------------------ ROS callbacks: queue only

    def _put(self, kind: str, payload: Any) -> None:
        self._queue.put((kind, payload), time.monotonic())

    def _after_set_parameters(self, params: list[Parameter]) -> None:
        self._put('reconfigure', tracking_config(self._values))

    def _check_input(self) -> None:
        """Warn (throttled) while no image has come and no publisher is on the image topic."""
        if self.counts.received == 0 and time.monotonic() - self._started > 3.0 \
                and self.count_publishers(self._image_topic) == 0:
            throttled(self).warning(f'no publisher on {self._image_topic}; check image_topic and input_type',
                                    throttle_duration_sec=10.0)

    def _watch(self, stream: str, stamp: float) -> int:
        with self._watch_lock:
            return self._watchdog.watch(stream).on_message(stamp, time.monotonic())

    def _on_camera_info(self, stamp: float) -> None:
        self._watch('camera_info', stamp)

    def _on_image(self, msg: Image | CompressedImage) -> None:
        self.counts.received += 1
        missing = self._watch('image', stamp_to_sec(msg.header))
        if missing:
            throttled(self).warning(
                f'{missing} images missing before stamp {stamp_to_sec(msg.header):.3f} by stamp spacing (the camera, '
                f'the middleware or this process lost them; counted in input_gaps)', throttle_duration_sec=_WARN_PERIOD)
        # over max_queue images, the queue drops the oldest (counted in skipped_overload): the newest matter more
        self._queue.put(('image', msg), time.monotonic(), image=True, max_queue=int(self._values['max_queue']))

    def _on_pedestrians(self, msg: PedestrianArray) -> None:
        if self._values['track_individuals']:
            self._put('pedestrians', msg)

    def _on_keyframe_groups(self, msg: GroupArray) -> None:
        self._watch('keyframe_groups', stamp_to_sec(msg.header))
        self._put('groups', msg)

    # ------------------------------------------------------------------ the worker thread

    def _work(self) -> None:
        """The worker thread: one queued event at a time, then the hold-back check; a step that raises is counted
        (``callback_errors.worker``) and logged by the guard, and the worker goes on with the next."""
        step = guard(self, 'worker')(self._step)
        while not self._queue.stopped:
            item = self._queue.take(timeout=0.01)
            try:
                step(item.payload if item is not None else None, item.arrived if item is not None else 0.0)
            finally:
                self._queue.done()

    def _step(self, event: _Event | None, arrived: float) -> None:
        self._budget.config = overload_config(self._values)  # parameters may have changed
        if event is not None:
            self._handle(*event, arrived)
        self._check_wait()

    def _handle(self, kind: str, payload: Any, arrived: float) -> None:
        if kind == 'image':
            self._handle_image(payload, arrived)
        elif kind == 'groups':
            self._handle_groups(payload)
        elif kind == 'pedestrians':
            self._handle_pedestrians(payload)
        elif kind == 'reconfigure':
            self._publish(self._tracker.reconfigure(payload))
        elif kind == 'finish':
            try:
                self._publish(self._tracker.release_pending())
            finally:
                payload.set()

    def _drop(self, exc: Exception) -> None:
        self.counts.dropped_images += 1
        throttled(self).warning(f'dropped an image ({self.counts.dropped_images} so far): {exc}',
                                throttle_duration_sec=_WARN_PERIOD)

    def _handle_image(self, msg: Image | CompressedImage, arrived: float) -> None:
        v = self._values
        self._lag = time.monotonic() - arrived
        stamp = stamp_to_sec(msg.header)
        last = self._tracker.last_stamp
        if last is not None and stamp < last:
            throttled(self).warning(f'image stamp jumped back in time ({last:.3f} -> {stamp:.3f} s): tracker '
                                    f'state reset (a clock reset or a looped bag)', throttle_duration_sec=_WARN_PERIOD)
            self.counts.time_resets += 1
            self._publish(self._tracker.reset())
            self._live.reset()
            self._pedestrians.clear()
            self._groups_waiting.clear()
        # the latency budget (tracking/overload.py): track, coast or drop; a late keyframe is still decoded
        decision = self._budget.decide(self._lag, keyframe=self._tracker.next_is_keyframe)
        if decision.action is Action.DROP:
            self.counts.shed += 1
            return
        size = None if decision.decode else _message_size(msg)
        if size is None:
            decision = self._budget.without_size(decision)
        coast = decision.action is Action.COAST
        began = time.monotonic()
        try:
            if not decision.decode:
                image = None
            elif isinstance(msg, CompressedImage) and v['decode_reduced'] and not v['publish_debug_image']:
                image, size = decode_compressed_reduced(msg.data, msg.format, reduction_for_scale(float(v['scale'])))
            else:
                # raw: resized to the tracking scale straight from the message buffer (the buffer holds small frames)
                image = image_from_msg(msg, 1.0 if v['publish_debug_image'] else float(v['scale']))
                size = (int(msg.width), int(msg.height)) if isinstance(msg, Image) else None
            tag = (msg.header, image if v['publish_debug_image'] else None, arrived)
            tracking = time.monotonic()
            out = self._tracker.on_frame(stamp, image, tag=tag, size=size, coast=coast)
            if not coast and len(out) == 1:  # one frame tracked, no decode: what re-tracking a held frame costs
                self._track_cost += _COST_SMOOTHING * (time.monotonic() - tracking - self._track_cost)
        except (ImageDecodeError, TrackingError) as exc:
            self._drop(exc)
            return
        if not coast:  # the work one input frame costs (decode + tracking what it released)
            self._budget.tracked(time.monotonic() - began)
        self._publish(out)

    def _handle_pedestrians(self, msg: PedestrianArray) -> None:
        stamp = stamp_to_sec(msg.header)
        self._pedestrians[stamp] = frame_from_msg(msg).pedestrians
        while len(self._pedestrians) > _KEEP_PEDESTRIANS:
            self._pedestrians.popitem(last=False)
        waiting = self._groups_waiting.pop(stamp, None)
        if waiting is not None:
            self._apply_groups(stamp, *waiting)

    def _handle_groups(self, msg: GroupArray) -> None:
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
        catchup = self._catchup_allowed()
        try:
            out = self._tracker.on_keyframe_groups(stamp, groups, method, pedestrians=peds, catchup_frames=catchup)
        except TrackingError as exc:
            self.counts.ignored_groups += 1
            throttled(self).warning(f'ignored keyframe groups at {stamp:.3f}: {exc}', throttle_duration_sec=_WARN_PERIOD)
            return
        self._live.applied(stamp, out)  # a keyframe published before its groups: the next frame carries the flag
        self._publish(out)

    def _tracker_held(self) -> int:
        st = self._tracker.stats
        return st.frames_in - st.frames_out

    def _catchup_allowed(self) -> int | None:
        """How many published frames late keyframe groups may re-track: LatencyBudget.catchup_allowed, or more when
        half the budget pays for more at the cost of tracking alone (the held frames are decoded already, at the
        tracking scale: re-tracking one costs the tracker update, about 1.5 ms a group with flow), up to
        catchup_frames (0: all). Fewer catch-up frames mean longer jumps for the trackers on late keyframes."""
        now = time.monotonic()
        _, oldest = self._queue.images()
        wait = now - oldest if oldest is not None else 0.0
        allowed = self._budget.catchup_allowed(wait)
        if allowed is None or self._track_cost <= 0:
            return allowed
        spare = 0.5 * float(self._values['max_latency']) - wait
        limit = int(self._values['catchup_frames']) or _ALL_FRAMES
        return max(allowed, min(limit, int(spare / max(self._track_cost, 1e-4))))

    def _check_wait(self) -> None:
        """Stop waiting for a keyframe's groups after half the latency budget or keyframe_wait_timeout
        (LatencyBudget.check_hold)."""
        pending, tag = self._tracker.pending_index, self._tracker.pending_tag
        release = self._budget.check_hold(pending, tag[2] if pending is not None and tag is not None else None,
                                          self._tracker_held(), time.monotonic())
        if release is None:
            return
        if release.reason == 'timeout':
            throttled(self).warning(
                f'no groups for keyframe {pending} after {self._budget.config.keyframe_wait_timeout} s: tracking '
                f'its frames with the previous groups', throttle_duration_sec=_WARN_PERIOD)
        self._publish(self._tracker.release_pending(coast=release.coast))

    # ------------------------------------------------------------------ output

    def _keyframes_late(self) -> bool:
        with self._watch_lock:
            return bool(self._watchdog.check(time.monotonic(), only=('keyframe_groups',))[0])

    def _publish(self, frames: list[TrackedFrame]) -> None:
        late = self._keyframes_late() if frames else False
        for tracked in frames:
            live = self._live.process(tracked, late=late)  # state, keyframe age, late keyframe flag, coasting
            frame = live.frame
            header, image, arrived = frame.tag if frame.tag is not None else (Header(), None, None)
            msg = tracked_frame_to_msg(frame, header)
            msg.state, msg.keyframe_age_sec = int(live.state), float(live.keyframe_age)
            for g in msg.groups:
                g.coasted_frames = int(live.coasted_frames.get(int(g.id), 0))
            self._ground.fill_groups_from_boxes(msg, stamp_to_sec(header))
            self._pub.publish(msg)
            self.counts.published += 1
            if arrived is not None:
                self._latencies.append(time.monotonic() - arrived)
            if image is not None and self._values['publish_debug_image']:
                caption = f"{frame.method or '?'} {'keyframe' if frame.keyframe else 'tracked'} #{frame.index}"
                annotated = draw_groups(image, frame.groups, horizon_ratio=float(self._values['horizon_ratio']),
                                        lost_ids=frame.lost_ids, caption=caption)
                self._debug_pub.publish(image_to_msg(annotated, header))

    def _report(self) -> None:
        """Publish /diagnostics (the timer's and finish()'s call; guarded: counted as callback_errors.diagnostics)."""
        guard(self, 'diagnostics')(self._publish_diagnostics)()

    def _publish_diagnostics(self) -> None:
        c, st = self.counts, self._tracker.stats
        queued, oldest = self._queue.images()
        lag = time.monotonic() - oldest if oldest is not None else self._lag
        held = st.frames_in - st.frames_out
        kept = list(self._latencies)  # one C-level copy (the worker appends meanwhile)
        lat = np.array(kept) * 1000.0 if kept else np.zeros(1)
        skipped = c.skipped_overload + c.dropped_images
        values = {
            'tracker': str(self._values['tracker']), 'image_topic': self._image_topic,
            'images_received': str(c.received), 'published_frames': str(c.published),
            'skipped_frames': str(skipped), 'skipped_overload': str(c.skipped_overload),
            'dropped_images': str(c.dropped_images), 'coasted_frames': str(st.coasted_frames),
            'queued_images': str(queued), 'held_frames': str(held),
            'lag_ms': f'{1000.0 * lag:.1f}',
            'latency_ms_median': f'{float(np.median(lat)):.1f}', 'latency_ms_p95': f'{float(np.percentile(lat, 95)):.1f}',
            'keyframes_applied': str(st.keyframes_applied), 'keyframes_given_up': str(st.keyframes_given_up),
            'stale_results': str(st.stale_results), 'ignored_keyframe_groups': str(c.ignored_groups),
            'groups_outside_image': str(st.groups_skipped), 'tracker_failures': str(st.tracker_failures),
            'kept_live': str(st.kept_live),
            'time_resets': str(c.time_resets), 'coasted_groups': str(self._live.coasted_groups),
            'late_keyframes_flagged': str(self._live.late_keyframes_flagged),
            **callback_errors(self).values(), **message_loss(self).values(),
        }
        values['capped_groups'] = str(st.capped_groups)  # group-frames coasted by max_groups_per_frame
        # the ground positions' inputs, as the grouping node reports them: bad CameraInfos, messages without a
        # camera model, messages whose mounting came from the parameters because no TF transform arrived
        values.update(bad_camera_infos=str(self._ground.bad_camera_infos),
                      messages_without_camera=str(self._ground.invalid_messages),
                      mounting_from_parameters=str(self._ground.tf_fallbacks))
        with self._watch_lock:
            now = time.monotonic()
            watch_level, watch_problems = self._watchdog.check(now)
            values.update(self._watchdog.values(now))
        problems = [f'{k} {values[k]}' for k in ('skipped_frames', 'callback_errors', 'time_resets') if values[k] != '0']
        losses = (int(values['input_gaps']), message_loss(self).total)
        new_gaps, new_lost = losses[0] - self._losses_reported[0], losses[1] - self._losses_reported[1]
        self._losses_reported = losses
        problems += [f'{n} {what} since the last report' for n, what in (
            (new_gaps, 'images missing by stamp spacing'), (new_lost, 'messages lost by the middleware')) if n > 0]
        problems += [p.text for p in watch_problems]
        budget = float(self._values['max_latency'])
        if budget > 0 and lag > budget:
            problems.append(f'lag {1000.0 * lag:.0f} ms over max_latency')
        status = DiagnosticStatus(
            level=status_level(max(watch_level, 1 if problems else 0)),
            name=f'{self.get_fully_qualified_name()}: tracking', hardware_id=self._image_topic,
            message='; '.join(problems) if problems else 'ok',
            values=[KeyValue(key=k, value=val) for k, val in values.items()])
        self._diag_pub.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()), status=[status]))

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Wait until the worker has handled everything queued; False on timeout (tests, shutdown)."""
        return self._queue.wait_idle(timeout)

    def finish(self, timeout: float = 30.0) -> None:
        """At shutdown (``run_node``): the worker works off its queue, then the frames still held for a keyframe's
        groups are tracked with the previous groups and published, so that every image received gets its message."""
        done = threading.Event()
        self._put('finish', done)
        if not done.wait(timeout):
            self.get_logger().warning(f'shutdown: the tracker did not finish its queue within {timeout} s')
        self._report()

    def destroy_node(self) -> None:
        """Stop the worker and the tracker threads, then the node."""
        self._queue.stop()
        self._worker.join(timeout=10.0)
        self._tracker.close()
        super().destroy_node()


def _message_size(msg: Image | CompressedImage) -> tuple[int, int] | None:
    """(width, height) of an image message without decoding it (JPEG header), or None."""
    if isinstance(msg, CompressedImage):
        return jpeg_size(msg.data)
    return (int(msg.width), int(msg.height)) if msg.width > 0 and msg.height > 0 else None


def main(args: list[str] | None = None) -> None:
    """Run the tracker node until shut down."""
    run_node('tracker_node', TrackerNode, args)


if __name__ == '__main__':
    main()
