"""``zone-group bench transport``: are raw camera images delivered? Default middleware vs our Fast DDS profile.

A camera process (this module run with ``--camera``: a stand-in for a third-party driver, always on the
middleware's defaults, no profile of ours) publishes raw bgr8 images best-effort at the camera rate; a
``tracker_node`` process receives them, once on the defaults and once with ``config/fastdds_live.xml``
(``FASTRTPS_DEFAULT_PROFILES_FILE``, what ``zone-group launch`` sets). This process listens on the tracker's
``/pedestrian_groups`` (reliable, as the node offers it) and ``/diagnostics``. Per size and receiver it prints:
images sent, answered on ``/pedestrian_groups`` (%), and what the tracker counted of the missing ones:
``input_gaps`` (by stamp spacing), ``messages_lost`` (the middleware's lost-sample event), ``skipped_frames``.
Also printed: the load average and ``net.core.rmem_max`` (the kernel's cap on socket buffers: the profile's 32 MB
need it raised, docs/live.md). Run it in a private network namespace when others use DDS on the machine.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

DEFAULT_SIZES = ('960x540', '1920x1080')
_PROFILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
_STATUS = 'tracker_node: tracking'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``zone-group bench transport`` (defaults: 2 sizes x 2 receivers x 60 s, about 5 minutes)."""
    parser.add_argument('--sizes', nargs='+', default=list(DEFAULT_SIZES), help='WxH (default 960x540 1920x1080)')
    parser.add_argument('--seconds', type=float, default=60.0, help='seconds of camera stream per run (default 60)')
    parser.add_argument('--fps', type=float, default=30.0, help='camera rate (default 30)')
    parser.add_argument('--receivers', nargs='+', default=['default', 'profile'], choices=('default', 'profile'),
                        help='tracker on the middleware defaults and/or with config/fastdds_live.xml')
    parser.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', '0') or 0),
                        help='ROS_DOMAIN_ID of the runs (default: $ROS_DOMAIN_ID or 0)')
    parser.add_argument('--set', nargs='*', default=[], metavar='PARAM:=VALUE',
                        help='extra tracker_node parameters, e.g. qos_depth:=100')
    parser.add_argument('--camera', nargs=4, metavar=('W', 'H', 'SECONDS', 'FPS'), help=argparse.SUPPRESS)


def _camera(width: int, height: int, seconds: float, fps: float) -> int:
    """The camera process: best-effort bgr8 images on /camera/image_raw, middleware defaults; prints the count."""
    import numpy as np
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image

    rclpy.init()
    node = rclpy.create_node('bench_camera')
    pub = node.create_publisher(Image, '/camera/image_raw', qos_profile_sensor_data)
    data = np.random.default_rng(0).integers(0, 255, (height, width, 3), dtype=np.uint8).tobytes()
    end = time.monotonic() + 60.0
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.05)
    time.sleep(2.0)  # let the subscription's side match too
    n = int(round(seconds * fps))
    t0 = time.monotonic()
    for i in range(n):
        msg = Image(height=height, width=width, encoding='bgr8', step=width * 3)
        stamp = 1000.0 + i / fps
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int(round((stamp % 1.0) * 1e9)) % 1_000_000_000
        msg.header.frame_id = 'camera_optical'
        msg.data = data
        pub.publish(msg)
        delay = t0 + (i + 1) / fps - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    print(f'sent {n} {time.monotonic() - t0:.2f}', flush=True)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _profile() -> str:
    from zone_group_ros.settings.files import find_config

    return str(find_config('fastdds_live.xml'))


def _one(width: int, height: int, receiver: str, args: argparse.Namespace) -> dict[str, Any]:
    """One run: tracker node (receiver's environment), camera process (defaults), this process listening."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from zone_group_msgs.msg import GroupArray

    from zone_group_ros.ros.tools.scripts import console_script

    base = {k: v for k, v in os.environ.items() if k not in _PROFILE_VARS}
    base['ROS_DOMAIN_ID'] = str(args.domain)
    tracker_env = dict(base, **(dict.fromkeys(_PROFILE_VARS, _profile()) if receiver == 'profile' else {}))
    tracker = subprocess.Popen([console_script('tracker_node'), '--ros-args', '-p', 'keyframe_interval:=0',
                                '-p', 'camera_info_required:=false',
                                *[a for p in args.set for a in ('-p', p)]], env=tracker_env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=args.domain)
    node = rclpy.create_node('bench_transport', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    answered: set[tuple[int, int]] = set()
    diag: dict[str, str] = {}

    def on_groups(msg: GroupArray) -> None:
        answered.add((msg.header.stamp.sec, msg.header.stamp.nanosec))

    def on_diag(msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name.endswith(_STATUS):
                diag.update({kv.key: kv.value for kv in s.values})

    node.create_subscription(GroupArray, '/pedestrian_groups', on_groups,
                             QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)
    camera = subprocess.Popen([sys.executable, '-m', 'zone_group_ros.bench.transport', '--camera', str(width),
                               str(height), str(args.seconds), str(args.fps)], env=base,
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        end = time.monotonic() + 6.0 * args.seconds + 120.0  # a starved camera process sends slower than its rate
        while camera.poll() is None and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        quiet = time.monotonic() + 3.0  # the last answers and one more /diagnostics
        while time.monotonic() < quiet:
            executor.spin_once(timeout_sec=0.05)
        out = camera.stdout.read() if camera.stdout is not None else ''
        sent = int(out.split()[1]) if out.startswith('sent') else 0
        return {'size': f'{width}x{height}', 'receiver': receiver, 'sent': sent, 'answered': len(answered),
                'received': diag.get('images_received', '?'), 'input_gaps': diag.get('input_gaps', '?'),
                'messages_lost': diag.get('messages_lost', '?'), 'skipped': diag.get('skipped_frames', '?'),
                'camera_s': float(out.split()[2]) if out.startswith('sent') else 0.0}
    finally:
        for proc in (camera, tracker):
            if proc.poll() is None:
                proc.send_signal(2)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def run(args: argparse.Namespace) -> int:
    """Print default vs profile side by side, per image size."""
    if args.camera:
        w, h, seconds, fps = args.camera
        return _camera(int(w), int(h), float(seconds), float(fps))
    rmem = Path('/proc/sys/net/core/rmem_max')
    print(f"net.core.rmem_max {rmem.read_text().strip() if rmem.exists() else '?'}; load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}; {args.seconds:g} s at {args.fps:g} fps, bgr8, "
          f"best-effort, camera on the middleware defaults; tracker {' '.join(args.set) or 'defaults'}", flush=True)
    print(f"{'size':>10} {'receiver':>8} {'sent':>6} {'answered':>9} {'%':>6} {'received':>8} {'input_gaps':>10} "
          f"{'lost':>6} {'skipped':>7} {'camera_s':>8}", flush=True)
    for size in args.sizes:
        width, height = (int(v) for v in size.lower().split('x'))
        for receiver in args.receivers:
            r = _one(width, height, receiver, args)
            pct = 100.0 * r['answered'] / r['sent'] if r['sent'] else 0.0
            print(f"{r['size']:>10} {r['receiver']:>8} {r['sent']:>6} {r['answered']:>9} {pct:>6.1f} "
                  f"{r['received']:>8} {r['input_gaps']:>10} {r['messages_lost']:>6} {r['skipped']:>7} "
                  f"{r['camera_s']:>8.1f}", flush=True)
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    return 0


if __name__ == '__main__':
    parser = argparse.ArgumentParser(prog='zone-group bench transport')
    add_arguments(parser)
    raise SystemExit(run(parser.parse_args()))
