"""Detector node: pedestrians of every keyframe image on ``pedestrians``.

Subscribes the camera (``sensor_msgs/Image`` or ``CompressedImage``, chosen by ``input_type``); the first decoded
image and every ``keyframe_interval``-th after it are keyframes (the paper's keyframe scheme, Section III-D; the
tracker node counts frames the same way). Each keyframe's pedestrians are published as a
``zone_group_msgs/PedestrianArray`` with the image's header. Detection runs on a worker thread so that the image
callback counts every frame; a keyframe that arrives while the previous one is still being detected is skipped
(counted, warned). Bad images are dropped with a throttled warning, counted, and not counted as frames; only
keyframe images that a detector runs on are decoded in full, the others (and every image of the backends that
republish arrays) are checked (``conversions.check_image_msg``).
Anything else a callback or the detection worker meets is logged (throttled), counted as ``callback_errors``
in ``/diagnostics`` (:func:`~zone_group_ros.ros.node_base.guard`), and the node goes on.

Backends (``backend``): ``zone_hog`` (default), ``ssdlite``, ``hog``, ``fasterrcnn``, ``onnx`` (``zone_group_ros.detection``),
and three that republish pedestrians instead of detecting: ``ground_truth`` (the ``ground_truth_topic``
array), ``recorded`` (any other PedestrianArray topic of the bag, ``pedestrians_topic``: e.g. MOTChallenge's
public detections) and ``vision_msgs`` (another detector's ``vision_msgs/Detection2DArray`` on ``detections_topic``,
at keyframe rate), each the array whose stamp equals the keyframe's (it may arrive up to ``ground_truth_wait``
seconds before or after the image). ``/diagnostics`` carries input rate,
detections per keyframe, drops and detection latency about once per ``diagnostics_period``.
"""

from __future__ import annotations

import contextlib
import queue
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.event_handler import QoSRequestedIncompatibleQoSInfo
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CompressedImage, Image
from std_msgs.msg import Header
from zone_group_msgs.msg import PedestrianArray

