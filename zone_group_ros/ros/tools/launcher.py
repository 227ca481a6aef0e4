"""``zone-group launch``: the whole pipeline as separate processes, without ``ros2 launch``.

Starts ``detector_node``, ``grouping_node``, ``tracker_node`` and ``markers_node`` (RViz / Foxglove markers of
``pedestrian_groups``; each its own process, parameters from one YAML
file in the ``/**/node_name: ros__parameters:`` form), optionally ``zone-group record`` and ``zone-group play``,
waits until every node is on the graph, and stops them all cleanly (SIGINT, then SIGKILL after a grace period)
on Ctrl-C or when the bag has been played and the pipeline has drained. Exits non-zero if a node died.

While it runs, a monitor node watches the image, pedestrian and group topics and times each message's arrival by
header stamp, so that per-node latency and throughput are measured by one observer (``PipelineStats``).
``launch/pipeline.launch.py`` is the equivalent for ROS installs with ``ros2 launch``.

``--namespace NS`` puts everything under ``/NS``: every node (``-r __ns:=/NS``; their topic names are relative), the
monitor, the player (the bag's ``/camera/...`` topics play on ``/NS/camera/...``) and the recorded topics
(``/NS/pedestrian_groups`` ...), so that one launch per camera runs side by side in one ROS domain. ``/diagnostics``
stays global (as in ROS); its status names carry each node's full name, and the monitor keeps its own namespace's.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from zone_group_ros.errors import ZoneGroupError
from zone_group_ros.ros.params_file import has_section_for

NODES = ('detector_node', 'grouping_node', 'tracker_node', 'markers_node')
#: recorded by --record, relative to the launch's namespace
RECORD_TOPICS = ('pedestrian_groups', 'keyframe_groups', 'pedestrians')


class LaunchError(ZoneGroupError):
    """A pipeline process failed to start or died."""


@dataclass
class PipelineStats:
    """Arrival times (monotonic seconds) by header stamp (ns) of each stage's messages, seen by one observer."""

    image: dict[int, float] = field(default_factory=dict)
    pedestrians: dict[int, float] = field(default_factory=dict)
    keyframe_groups: dict[int, float] = field(default_factory=dict)
    groups: dict[int, float] = field(default_factory=dict)
    groups_count: int = 0
    first_image: float | None = None
    last_groups: float | None = None
    #: latest /diagnostics values per status name (e.g. 'tracker_node: tracking')
    diagnostics: dict[str, dict[str, str]] = field(default_factory=dict)
    #: per node process: CPU seconds (user + system) and share of one core over the played span
    cpu: dict[str, dict[str, float]] = field(default_factory=dict)
    #: messages the launcher's own monitor failed to read (logged by its guard; the pipeline is not affected)
    monitor_callback_errors: int = 0

    def summary(self) -> dict[str, Any]:
        """Median / p95 latency per stage (ms) and output frame rate."""
        import numpy as np

        def lat(later: dict[int, float], earlier: dict[int, float]) -> dict[str, float | int]:
            diffs = [1000.0 * (later[s] - earlier[s]) for s in later if s in earlier]
            if not diffs:
                return {'n': 0}
            arr = np.array(diffs)
            return {'n': len(diffs), 'median_ms': round(float(np.median(arr)), 2),
                    'p95_ms': round(float(np.percentile(arr, 95)), 2)}

        span = (self.last_groups - self.first_image) if self.first_image and self.last_groups else 0.0
        return {
            'detector': lat(self.pedestrians, self.image),
            'grouping': lat(self.keyframe_groups, self.pedestrians),
            'tracker': lat(self.groups, self.image),
            'images_seen': len(self.image),
            'group_messages': self.groups_count,
            'output_fps': round(self.groups_count / span, 2) if span > 0 else 0.0,
            # (seconds since the first image, image -> /pedestrian_groups ms), in image order: growth over time
            'tracker_series': sorted((round(self.image[s] - (self.first_image or 0.0), 3),
                                      round(1000.0 * (self.groups[s] - self.image[s]), 2))
                                     for s in self.groups if s in self.image),
            'diagnostics': self.diagnostics,
            'cpu': self.cpu,
            'monitor_callback_errors': self.monitor_callback_errors,
        }


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU seconds of a process from /proc/<pid>/stat (Linux; psutil is not a dependency), or None."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')  # utime, stime (fields 14, 15)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``zone-group launch``."""
    parser.add_argument('--config', type=Path, help='parameter YAML for the nodes (e.g. config/synthetic.yaml)')
    parser.add_argument('--bag', type=Path, help='play this bag into the pipeline, stop when it is done')
    parser.add_argument('--record', type=Path, help=f'record {", ".join(RECORD_TOPICS)} to this MCAP bag')
    parser.add_argument('--rate', type=float, default=1.0, help='playback rate of --bag (default 1.0)')
    parser.add_argument('--image-topic', default='camera/image_raw/compressed',
                        help='image topic the monitor times, relative to --namespace (default '
                             'camera/image_raw/compressed); the bag holds it as /camera/image_raw/compressed')
    parser.add_argument('--namespace', default='', metavar='NS',
                        help='run every node, topic, the monitor, the player and the recorded topics under /NS')
    parser.add_argument('--startup-timeout', type=float, default=60.0, help='seconds to wait for the nodes')
    parser.add_argument('--drain-timeout', type=float, default=30.0,
                        help='after the bag ends, wait at most S seconds for the last /pedestrian_groups')
    parser.add_argument('--stats', type=Path, help='write the monitor statistics as JSON here')
    parser.add_argument('--expected-frames', type=int, default=0,
                        help='frames in the bag (for the progress bar and the drain; 0: from the bag)')
    parser.add_argument('--log-dir', type=Path, help='write each process log here (default: a temp dir)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')


