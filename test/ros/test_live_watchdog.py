"""The input watchdog over DDS: tracker and detector nodes say OK while the camera streams, WARN once it stops.

The test is the camera: best-effort raw images at 30 fps (as camera drivers publish them), then nothing. Both
nodes' /diagnostics must go to WARN or worse within 2 s of the last image, under their own status names; the
tracker's output must say STATE_NO_KEYFRAME_YET (no grouping node runs here) and count no gaps.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from conftest import VENV_BIN, Processes, ros_env, spin_until

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from zone_group_msgs.msg import GroupArray  # noqa: E402

DOMAIN = 40
W, H = 160, 120
FPS = 30.0


def image_msg(i: int) -> Image:
    h = Header(frame_id='camera_optical')
    t = 2000.0 + i / FPS
    h.stamp.sec, h.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9)) % 1_000_000_000
    msg = Image(header=h, height=H, width=W, encoding='bgr8', is_bigendian=0, step=W * 3)
    msg.data = np.random.default_rng(i).integers(0, 255, (H, W, 3), dtype=np.uint8).tobytes()
    return msg


def test_camera_stopped_is_warned_within_2_s(processes: Processes) -> None:
    env = ros_env(DOMAIN)
    tracker = processes.start([str(VENV_BIN / 'tracker_node'), '--ros-args', '-p', 'keyframe_interval:=0',
                               '-p', 'camera_info_required:=false', '-p', 'max_latency:=0.0'], env)
    detector = processes.start([str(VENV_BIN / 'detector_node'), '--ros-args', '-p', 'backend:=ground_truth',
                                '-p', 'keyframe_interval:=1000'], env)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    node = rclpy.create_node('live_watchdog_test', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        latest: dict[str, tuple[float, DiagnosticStatus]] = {}

        def on_diag(msg: DiagnosticArray) -> None:
            for s in msg.status:
                latest[s.name] = (time.monotonic(), s)

        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)
        out: list[GroupArray] = []
        node.create_subscription(GroupArray, '/pedestrian_groups', out.append,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        pub = node.create_publisher(Image, '/camera/image_raw', qos_profile_sensor_data)
        assert spin_until(executor, lambda: pub.get_subscription_count() >= 2, 60.0), \
            f'nodes not discovered (tracker {tracker.poll()}, detector {detector.poll()})'
        spin_until(executor, lambda: False, 1.0)
        names = ('/tracker_node: tracking', '/detector_node: detection')  # the nodes' full names
        start = time.monotonic()
        i = 0
        while time.monotonic() - start < 4.0:  # stream 4 s at 30 fps
            pub.publish(image_msg(i))
            i += 1
            spin_until(executor, lambda: False, max(0.0, start + i / FPS - time.monotonic()))
        stopped = time.monotonic()
        streaming = {n: latest[n][1] for n in names if n in latest and latest[n][0] > stopped - 1.5}
        assert set(streaming) == set(names), f'no recent /diagnostics from {set(names) - set(streaming)}'
        for n, s in streaming.items():
            assert s.level == DiagnosticStatus.OK, f'{n} not OK while streaming: {s.message}'

        def warned() -> bool:
            return all(n in latest and latest[n][0] > stopped and latest[n][1].level >= DiagnosticStatus.WARN
                       for n in names)

        assert spin_until(executor, warned, 2.0), {n: (latest[n][1].level, latest[n][1].message) for n in names}
        for n in names:
            assert 'image stopped' in latest[n][1].message
        values = {kv.key: kv.value for kv in latest[names[0]][1].values}
        assert int(values['image.received']) == int(values['images_received']) > 0
        assert out and all(m.state == GroupArray.STATE_NO_KEYFRAME_YET and not m.groups for m in out)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
