"""What every node of the package does the same way: refuse bad parameter changes, and run until shut down.

Shutting down loses nothing. rclpy's own SIGINT handler shuts the context down at once, after which a node can
neither publish nor wait for acknowledgements: the frames a tracker holds, a detection in flight, the last
messages not yet acknowledged by a recorder, would be lost. So ``init_ros`` turns SIGINT / SIGTERM into a
request that ``spin_node`` sees; it then takes what has already arrived, lets the node finish (its optional
``finish()``), waits until reliable subscribers acknowledged what was published, and only then returns. A
second signal (a second after the first) stops at once.

Nothing a callback meets kills the node: :func:`guard` wraps each callback, timer and worker-thread step so that
an unexpected exception is logged (throttled, with where it happened), counted in the node's one
:class:`CallbackErrors` (:func:`callback_errors`, shared by everything attached to the node, e.g. its
``ros/ground.py`` part) that the node reports in ``/diagnostics``, and the node goes on with the next message.

Parameters come from a node's declarative spec (:class:`~zone_group_ros.settings.spec.ParamTable`):
:func:`declare_parameter_table` declares them with descriptors derived from it (ranges, ``read_only`` for what is
read at start-up) and :func:`watch_parameters` refuses a change that :func:`~zone_group_ros.settings.spec.validate`
refuses. A double parameter also accepts an integer (``eps_ratio: 2`` in a YAML file, ``-p rate:=2``), and every
double must be finite (NaN and inf are refused by name). A bad ``--params-file`` or ``-p`` value ends the node
with one ``<node>: error: ...`` line and exit status 1 (:func:`run_node`), never a traceback.
"""

from __future__ import annotations

import functools
import math
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Mapping
from types import FrameType
from typing import Any, ClassVar, TypeVar

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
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
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from sensor_msgs.msg import CompressedImage, Image

from zone_group_ros.errors import ConfigError, ZoneGroupError
from zone_group_ros.ros.params_file import check_params_file_sections, check_params_files, params_files
from zone_group_ros.settings.spec import READ_AT_STARTUP, ParamSpec, ParamTable, validate

F = TypeVar('F', bound=Callable[..., Any])
#: QoS of a node's topics overridable the ROS way (``qos_overriding_options`` of every pipeline publisher and
#: subscription): ``qos_overrides./<topic>.<publisher|subscription>.<history|depth|reliability>`` parameters, read at
#: start-up (``-p`` or a parameter file; docs/parameters.md)
QOS_OVERRIDES = QoSOverridingOptions.with_default_policies()
#: seconds between repeated log lines of one failing callback
GUARD_LOG_PERIOD = 5.0


class ThrottledLog:
    """A node's logger for lines that may repeat on every message: ``warning`` / ``info`` / ``error`` with
    ``throttle_duration_sec``, as rclpy's, each calling line (per logger) logged at most once a period.

    Deliberately not rclpy's own throttling: rclpy works out the caller (a stack walk and ``realpath``) before it
    decides to drop a line, 1.7 ms a call on this machine, so a warning repeated on every frame (no TF transform,
    no CameraInfo) cost the tracker node 5 % of a core at 30 fps. This decides first, from the calling frame's
    code and line (``sys._getframe``, microseconds), and hands rclpy only the lines that go out.
    """

    #: (logger, caller's code, line) -> monotonic time last logged, shared by every node of the process
    _last: ClassVar[dict[tuple[str, Any, int], float]] = {}
    _lock: ClassVar[threading.Lock] = threading.Lock()

    def __init__(self, logger: Any) -> None:
        self._logger = logger

    # One rclpy call per severity: rclpy refuses a call site whose severity changes between calls
    def warning(self, message: str, throttle_duration_sec: float) -> None:
        if self._due(throttle_duration_sec, sys._getframe(1)):
            self._logger.warning(message)

    def info(self, message: str, throttle_duration_sec: float) -> None:
        if self._due(throttle_duration_sec, sys._getframe(1)):
            self._logger.info(message)

    def error(self, message: str, throttle_duration_sec: float) -> None:
        if self._due(throttle_duration_sec, sys._getframe(1)):
            self._logger.error(message)

    def _due(self, period: float, caller: FrameType) -> bool:
        key = (str(self._logger.name), caller.f_code, caller.f_lineno)
        now = time.monotonic()
        with self._lock:
            last = self._last.get(key)
            if last is not None and now - last < period:
                return False
            self._last[key] = now
        return True