def _venv_command(name: str) -> list[str]:
    """The console script ``name`` next to this interpreter, else on PATH."""
    exe = Path(sys.executable).parent / name
    return [str(exe)] if exe.exists() else [name]


#: the Fast DDS profile our nodes use (large UDP socket buffers for raw camera images: docs/live.md)
DDS_PROFILE = 'fastdds_live.xml'
_PROFILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def dds_profile_env() -> dict[str, str]:
    """The environment that gives the child processes config/fastdds_live.xml, unless the user set a profile."""
    if any(os.environ.get(v) for v in _PROFILE_VARS):
        return {}
    from zone_group_ros.settings.files import find_config

    try:
        path = str(find_config(DDS_PROFILE))
    except ZoneGroupError:
        return {}
    return dict.fromkeys(_PROFILE_VARS, path)


class Pipeline:
    """The node processes, the optional recorder and player, and the monitor."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.stopping: set[str] = set()
        import tempfile

        self.log_dir = args.log_dir or Path(tempfile.mkdtemp(prefix='zone_group_launch_'))
        self.log_dir.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, cmd: list[str]) -> None:
        log = open(self.log_dir / f'{name}.log', 'wb')  # noqa: SIM115 - closed with the process
        env = dict(os.environ, PYTHONUNBUFFERED='1', **dds_profile_env())
        self.procs[name] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                            start_new_session=True)

    def dead(self) -> list[str]:
        """Names of processes that exited without being asked to (the player ending on its own is normal)."""
        return [n for n, p in self.procs.items()
                if p.poll() is not None and n not in self.stopping and not (n == 'player' and p.returncode == 0)]

    def tail(self, name: str, lines: int = 15) -> str:
        path = self.log_dir / f'{name}.log'
        text = path.read_text(errors='replace') if path.exists() else ''
        return '\n'.join(text.splitlines()[-lines:])

    def stop(self, names: list[str], grace: float = 10.0) -> None:
        """SIGINT the given processes, wait, SIGKILL what is left."""
        for name in names:
            proc = self.procs.get(name)
            if proc is not None and proc.poll() is None:
                self.stopping.add(name)
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + grace
        for name in names:
            proc = self.procs.get(name)
            if proc is None:
                continue
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


class _Monitor:
    """The launcher's observer node: times every stage's messages by header stamp into :class:`PipelineStats`."""

    def __init__(self, args: argparse.Namespace, pipe: Pipeline, stats: PipelineStats) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image
        from zone_group_msgs.msg import GroupArray, PedestrianArray

        from zone_group_ros.ros.node_base import callback_errors, guard

        self.pipe = pipe
        self.stats = stats
        self.cpu_start: dict[str, tuple[float, float]] = {}  # node -> (CPU s, monotonic s) at the first image
        self.namespace = namespace(args)
        self.node = monitor = rclpy.create_node('zone_group_launch_monitor', namespace=self.namespace or None)
        reliable = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        image_type = CompressedImage if args.image_topic.endswith('compressed') else Image
        # Best effort like a camera, but deep enough that the monitor misses no image while it is busy.
        sensor = QoSProfile(depth=200, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.image_sub: Any = monitor.create_subscription(image_type, args.image_topic,
                                                          guard(monitor, 'image')(self.on_image), sensor)
        # The player sends each frame's CameraInfo with the image's stamp: a few hundred bytes that a busy monitor
        # does not fall behind on as it does on 1080p images. Once CameraInfo comes, it alone times the frames and
        # the image subscription is dropped: deserialising 1080p JPEGs at 30 fps starved the monitor on two cores
        # (bench realtime --crowd: 2.5 s stalls in its /pedestrian_groups arrival times, not in the pipeline).
        info_topic = args.image_topic.removesuffix('/compressed').rsplit('/', 1)[0] + '/camera_info'
        monitor.create_subscription(CameraInfo, info_topic, guard(monitor, 'camera_info')(self.on_camera_info),
                                    sensor)
        monitor.create_subscription(PedestrianArray, 'pedestrians', guard(monitor, 'pedestrians')(
            lambda m: _first_arrival(stats.pedestrians, m)), reliable)
        monitor.create_subscription(GroupArray, 'keyframe_groups', guard(monitor, 'keyframe_groups')(
            lambda m: _first_arrival(stats.keyframe_groups, m)), reliable)
        monitor.create_subscription(GroupArray, 'pedestrian_groups', guard(monitor, 'pedestrian_groups')(
            self.on_groups), reliable)
        monitor.create_subscription(DiagnosticArray, '/diagnostics', guard(monitor, 'diagnostics')(
            self.on_diagnostics), 50)
        # a message the monitor cannot read is logged and counted (summary: monitor_callback_errors), never fatal
        self.callback_errors = callback_errors(monitor)

    def on_image(self, msg: Any) -> None:
        now = time.monotonic()
        stamp = _stamp_ns(msg)
        self.stats.image[stamp] = min(self.stats.image.get(stamp, now), now)
        if self.stats.first_image is None:
            self.stats.first_image = now
            self.cpu_start.update(self.cpu_snapshot())

    def on_camera_info(self, msg: Any) -> None:
        self.on_image(msg)
        if self.image_sub is not None:
            self.node.destroy_subscription(self.image_sub)
            self.image_sub = None

    def on_groups(self, msg: Any) -> None:
        now = time.monotonic()
        self.stats.groups.setdefault(_stamp_ns(msg), now)
        self.stats.groups_count += 1
        self.stats.last_groups = now

    def on_diagnostics(self, msg: Any) -> None:
        # /diagnostics is global: keep this launch's nodes' statuses ('/NS/tracker_node: tracking'), by their
        # name in the namespace ('tracker_node: tracking')
        prefix = f'{self.namespace}/'
        for status in msg.status:
            name = str(status.name)
            if name.startswith(prefix) and '/' not in name[len(prefix):].split(':', 1)[0]:
                self.stats.diagnostics[name[len(prefix):]] = {kv.key: kv.value for kv in status.values}

    def cpu_snapshot(self) -> dict[str, tuple[float, float]]:
        """CPU seconds and monotonic time now, per node process."""
        now = time.monotonic()
        return {n: (c, now) for n in NODES if n in self.pipe.procs
                for c in [cpu_seconds(self.pipe.procs[n].pid)] if c is not None}

    def record_cpu(self) -> None:
        """Each node's CPU use over first image -> last /pedestrian_groups (the nodes idle after it)."""
        for name, (c1, _) in self.cpu_snapshot().items():
            if name in self.cpu_start:
                c0, t0 = self.cpu_start[name]
                t1 = self.stats.last_groups or time.monotonic()
                self.stats.cpu[name] = {'cpu_s': round(c1 - c0, 2),
                                        'cpu_percent': round(100.0 * (c1 - c0) / max(t1 - t0, 1e-6), 1)}

    def spin_for(self, seconds: float) -> None:
        import rclpy

        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.05)

    def check_alive(self) -> None:
        """Raise LaunchError naming every process that died, with the tail of its log."""
        dead = self.pipe.dead()
        if dead:
            raise LaunchError('; '.join(f'{n} exited with code {self.pipe.procs[n].returncode}:\n{self.pipe.tail(n)}'
                                        for n in dead))

    def wait_for(self, cond: Callable[[], bool], timeout: float, what: str) -> None:
        """Spin until ``cond()``; LaunchError after ``timeout`` seconds or when a process dies."""
        deadline = time.monotonic() + timeout
        while not cond():
            self.check_alive()
            if time.monotonic() > deadline:
                raise LaunchError(f'{what} within {timeout} s')
            self.spin_for(0.2)

    def spin_while(self, cond: Callable[[], bool], bar: Any, deadline: float = float('inf')) -> None:
        """Spin while ``cond()`` and before ``deadline`` (monotonic s), moving the progress bar along."""
        while cond() and time.monotonic() < deadline:
            self.spin_for(0.2)
            if bar is not None:
                bar.update(self.stats.groups_count - bar.n)
            self.check_alive()


