"""TF mounting over DDS: a real grouping node reads its camera's height, pitch and pose on the vehicle from
/tf_static and publishes ground points in base_link; without a transform it falls back to its parameters with a
counted warning (ROS_DOMAIN_ID 32)."""

from __future__ import annotations

import math

import pytest
from conftest import VENV_BIN, Processes, own_node, ros_env, spin_until
from diagnostic_msgs.msg import DiagnosticArray

rclpy = pytest.importorskip('rclpy')
tf2_msgs = pytest.importorskip('tf2_msgs.msg', reason='tf2_msgs not built (make setup builds it)')

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import CameraInfo  # noqa: E402
from test_fusion_node import _tf_msg  # noqa: E402
from test_ground_dds import PEOPLE, K, camera_info, people_msg  # noqa: E402
from zone_group_msgs.msg import GroupArray, PedestrianArray  # noqa: E402

from zone_group_ros.geometry.transform import optical_transform  # noqa: E402

DOMAIN = 32
# the test's camera (test_ground_dds: level, 1.5 m up) 2 m ahead of base_link and 0.5 m to its left
MOUNT = optical_transform('base_link', 'camera_optical', 2.0, 0.5, 1.5, 0.0)


def test_mounting_from_tf_static_and_the_fallback_before_it(processes: Processes) -> None:
    # wrong height parameter: the transform's 1.5 m must win once it is there
    proc = processes.start([str(VENV_BIN / 'grouping_node'), '--ros-args', '-p', 'method:=z-dbscan',
                            '-p', 'camera_height:=1.0', '-p', 'horizon_ratio:=0.0', '-p', 'height_cue:=false'], ros_env(DOMAIN))
    with own_node(DOMAIN, 'tf_mounting_test_driver') as (node, ex):
        info_pub = node.create_publisher(CameraInfo, '/camera/camera_info', qos_profile_sensor_data)
        ped_pub = node.create_publisher(PedestrianArray, '/pedestrians', 10)
        static_pub = node.create_publisher(tf2_msgs.TFMessage, '/tf_static', QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        located: list[PedestrianArray] = []
        node.create_subscription(PedestrianArray, '/tracked_pedestrians', located.append, 10)
        node.create_subscription(GroupArray, '/keyframe_groups', lambda m: None, 10)
        fallbacks: list[int] = []  # the grouping node's /diagnostics count of messages located from the parameters
        node.create_subscription(DiagnosticArray, '/diagnostics', lambda a: fallbacks.extend(
            int(kv.value) for st in a.status for kv in st.values if kv.key == 'mounting_from_parameters'), 10)
        assert spin_until(ex, lambda: ped_pub.get_subscription_count() >= 1 and info_pub.get_subscription_count() >= 1)

        def exchange(i: int) -> PedestrianArray:
            info_pub.publish(camera_info(K))
            spin_until(ex, lambda: False, 0.2)
            ped_pub.publish(people_msg(i))
            assert spin_until(ex, lambda: len(located) >= i, 20.0)
            return located[-1]

        before = next(m for i in range(1, 10) if (m := exchange(i)).pedestrians[0].ground.valid)
        static_pub.publish(tf2_msgs.TFMessage(transforms=[_tf_msg(MOUNT)]))
        assert spin_until(ex, lambda: bool(fallbacks) and fallbacks[-1] >= 1, 10.0), fallbacks  # counted
        n = len(located)
        after = None
        for i in range(n + 1, n + 15):
            m = exchange(i)
            if m.ground_frame_id == 'base_link':
                after = m
                break
    assert proc.poll() is None, 'the grouping node died'
    proc.send_signal(2)
    _, err = proc.communicate(timeout=20)
    assert before.ground_frame_id == 'camera_optical'  # the parameters' frame: the optical one
    z_param = before.pedestrians[0].ground.position.z
    assert z_param == pytest.approx(PEOPLE[0][2] * 1.0 / 1.5, rel=0.03)  # the wrong height shows (foot line only)
    assert after is not None, err[-2000:]
    for p, (_, x, z, _) in zip(after.pedestrians, PEOPLE, strict=True):
        assert p.ground.valid
        # base_link: x = 2 + forward, y = 0.5 - right, z = 0 (the ground)
        assert p.ground.position.x == pytest.approx(2.0 + z, rel=0.02)
        assert p.ground.position.y == pytest.approx(0.5 - x, abs=0.02 * z)
        assert p.ground.position.z == pytest.approx(0.0, abs=1e-6)
    assert "no transform from 'camera_optical' to 'base_link'" in err and 'camera_height/pitch/roll' in err
    assert 'camera mounting from TF: camera_optical on base_link: height 1.500 m' in err
    assert 'Traceback' not in err and math.isfinite(z_param)