from zone_group_ros.detection.base import BACKENDS, Detector
from zone_group_ros.detection.factory import make_detector
from zone_group_ros.detection.parameters import DETECTOR_PARAMETERS, detector_arguments
from zone_group_ros.detection.stamp_match import StampMatcher
from zone_group_ros.errors import ImageDecodeError, ZoneGroupError
from zone_group_ros.ros.conversions import (
    check_image_msg,
    detection_array_type,
    detections_to_msg,
    frame_to_msg,
    image_from_msg,
)
from zone_group_ros.ros.node_base import (
    QOS_OVERRIDES,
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
from zone_group_ros.sensors.watchdog import Watchdog
from zone_group_ros.settings.spec import ParamSpec, ParamTable, seconds, validate
from zone_group_ros.types import Frame

GROUND_TRUTH = 'ground_truth'
RECORDED = 'recorded'
FORWARD = 'vision_msgs'  # forwards another detector's vision_msgs/Detection2DArray at keyframe rate
ALL_BACKENDS = (*BACKENDS, GROUND_TRUTH, RECORDED, FORWARD)
_WARN_PERIOD = 10.0  # seconds between repeated warnings of one kind

#: The detector node's parameters: the camera input, the keyframes, the detector's (with the node's two
#: republishing backends among its choices) and the recorded-pedestrians topics.
PARAMETERS: ParamTable = (
    image_input_parameters(5, 'image subscription queue depth, >= 1; read at start-up')
    + ParamTable((
        ParamSpec('output_topic', 'pedestrians', 'keyframe pedestrians (zone_group_msgs/PedestrianArray); read at '
                  'start-up', read_only=True),
        ParamSpec('keyframe_interval', 10, 'the first image and every Nth after it are keyframes (the paper uses '
                  '10), >= 1', minimum=1),
    ))
    + DETECTOR_PARAMETERS.replace('backend', choices=ALL_BACKENDS,
                                  description=f"detector: {', '.join(ALL_BACKENDS)}; read at start-up")
    + ParamTable((
        ParamSpec('ground_truth_topic', 'ground_truth/pedestrians', 'ground_truth backend: recorded '
                  'PedestrianArrays; read at start-up', read_only=True),
        ParamSpec('pedestrians_topic', 'public_detections/pedestrians', 'recorded backend: the bag\'s '
                  'PedestrianArrays to republish (zone-group convert --detections writes this one); read at '
                  'start-up', read_only=True),
        ParamSpec('detections_topic', 'detections', 'vision_msgs backend: another detector\'s vision_msgs/'
                  'Detection2DArray, forwarded as the keyframes\' pedestrians (the hypothesis of a class in classes '
                  'with the highest score; score_threshold applies when >= 0); read at start-up', read_only=True),
        seconds('ground_truth_wait', 1.0, 'ground_truth, recorded and vision_msgs backends: seconds a keyframe '
                'waits for its '
                'array (and an array for its keyframe), in [0, 1e6]', zero_ok=True),
        seconds('no_publisher_warning_after', 3.0, 'warn when no publisher has matched the image topic for this '
                'many seconds, in (0, 1e6]'),
        seconds('diagnostics_period', 1.0, 'seconds between /diagnostics messages, in (0, 1e6]; read at start-up',
                read_only=True),
    )))


def validate_values(values: dict[str, Any]) -> dict[str, Any]:
    """The node's parameter values checked and converted (:func:`zone_group_ros.settings.spec.validate`); raises
    ConfigError naming the first invalid one."""
    return validate(PARAMETERS, values)


def detector_params(values: dict[str, Any]) -> dict[str, Any]:
    """Keyword arguments of ``make_detector`` for the configured backend (from the detector spec)."""
    return detector_arguments(str(values['backend']), values)


def stamp_ns(header: Header) -> int:
    """Header stamp as integer nanoseconds (exact, for matching)."""
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


@dataclass(slots=True)
class _Keyframe:
    index: int
    header: Header
    width: int
    height: int
    image: np.ndarray | None
    received: float  # monotonic


class DetectorNode(Node):
    """Camera images in, keyframe pedestrians out."""

    def __init__(self) -> None:
        super().__init__('detector_node')
        self._values = declare_parameter_table(self, PARAMETERS)  # validated
        watch_parameters(self, self._values, PARAMETERS, self._after_set_parameters)
        v = self._values
        self._backend = str(v['backend'])
        self._detector: Detector | None = None
        self._recorded_topic = {GROUND_TRUTH: str(v['ground_truth_topic']),
                                RECORDED: str(v['pedestrians_topic']),
                                FORWARD: str(v['detections_topic'])}.get(self._backend, '')
        if not self._recorded_topic:
            self._detector = make_detector(self._backend, **detector_params(v))

        self._lock = threading.Lock()  # the counters below
        self._new_filter: dict[str, Any] | None = None  # filter settings for the worker to apply next
        self._frames = 0
        self._frames_at_last_report = 0
        self._keyframes = 0
        self._published = 0
        self._dropped = 0
        self._skipped_busy = 0
        self._gt_missing = 0
        self._bad_detections = 0  # vision_msgs backend: detections left out of the conversion
        self._detections_last = 0
        self._detections_total = 0
        self._latency_last_ms = 0.0
        self._latency_total_ms = 0.0
        self._detect_failures = 0
        self._dropped_at_last_report = 0
        self._skipped_at_last_report = 0
        self._last_report = time.monotonic()
        self._started = time.monotonic()
        self._publisher_seen = False
        self._incompatible = 0
        self.callback_errors = callback_errors(self)  # every callback, timer and the worker count here
        self._watchdog = Watchdog(time.monotonic())  # input rate, gaps, silence (sensors/watchdog.py)
        self._watchdog.watch('image')
        self._gaps_reported = 0

        on_incompatible = guard(self, 'incompatible_qos')(self._on_incompatible_qos)
        self._image_topic, self._image_sub = subscribe_images(self, v, guard(self, 'image')(self._on_image),
                                                              on_incompatible)
        self._pub = self.create_publisher(PedestrianArray, v['output_topic'], 10, qos_overriding_options=QOS_OVERRIDES)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)

        self._matcher: StampMatcher[PedestrianArray, _Keyframe] | None = None
        self._queue: queue.Queue[_Keyframe | None] = queue.Queue(maxsize=1)
        self._worker: threading.Thread | None = None
        if self._recorded_topic:
            self._matcher = StampMatcher(float(v['ground_truth_wait']))
            gt_qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
            recorded_type, on_recorded = PedestrianArray, self._on_ground_truth
            if self._backend == FORWARD:
                recorded_type, on_recorded = detection_array_type(), self._on_detections
            recorded_sub = self.create_subscription(recorded_type, self._recorded_topic,
                                                    guard(self, 'ground_truth')(on_recorded), gt_qos,
                                                    qos_overriding_options=QOS_OVERRIDES)
            self._recorded_topic = recorded_sub.topic_name  # resolved: namespace and remapping applied
            self.create_timer(0.05, guard(self, 'expire_ground_truth')(self._expire_ground_truth))
        else:
            self._worker = threading.Thread(target=self._work, name='detector', daemon=True)
            self._worker.start()
        self.create_timer(float(v['diagnostics_period']), guard(self, 'diagnostics')(self._report))
        source = (f'{self._backend} pedestrians from {self._recorded_topic}' if self._recorded_topic
                  else f'backend {self._backend}')
        self.get_logger().info(f"detecting with {source} on {self._image_topic} ({v['qos_reliability']}), "
                               f"keyframe every {v['keyframe_interval']} images, publishing {self._pub.topic_name}")

    # ------------------------------------------------------------------ parameters

    def _after_set_parameters(self, params: list[Parameter]) -> None:
        if self._matcher is not None:
            self._matcher.window = float(self._values['ground_truth_wait'])
        if self._detector is not None:
            # Handed to the worker, which applies it before its next detection: the executor thread never waits
            # for a detection to finish (it must keep counting frames).
            new = detector_arguments(self._backend, self._values, live=True)
            with self._lock:
                self._new_filter = new

    def _apply_new_filter(self) -> None:
        with self._lock:
            new, self._new_filter = self._new_filter, None
        if new is not None and self._detector is not None:
            self._detector.configure(**new)  # validated by the backend itself

    # ------------------------------------------------------------------ input

    def _on_incompatible_qos(self, info: QoSRequestedIncompatibleQoSInfo) -> None:
        self._incompatible = int(info.total_count)  # reported in /diagnostics; subscribe_images warns

    def _on_image(self, msg: Image | CompressedImage) -> None:
        with self._lock:
            self._watchdog.watch('image').on_message(stamp_ns(msg.header) * 1e-9, time.monotonic())
        with self._lock:
            index = self._frames
        is_keyframe = index % int(self._values['keyframe_interval']) == 0
        try:
            # Only keyframes a detector runs on are decoded in full: at 30 fps 1080p, decoding every JPEG to throw
            # nine of ten away cost the node 80 % of a core with the ground_truth backend (bench realtime --crowd);
            # the others, and every frame of the backends that republish arrays (ground_truth, recorded,
            # vision_msgs: they need the size only), are checked, so that a bad one is still dropped and not counted.
            image = None
            if is_keyframe and self._matcher is None:
                image = image_from_msg(msg)
                width, height = int(image.shape[1]), int(image.shape[0])
            else:
                width, height = check_image_msg(msg)
        except ImageDecodeError as exc:
            with self._lock:
                self._dropped += 1
                dropped = self._dropped
            throttled(self).warning(f'dropped an image on {self._image_topic} ({dropped} so far): {exc}',
                                    throttle_duration_sec=_WARN_PERIOD)
            return
        with self._lock:
            self._frames += 1
        if not is_keyframe:
            return
        keyframe = _Keyframe(index, msg.header, width, height, image, time.monotonic())
        with self._lock:
            self._keyframes += 1
        if self._matcher is not None:
            item = self._matcher.request(stamp_ns(msg.header), keyframe, time.monotonic())
            if item is not None:
                self._publish_ground_truth(keyframe, item)
            return
        try:
            self._queue.put_nowait(keyframe)
        except queue.Full:
            with self._lock:
                self._skipped_busy += 1
                skipped = self._skipped_busy
            throttled(self).warning(
                f'skipped keyframe {index}: the detector is still busy with an earlier one ({skipped} skipped so '
                f'far); raise keyframe_interval or use a faster backend', throttle_duration_sec=_WARN_PERIOD)

    # ------------------------------------------------------------------ detection

    def _work(self) -> None:
        """The detection thread: one keyframe at a time until the stop mark (None). A keyframe whose detection
        or publishing fails is counted and logged, and the thread goes on with the next (a dead worker would
        silently stop all detection)."""
        assert self._detector is not None
        detect_one = guard(self, 'detection')(self._detect_one)
        while True:
            keyframe = self._queue.get()
            if keyframe is None:
                return
            detect_one(keyframe)

    def _detect_one(self, keyframe: _Keyframe) -> None:
        assert self._detector is not None and keyframe.image is not None
        start = time.perf_counter()
        try:
            self._apply_new_filter()
            pedestrians = self._detector.detect(keyframe.image)
        except Exception as exc:
            with self._lock:
                self._detect_failures += 1
            if not isinstance(exc, ZoneGroupError):
                raise  # logged with its place and counted by the guard as well
            throttled(self).warning(f'detection failed on keyframe {keyframe.index}: {exc}',
                                    throttle_duration_sec=_WARN_PERIOD)
            return
        latency = 1000.0 * (time.perf_counter() - start)
        frame = Frame(keyframe.index, pedestrians, keyframe.width, keyframe.height)
        self._pub.publish(frame_to_msg(frame, keyframe.header))
        with self._lock:
            self._published += 1
            self._detections_last = len(pedestrians)
            self._detections_total += len(pedestrians)
            self._latency_last_ms = latency
            self._latency_total_ms += latency

    def _on_ground_truth(self, msg: PedestrianArray) -> None:
        assert self._matcher is not None
        for keyframe, item in self._matcher.add_item(stamp_ns(msg.header), msg, time.monotonic()):
            self._publish_ground_truth(keyframe, item)

    def _on_detections(self, msg: Any) -> None:
        """vision_msgs backend: a Detection2DArray as a PedestrianArray (what cannot be a pedestrian of
        ``classes`` left out, counted, warned about), matched to its keyframe like a recorded array."""
        converted, problems = detections_to_msg(msg, tuple(self._values['classes']))
        if problems:
            with self._lock:
                self._bad_detections += len(problems)
                bad = self._bad_detections
            throttled(self).warning(f'left out {len(problems)} detection(s) of a Detection2DArray on '
                                    f'{self._recorded_topic} ({bad} so far): {problems[0]}',
                                    throttle_duration_sec=_WARN_PERIOD)
        self._on_ground_truth(converted)

    def _publish_ground_truth(self, keyframe: _Keyframe, truth: PedestrianArray) -> None:
        pedestrians = list(truth.pedestrians)
        threshold = float(self._values['score_threshold'])
        if self._backend in (RECORDED, FORWARD) and threshold >= 0.0:  # ground truth's score is MOT's consider flag: kept
            pedestrians = [p for p in pedestrians if p.score >= threshold]
        out = PedestrianArray(header=keyframe.header, image_width=keyframe.width, image_height=keyframe.height,
                              pedestrians=pedestrians, ground_frame_id=truth.ground_frame_id)
        self._pub.publish(out)
        latency = 1000.0 * (time.monotonic() - keyframe.received)
        with self._lock:
            self._published += 1
            self._detections_last = len(out.pedestrians)
            self._detections_total += len(out.pedestrians)
            self._latency_last_ms = latency
            self._latency_total_ms += latency

    def _expire_ground_truth(self) -> None:
        assert self._matcher is not None
        for keyframe in self._matcher.expire(time.monotonic()):
            with self._lock:
                self._gt_missing += 1
                missing = self._gt_missing
            stamp = keyframe.header.stamp
            throttled(self).warning(
                f'no {self._recorded_topic} array with stamp {stamp.sec}.{stamp.nanosec:09d} within '
                f'{self._values["ground_truth_wait"]} s of keyframe {keyframe.index}: nothing published for it '
                f'({missing} so far)', throttle_duration_sec=_WARN_PERIOD)

    # ------------------------------------------------------------------ diagnostics

    def _report(self) -> None:
        now = time.monotonic()
        publishers = self._image_sub.get_publisher_count()  # matched (QoS-compatible) publishers
        if publishers:
            self._publisher_seen = True
        elif now - self._started >= float(self._values['no_publisher_warning_after']):
            why = 'the publisher went away' if self._publisher_seen else 'none seen yet'
            throttled(self).warning(
                f'no publisher on {self._image_topic} ({why}); check image_topic and input_type (this node '
                # rclpy annotates msg_type as a bare TypeVar; it holds the message class
                f'subscribes {self._image_sub.msg_type.__name__})',  # type: ignore[attr-defined]
                throttle_duration_sec=_WARN_PERIOD)
        with self._lock:
            period = max(now - self._last_report, 1e-6)
            rate = (self._frames - self._frames_at_last_report) / period
            new_drops = self._dropped - self._dropped_at_last_report
            new_skips = self._skipped_busy - self._skipped_at_last_report
            self._frames_at_last_report = self._frames
            self._dropped_at_last_report = self._dropped
            self._skipped_at_last_report = self._skipped_busy
            self._last_report = now
            mean_det = self._detections_total / self._published if self._published else 0.0
            mean_lat = self._latency_total_ms / self._published if self._published else 0.0
            values = {
                'backend': self._backend,
                'image_topic': self._image_topic,
                'image_publishers': str(publishers),
                'input_rate_hz': f'{rate:.2f}',
                'frames': str(self._frames),
                'keyframes': str(self._keyframes),
                'keyframes_published': str(self._published),
                'detections_last_keyframe': str(self._detections_last),
                'detections_per_keyframe': f'{mean_det:.2f}',
                'dropped_images': str(self._dropped),
                'skipped_keyframes_busy': str(self._skipped_busy),
                'ground_truth_missing': str(self._gt_missing),
                'dropped_detections': str(self._bad_detections),
                'detection_failures': str(self._detect_failures),
                'incompatible_qos_publishers': str(self._incompatible),
                'detect_latency_ms_last': f'{self._latency_last_ms:.1f}',
                'detect_latency_ms_mean': f'{mean_lat:.1f}',
                **self.callback_errors.values(), **message_loss(self).values(), **self._watchdog.values(now),
            }
            watch_level, watch_problems = self._watchdog.check(now)
            new_gaps = self._watchdog.streams['image'].input_gaps - self._gaps_reported
            self._gaps_reported += new_gaps
        new_errors = self.callback_errors.new_since_last_report()
        problems = []
        if not publishers:
            problems.append('no image publisher')
        if new_drops:
            problems.append(f'{new_drops} bad images dropped')
        if new_skips:
            problems.append(f'{new_skips} keyframes skipped (detector busy)')
        if new_errors:
            problems.append(f'{new_errors} unexpected callback errors (see the log)')
        if new_gaps:
            problems.append(f'{new_gaps} images missing by stamp spacing')
        problems += [p.text for p in watch_problems]
        status = DiagnosticStatus(
            level=status_level(max(watch_level, 1 if problems else 0)),
            name=f'{self.get_fully_qualified_name()}: detection', hardware_id=self._image_topic,
            message='; '.join(problems) if problems else 'ok',
            values=[KeyValue(key=k, value=val) for k, val in values.items()])
        self._diag_pub.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()),
                                               status=[status]))

    def finish(self) -> None:
        """At shutdown (``run_node``): let the worker publish the detection in flight and the keyframe queued
        behind it, then stop it."""
        if self._worker is not None and self._worker.is_alive():
            try:
                self._queue.put(None, timeout=30.0)
            except queue.Full:
                self._stop_worker()  # the worker is stuck: drop the queued keyframe
            else:
                self._worker.join(timeout=30.0)

    def destroy_node(self) -> None:
        """Stop the worker thread, then the node."""
        self._stop_worker()
        super().destroy_node()

    def _stop_worker(self) -> None:
        if self._worker is not None and self._worker.is_alive():
            while True:  # a keyframe still queued is dropped to make room for the stop mark
                try:
                    self._queue.put_nowait(None)
                    break
                except queue.Full:
                    with contextlib.suppress(queue.Empty):
                        self._queue.get_nowait()
            self._worker.join(timeout=30.0)


def main(args: list[str] | None = None) -> None:
    """Run the detector node until shut down."""
    run_node('detector_node', DetectorNode, args)


if __name__ == '__main__':
    main()