def namespace(args: argparse.Namespace) -> str:
    """``--namespace`` as an absolute namespace (``/cam1``), or ``''`` for none."""
    name = str(getattr(args, 'namespace', '') or '').strip('/')
    return f'/{name}' if name else ''


def bag_topic(topic: str) -> str:
    """The name a bag holds a topic under: a relative name is the un-namespaced absolute one."""
    return topic if topic.startswith('/') else f'/{topic}'


def _stamp_ns(msg: Any) -> int:
    """A message's header stamp in nanoseconds."""
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _first_arrival(arrivals: dict[int, float], msg: Any) -> None:
    """Note when the first message with this header stamp arrived (monotonic seconds)."""
    arrivals.setdefault(_stamp_ns(msg), time.monotonic())


def run(args: argparse.Namespace) -> int:
    """Run the pipeline; returns 0 when everything ran and stopped cleanly."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    expected = _check_inputs(args)
    pipe = Pipeline(args)
    stats = PipelineStats()
    rclpy.init()
    monitor = _Monitor(args, pipe, stats)
    bar = None
    code = 0
    try:
        _start_nodes(args, pipe, monitor)
        if args.bag is None:
            print('launch: running; Ctrl-C stops', file=sys.stderr)
            monitor.spin_while(lambda: True, None)
        if not args.no_progress:
            from tqdm import tqdm

            bar = tqdm(total=expected or None, desc='frames', unit='frame', file=sys.stderr)
        _play_and_drain(args, pipe, monitor, expected, bar)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    except LaunchError as exc:
        print(f'zone-group launch: error: {exc}', file=sys.stderr)
        code = 1
    finally:
        if bar is not None:
            bar.update(stats.groups_count - bar.n)
            bar.close()
        code = _stop_all(args, pipe, stats, expected, code)
        monitor.node.destroy_node()
        rclpy.try_shutdown()
    print(json.dumps({k: v for k, v in stats.summary().items() if k not in ('tracker_series', 'diagnostics')}),
          file=sys.stderr)
    return code


def _check_inputs(args: argparse.Namespace) -> int:
    """Refuse a missing config or bag, or a namespace ROS refuses; returns the number of frames expected (0:
    unknown)."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    if namespace(args):
        try:
            validate_namespace(namespace(args))
        except InvalidNamespaceException as exc:
            reason = str(exc).splitlines()[0].rstrip(':')
            raise LaunchError(f'invalid --namespace {args.namespace!r}: {reason}') from None
    if args.config is not None and not args.config.is_file():
        raise LaunchError(f'config file not found: {args.config}')
    if args.bag is not None and not args.bag.exists():
        raise LaunchError(f'bag not found: {args.bag}')
    expected: int = args.expected_frames
    if args.bag is not None and expected <= 0:
        expected = _count_images(args.bag, bag_topic(args.image_topic))
    return expected