def throttled(node: Node) -> ThrottledLog:
    """``node``'s logger for throttled lines (see :class:`ThrottledLog`): ``throttled(node).warning(text,
    throttle_duration_sec=5.0)`` where rclpy's would be ``node.get_logger().warning(text, throttle_duration_sec=5.0)``."""
    return ThrottledLog(node.get_logger())


class CallbackErrors:
    """Per-callback counts of the unexpected exceptions :func:`guarded` caught (thread-safe: the detector's
    worker thread counts here too). ``/diagnostics`` reports :meth:`values`."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._counts: dict[str, int] = {}
        self._reported = 0

    def add(self, name: str) -> int:
        """Count one error of callback ``name``; return its count so far."""
        with self._lock:
            self._counts[name] = self._counts.get(name, 0) + 1
            return self._counts[name]

    @property
    def total(self) -> int:
        """Errors of every callback so far."""
        with self._lock:
            return sum(self._counts.values())

    def new_since_last_report(self) -> int:
        """Errors since the previous call (for a diagnostics level: WARN while callbacks keep failing)."""
        with self._lock:
            total = sum(self._counts.values())
            new, self._reported = total - self._reported, total
            return new

    def values(self) -> dict[str, str]:
        """``callback_errors`` (the total) and ``callback_errors.<name>`` per failing callback, as strings."""
        with self._lock:
            out = {'callback_errors': str(sum(self._counts.values()))}
            out.update({f'callback_errors.{n}': str(c) for n, c in sorted(self._counts.items())})
            return out


def guarded(node: Node, name: str, counter: CallbackErrors) -> Callable[[F], F]:
    """Decorator: the wrapped callback never lets an exception escape into the executor (or its thread).

    An exception (``Exception``; KeyboardInterrupt and rclpy's ExternalShutdownException still stop the node) is
    counted in ``counter`` under ``name``, logged as an error with the place it was raised (throttled to one line
    per GUARD_LOG_PERIOD), and the callback returns None. Usage::

        self.errors = CallbackErrors()
        self.create_subscription(T, topic, guarded(self, 'pedestrians', self.errors)(self._on_msg), 10)
    """
    def wrap(fn: F) -> F:
        @functools.wraps(fn)
        def call(*args: Any, **kwargs: Any) -> Any:
            try:
                return fn(*args, **kwargs)
            except ExternalShutdownException:
                raise
            except Exception as exc:  # noqa: BLE001 - the point: log, count, go on
                count = counter.add(name)
                where = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
                at = f' at {where.filename.rsplit("/", 1)[-1]}:{where.lineno}' if where is not None else ''
                throttled(node).error(
                    f'{name} callback failed ({count} so far), the node goes on: {type(exc).__name__}: {exc}{at}',
                    throttle_duration_sec=GUARD_LOG_PERIOD)
                return None
        return call  # type: ignore[return-value]
    return wrap


def callback_errors(node: Node) -> CallbackErrors:
    """The node's one :class:`CallbackErrors`: its ``callback_errors`` attribute, made on first use, so that the
    node and the parts attached to it (``ros/ground.py``) count in one place whichever asks first."""
    errors = getattr(node, 'callback_errors', None)
    if not isinstance(errors, CallbackErrors):
        errors = CallbackErrors()
        node.callback_errors = errors  # type: ignore[attr-defined]
    return errors


class MessageLoss:
    """Messages the middleware reported lost per subscribed topic (the ``message_lost`` event: best-effort samples
    that never arrived whole, e.g. raw images whose fragments overflowed a socket buffer); thread-safe."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._counts: dict[str, int] = {}

    def set(self, topic: str, total: int) -> None:
        """The middleware's running total for ``topic``."""
        with self._lock:
            self._counts[topic] = max(self._counts.get(topic, 0), int(total))

    @property
    def total(self) -> int:
        """Messages lost on every topic so far."""
        with self._lock:
            return sum(self._counts.values())

    def values(self) -> dict[str, str]:
        """``messages_lost`` (the total) and ``messages_lost.<topic>`` per topic that lost any, as strings."""
        with self._lock:
            out = {'messages_lost': str(sum(self._counts.values()))}
            out.update({f'messages_lost.{t}': str(c) for t, c in sorted(self._counts.items()) if c})
            return out


def message_loss(node: Node) -> MessageLoss:
    """The node's one :class:`MessageLoss` (its ``message_loss`` attribute, made on first use)."""
    loss = getattr(node, 'message_loss', None)
    if not isinstance(loss, MessageLoss):
        loss = MessageLoss()
        node.message_loss = loss  # type: ignore[attr-defined]
    return loss


def status_level(level: int) -> bytes:
    """A watchdog level (0 OK, 1 WARN, 2 ERROR: ``zone_group_ros.sensors.watchdog``) as DiagnosticStatus.level."""
    return bytes([max(0, min(2, int(level)))])


def guard(node: Node, name: str) -> Callable[[F], F]:
    """:func:`guarded` counting in the node's own :func:`callback_errors`: the one way every callback, timer and
    worker step of the package's nodes is wrapped. Usage::

        self.create_subscription(T, topic, guard(self, 'pedestrians')(self._on_msg), 10)
        self.create_timer(1.0, guard(self, 'diagnostics')(self._report))
    """
    return guarded(node, name, callback_errors(node))


#: The rclpy parameter type a spec kind is declared with (when its default cannot say it: an empty array).
_ROS_TYPES = {'bool': Parameter.Type.BOOL, 'int': Parameter.Type.INTEGER, 'double': Parameter.Type.DOUBLE,
              'string': Parameter.Type.STRING, 'int_array': Parameter.Type.INTEGER_ARRAY,
              'double_array': Parameter.Type.DOUBLE_ARRAY, 'string_array': Parameter.Type.STRING_ARRAY}
_INT64 = (-2 ** 63, 2 ** 63 - 1)


def _constraints(spec: ParamSpec) -> str:
    """``additional_constraints`` text: what a range cannot say (choices, open ends, elements, length)."""
    parts = []
    bounds = spec.interval()
    if bounds:
        parts.append(f"{'each element ' if spec.is_array else ''}{'in ' if bounds[0] in '([' else ''}{bounds}")
    if spec.length is not None:
        parts.append(f'exactly {spec.length} elements')
    if spec.kind in ('double', 'double_array'):
        parts.append('finite; an integer is accepted')
    return '; '.join(parts)


def parameter_descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The rclpy descriptor of a spec: ``read_only`` for a start-up parameter, a ``floating_point_range`` for a
    bounded double, an ``integer_range`` for a bounded integer (an open side is -inf / inf, or the int64 limit),
    and the exact rule in ``additional_constraints`` (an open end like ``(0, 1]`` is checked by
    :func:`check_parameter_change`: rclpy's ranges are closed). Doubles are dynamically typed, so that an
    integer is accepted for them (ROS would refuse ``rate: 2`` with InvalidParameterTypeException)."""
    descriptor = ParameterDescriptor(name=spec.name, description=spec.description, read_only=spec.read_only,
                                     dynamic_typing=spec.kind in ('double', 'double_array'),
                                     additional_constraints=_constraints(spec))
    if not descriptor.dynamic_typing:
        descriptor.type = _ROS_TYPES[str(spec.kind)].value  # set_descriptor keeps it: later sets are type-checked
    bounded = spec.minimum is not None or spec.maximum is not None
    if spec.kind == 'double' and bounded:
        low = -math.inf if spec.minimum is None else float(spec.minimum)
        high = math.inf if spec.maximum is None else float(spec.maximum)
        descriptor.floating_point_range = [FloatingPointRange(from_value=low, to_value=high, step=0.0)]
    elif spec.kind == 'int' and bounded:
        low_int = _INT64[0] if spec.minimum is None else int(spec.minimum)
        high_int = _INT64[1] if spec.maximum is None else int(spec.maximum)
        descriptor.integer_range = [IntegerRange(from_value=low_int, to_value=high_int, step=0)]
    return descriptor


def declare_parameter_table(node: Node, table: ParamTable) -> dict[str, Any]:
    """Declare the table's parameters on the node and return the values it starts with, validated.

    Each parameter is declared with its descriptor (:func:`parameter_descriptor`); one with a range is declared
    with a plain descriptor first and gets its range once its value validated, so that a ``-p`` /
    ``--params-file`` value out of range is refused by :func:`~zone_group_ros.settings.spec.validate` with its message
    (``scale must be in (0, 1], got 1.5``) instead of rclpy's InvalidParameterValueException.

    Raises
    ------
    ConfigError
        On a value of the wrong type, out of range, not finite, not among the choices, or refused by a
        cross-field check of the table.
    """
    raw: dict[str, Any] = {}
    ranged: list[tuple[str, ParameterDescriptor]] = []
    for spec in table.values():
        full = parameter_descriptor(spec)
        if full.floating_point_range or full.integer_range:  # rclpy would raise on a value out of range
            ranged.append((spec.name, full))
            full = ParameterDescriptor(description=spec.description, dynamic_typing=full.dynamic_typing)
        if spec.is_array and not spec.default:  # rclpy cannot infer the type of []: declared by type, unset
            node.declare_parameter(spec.name, _ROS_TYPES[str(spec.kind)], full)
            raw[spec.name] = node.get_parameter_or(spec.name, Parameter(spec.name, value=None)).value
        else:
            node.declare_parameter(spec.name, spec.ros_default, full)
            raw[spec.name] = node.get_parameter(spec.name).value
    values = validate(table, raw)
    for name, descriptor in ranged:
        node.set_descriptor(name, descriptor)
    return values


def check_parameter_change(params: list[Parameter], current: Mapping[str, Any],
                           table: ParamTable) -> SetParametersResult:
    """Accept a parameter change only if the values after it validate (:func:`~zone_group_ros.settings.spec.validate`,
    cross-field checks included) and no read-only value changes (rclpy refuses those first).

    Parameters not in ``table`` (declared elsewhere, e.g. ``use_sim_time``) pass through untouched.
    """
    values = dict(current)
    try:
        for p in params:
            if p.name not in table:
                continue
            if table[p.name].read_only:
                return SetParametersResult(successful=False, reason=f'{p.name} is {READ_AT_STARTUP} only')
            values[p.name] = p.value
        validate(table, values)
    except (ConfigError, TypeError) as exc:
        return SetParametersResult(successful=False, reason=str(exc))
    except Exception as exc:  # noqa: BLE001 - a parameter callback that raises takes the node down
        return SetParametersResult(successful=False, reason=f'{type(exc).__name__}: {exc}')
    return SetParametersResult(successful=True)


def image_qos(reliability: str, depth: int) -> QoSProfile:
    """Camera subscription QoS: ``best_effort`` is the sensor-data profile (with the given depth), else reliable."""
    if reliability == 'reliable':
        return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    return QoSProfile(depth=depth, reliability=qos_profile_sensor_data.reliability,
                      durability=qos_profile_sensor_data.durability, history=HistoryPolicy.KEEP_LAST)


def watch_parameters(node: Node, values: dict[str, Any], table: ParamTable,
                     on_change: Callable[[list[Parameter]], None] | None = None) -> None:
    """Refuse invalid changes of the table's parameters (:func:`check_parameter_change`); after an accepted one,
    update ``values`` in place (converted: integers for doubles as floats), then call ``on_change(params)`` with
    the table's changed parameters, if any and if given."""
    node.add_on_set_parameters_callback(lambda params: check_parameter_change(params, values, table))

    def after(params: list[Parameter]) -> None:
        mine = [p for p in params if p.name in table]  # parameters declared by others (ros/ground.py) are theirs
        for p in mine:
            values[p.name] = table[p.name].check(p.value)
        if on_change is not None and mine:
            on_change(mine)

    node.add_post_set_parameters_callback(after)


def image_input_parameters(qos_depth: int, qos_depth_description: str) -> ParamTable:
    """The camera subscription's parameters (``input_type``, ``image_topic``, ``qos_reliability``, ``qos_depth``:
    see :func:`subscribe_images`), all read at start-up; the queue depth is the node's own."""
    return ParamTable((
        ParamSpec('input_type', 'raw', 'raw (sensor_msgs/Image) or compressed (sensor_msgs/CompressedImage); read '
                  'at start-up', choices=('raw', 'compressed'), read_only=True),
        ParamSpec('image_topic', 'camera/image_raw', 'camera topic; with input_type compressed, '
                  '<image_topic>/compressed is subscribed (image_transport naming); read at start-up',
                  read_only=True),
        ParamSpec('qos_reliability', 'best_effort', 'image subscription reliability: best_effort (sensor-data QoS) '
                  'or reliable; read at start-up', choices=('best_effort', 'reliable'), read_only=True),
        ParamSpec('qos_depth', qos_depth, qos_depth_description, minimum=1, read_only=True),
    ))


def subscribe_images(node: Node, values: Mapping[str, Any], callback: Callable[[Any], None],
                     on_incompatible_qos: Callable[[Any], None] | None = None) -> tuple[str, Subscription]:
    """Subscribe the camera as the ``input_type`` / ``image_topic`` / ``qos_*`` parameters say.

    ``compressed`` subscribes ``<image_topic>/compressed`` (image_transport's naming). A publisher with
    incompatible QoS is warned about (throttled, with the fix), then ``on_incompatible_qos(info)`` is called if
    given. Samples the middleware reports lost are counted in the node's :func:`message_loss`. Returns the resolved
    topic name and the subscription.
    """
    reliability = str(values['qos_reliability'])
    qos = image_qos(reliability, int(values['qos_depth']))
    compressed = values['input_type'] == 'compressed'
    topic = f"{str(values['image_topic']).rstrip('/')}/compressed" if compressed else str(values['image_topic'])
    resolved = node.resolve_topic_name(topic)  # namespace and remapping applied: the name in logs and diagnostics

    def incompatible(info: Any) -> None:
        throttled(node).warning(
            f'a publisher on {resolved} has incompatible QoS (policy id {int(info.last_policy_kind)}, '
            f'{info.total_count} so far); this node subscribes {reliability}: set qos_reliability to match the '
            f'camera', throttle_duration_sec=5.0)
        if on_incompatible_qos is not None:
            on_incompatible_qos(info)

    loss = message_loss(node)

    def lost(info: Any) -> None:  # counted in the node's MessageLoss (its /diagnostics messages_lost)
        loss.set(topic, int(info.total_count))

    events = SubscriptionEventCallbacks(incompatible_qos=incompatible,
                                        message_lost=guard(node, 'message_lost')(lost))
    sub = node.create_subscription(CompressedImage if compressed else Image, topic, callback, qos,
                                   event_callbacks=events, qos_overriding_options=QOS_OVERRIDES)
    return resolved, sub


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
    """``rclpy.init`` without rclpy's signal handlers; SIGINT / SIGTERM become a ShutdownRequest.

    The ``--params-file`` files among the ROS arguments are checked first (:func:`check_params_files`: a
    missing, binary or malformed file is named with the line); what rcl still refuses comes back as a
    ConfigError with rcl's own reason instead of an RCLError.

    Raises
    ------
    ConfigError
        On a bad parameter file or other ROS argument.
    """
    check_params_files(params_files(sys.argv if args is None else args))
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:
        raise ConfigError(f'bad ROS arguments: {rcl_reason(exc)}') from None
    return ShutdownRequest()


def rcl_reason(exc: BaseException) -> str:
    """rcl's error text without its prefix and the C source locations (``, at /project/src/parse.c:841``)."""
    text = str(exc).replace('failed to initialize rcl: ', '').strip()
    return ' '.join(part.split(', at /')[0].strip() for part in text.splitlines() if part.strip())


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
    entity: object  # a Subscription, Timer, ... (rclpy types it as an unbound TypeVar)
    while time.monotonic() - last_message < DRAIN_QUIET and time.monotonic() < end:
        try:
            handler, entity, _ = executor.wait_for_ready_callbacks(timeout_sec=DRAIN_QUIET)
        except (TimeoutException, ShutdownException):
            return
        handler()
        if handler.exception() is not None:
            raise handler.exception()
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
    try:
        stop = init_ros(args)
    except ZoneGroupError as exc:
        print(f'{name}: error: {exc}', file=sys.stderr, flush=True)
        raise SystemExit(1) from None
    try:
        node = factory()
        check_params_file_sections(node, params_files(sys.argv if args is None else args))
    except (ZoneGroupError, ParameterException) as exc:
        # ParameterException: a -p / --params-file value of the wrong type for an integer, string or bool
        # parameter (InvalidParameterTypeException), or one rclpy refuses otherwise.
        print(f'{name}: error: {exc}', file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        raise SystemExit(1) from None
    failure: BaseException | None = None
    try:
        spin_node(node, stop, (lambda: done(node)) if done is not None else None)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - what a node's finish() raises (the player's failed playback)
        failure = exc
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if failure is not None:
        what = str(failure) if isinstance(failure, ZoneGroupError) else f'{type(failure).__name__}: {failure}'
        print(f'{name}: error: {what}', file=sys.stderr, flush=True)
        raise SystemExit(1)