def _start_nodes(args: argparse.Namespace, pipe: Pipeline, monitor: _Monitor) -> None:
    """Start the node processes (and the recorder) and wait until they are on the graph."""
    ns = namespace(args)
    for node in NODES:
        # a node gets the file only when the file has a section for it (the nodes refuse a
        # parameter file that would apply nothing to them: ros/params_file.py)
        node_args = ['--ros-args', '-r', f'__ns:={ns}'] if ns else []
        if args.config is not None and has_section_for(args.config, f'{ns}/{node}'):
            node_args = [*(node_args or ['--ros-args']), '--params-file', str(args.config)]
        pipe.start(node, _venv_command(node) + node_args)
    monitor.wait_for(lambda: _nodes_up(monitor.node, NODES, ns or '/'), args.startup_timeout,
                     f'nodes {", ".join(NODES)} did not all come up')
    print(f'launch: {", ".join(NODES)} up (logs: {pipe.log_dir})', file=sys.stderr)
    if args.record is not None:
        # The monitor and the markers node subscribe /pedestrian_groups too: wait for the recorder's own.
        pipe.start('recorder', [*_venv_command('zone-group'), 'record', '--out', str(args.record), '--topics',
                                *(f'{ns}/{t}' for t in RECORD_TOPICS)])
        monitor.wait_for(lambda: any(i.node_name == 'bag_recorder' for i in
                                     monitor.node.get_subscriptions_info_by_topic(f'{ns}/pedestrian_groups')),
                         args.startup_timeout, 'the recorder did not subscribe')


def _play_and_drain(args: argparse.Namespace, pipe: Pipeline, monitor: _Monitor, expected: int, bar: Any) -> None:
    """Play the bag, then wait until every image has its /pedestrian_groups (or ``--drain-timeout``)."""
    stats = monitor.stats
    # The player waits until the detector, the tracker and this monitor subscribe to the images, so that no
    # frame is published before the pipeline can receive it, then a second more: DDS discovery is not
    # symmetric, and a best-effort reader that the writer has matched may not have matched the writer yet.
    pipe.start('player', [*_venv_command('zone-group'), 'play', str(args.bag), '--rate', str(args.rate),
                          '--wait-subscribers', '3', '--wait-topics', bag_topic(args.image_topic),
                          '--wait-timeout', '60', '--delay', '1.0', '--namespace', namespace(args)])
    player = pipe.procs['player']
    monitor.spin_while(lambda: player.poll() is None, bar)
    if player.returncode != 0:
        raise LaunchError(f'player exited with code {player.returncode}:\n{pipe.tail("player")}')
    pipe.stopping.add('player')
    # Drain: wait for one /pedestrian_groups per image, or until the pipeline has gone quiet.
    def drained() -> bool:
        target = expected or len(stats.image)
        return bool(target) and stats.groups_count >= target

    monitor.spin_while(lambda: not drained(), bar, time.monotonic() + args.drain_timeout)
    monitor.record_cpu()
    monitor.spin_for(1.2)  # the recorder gets the last messages too (and the monitor the last /diagnostics)
    monitor.stats.monitor_callback_errors = monitor.callback_errors.total


def _stop_all(args: argparse.Namespace, pipe: Pipeline, stats: PipelineStats, expected: int, code: int) -> int:
    """Stop every process, report what died or what is missing, write ``--stats``; returns the exit code."""
    pipe.stop(['player'])
    pipe.stop(list(NODES))
    pipe.stop(['recorder'], grace=20.0)
    died = [n for n in pipe.dead() if n != 'player']
    if died and code == 0:
        print(f'zone-group launch: error: {", ".join(died)} died', file=sys.stderr)
        code = 1
    if code == 0 and expected and stats.groups_count < expected:
        # Reported, not fatal: a live-camera user may run best-effort QoS on purpose.
        print(f'zone-group launch: warning: {expected - stats.groups_count} of {expected} images got no '
              f'/pedestrian_groups message within --drain-timeout; with best-effort image QoS a loaded '
              f'machine drops frames (the shipped configs use reliable); see the node logs in {pipe.log_dir}',
              file=sys.stderr)
    if stats.monitor_callback_errors:
        print(f'zone-group launch: warning: the monitor failed to read {stats.monitor_callback_errors} messages '
              '(its timings miss them; see the log above)', file=sys.stderr)
    if args.stats is not None:
        args.stats.parent.mkdir(parents=True, exist_ok=True)
        args.stats.write_text(json.dumps({'expected_frames': expected, **stats.summary()}, indent=2))
    return code


def _nodes_up(node: Any, names: tuple[str, ...], ns: str = '/') -> bool:
    present = set(node.get_node_names_and_namespaces())
    return all((n, ns) in present for n in names)


def _count_images(bag: Path, topic: str) -> int:
    """Messages on the image topic of a bag (0 if it cannot be counted)."""
    try:
        from rosbags.highlevel import AnyReader

        with AnyReader([bag]) as reader:
            return sum(c.msgcount for c in reader.connections if c.topic == topic)
    except Exception:  # noqa: BLE001 - the count only feeds the progress bar and the drain
        return 0
