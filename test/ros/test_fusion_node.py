"""The fusion node over DDS: a real fusion_node process fed two cameras' GroupArrays and TF (ROS_DOMAIN_ID 30-31).

The test plays two pipelines and the robot: it publishes the cameras' mountings (cam1 on ``/tf``, cam2 on
``/tf_static``, transient-local, before the node starts), and per step both cameras' groups with their ground
points in their own optical frames. One group stands where both cameras see it, one where only cam2 does. It
checks the fused output in base_link (one group from both cameras, one from cam2, positions, stable ids,
markers), and that bad input is warned about, counted and survived: a camera namespace that sends nothing, a
ground frame with no transform, a /tf transform that jumps.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from conftest import VENV_BIN, Processes, own_node, ros_env, spin_until

rclpy = pytest.importorskip('rclpy')
tf2_msgs = pytest.importorskip('tf2_msgs.msg', reason='tf2_msgs not built (make setup builds it)')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import TransformStamped  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402
from zone_group_msgs.msg import Group, GroupArray, ImageBox  # noqa: E402

from zone_group_ros.geometry.transform import RigidTransform, optical_transform  # noqa: E402

DOMAIN = 30
CAM1 = optical_transform('base_link', 'cam1_optical', 1.5, 0.3, 1.5, 0.0)
CAM2 = optical_transform('base_link', 'cam2_optical', 1.4, -0.5, 1.5, math.radians(-50.0))
BOTH = np.array([9.0, -2.0, 0.0])  # seen by both cameras
ONLY2 = np.array([4.0, -5.0, 0.0])  # to the right: cam2 only


def _tf_msg(t: RigidTransform) -> TransformStamped:
    m = TransformStamped()
    m.header.frame_id, m.child_frame_id = t.parent, t.child
    m.transform.translation.x, m.transform.translation.y, m.transform.translation.z = (float(v) for v in t.translation)
    q = t.rotation.as_quat()
    m.transform.rotation.x, m.transform.rotation.y, m.transform.rotation.z, m.transform.rotation.w = (float(v) for v in q)
    return m


def _group(gid: int, where: np.ndarray, camera: RigidTransform, members: int) -> Group:
    g = Group(id=gid, box=ImageBox(x=300.0, y=200.0, width=80.0, height=160.0), member_ids=list(range(members)))
    g.ground.valid = True
    g.ground.position.x, g.ground.position.y, g.ground.position.z = (float(v) for v in camera.inverse().apply(where)[0])
    g.ground.sigma_range = g.ground.sigma_lateral = 0.3
    g.extent_radius = 0.6
    return g


def _groups(step: int, frame: str, groups: list[Group]) -> GroupArray:
    msg = GroupArray(method='temporal', image_width=960, image_height=540, groups=groups)
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = 100 + step // 10, (step % 10) * 100_000_000
    return msg


def _step(msg: GroupArray) -> int:
    return round((msg.header.stamp.sec - 100) * 10 + msg.header.stamp.nanosec / 100_000_000)


def test_two_cameras_fused_in_base_link_and_bad_input_survived(processes: Processes) -> None:
    with own_node(DOMAIN, 'fusion_test_driver') as (node, ex):
        static_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
        static_pub = node.create_publisher(tf2_msgs.TFMessage, '/tf_static', static_qos)
        static_pub.publish(tf2_msgs.TFMessage(transforms=[_tf_msg(CAM2)]))  # before the node is up
        proc = processes.start([str(VENV_BIN / 'fusion_node'), '--ros-args', '-p',
                                'cameras:=[/cam1, /cam2, /cam3]', '-p', 'camera_timeout:=1.0'], ros_env(DOMAIN))
        tf_pub = node.create_publisher(tf2_msgs.TFMessage, '/tf', 10)
        pubs = {c: node.create_publisher(GroupArray, f'/{c}/pedestrian_groups', 10) for c in ('cam1', 'cam2')}
        fused: list[GroupArray] = []
        markers: list[MarkerArray] = []
        diag: dict[str, str] = {}
        node.create_subscription(GroupArray, '/pedestrian_groups_fused', fused.append, 10)
        node.create_subscription(MarkerArray, '/pedestrian_groups_fused/markers', markers.append, 10)

        def on_diag(m: DiagnosticArray) -> None:
            for st in m.status:
                if st.name.startswith('fusion_node'):
                    diag.update({kv.key: kv.value for kv in st.values})

        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
        assert spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()), 60.0)
        time.sleep(1.2)  # past camera_timeout: /cam3 is silent
        jumped = optical_transform('base_link', 'cam1_optical', 4.5, 0.3, 1.5, 0.0)
        for step in range(12):
            # step 8: one /tf sample of cam1 jumps 3 m: held back, and the next (the old pose) does not confirm it
            tf_pub.publish(tf2_msgs.TFMessage(transforms=[_tf_msg(jumped if step == 8 else CAM1)]))
            spin_until(ex, lambda: False, 0.1)
            frame2 = 'cam9_optical' if step == 5 else 'cam2_optical'  # step 5: cam2's frame has no transform
            cam1 = [_group(4, BOTH, CAM1, 3)]
            if step == 3:  # a group marked valid at a NaN point (someone else's bug): left out, counted
                cam1.append(_group(9, BOTH, CAM1, 2))
                cam1[-1].ground.position.x = float('nan')
            pubs['cam1'].publish(_groups(step, 'cam1_optical', cam1))
            pubs['cam2'].publish(_groups(step, frame2, [_group(7, BOTH, CAM2, 3), _group(8, ONLY2, CAM2, 1)]))
            spin_until(ex, lambda step=step: len(fused) > step, 5.0)
        spin_until(ex, lambda: int(diag.get('steps_out', '0')) >= 12, 5.0)
    assert proc.poll() is None, 'the fusion node died'
    proc.send_signal(2)
    _, err = proc.communicate(timeout=20)
    assert len(fused) >= 11, err[-3000:]
    ok = [m for m in fused if _step(m) not in (0, 5)]  # on step 0, cam2 may not count as alive yet
    assert len(ok) >= 9 and any(_step(m) == 8 for m in ok)
    for m in ok:
        assert m.header.frame_id == 'base_link' and m.ground_frame_id == 'base_link' and m.method == 'fused'
        by = {tuple(g.source_cameras): g for g in m.groups}
        assert sorted(by) == [('/cam1', '/cam2'), ('/cam2',)], [g.source_cameras for g in m.groups]
        both, only = by[('/cam1', '/cam2')], by[('/cam2',)]
        assert list(both.source_group_ids) == [4, 7] and list(only.source_group_ids) == [8]
        assert (both.ground.position.x, both.ground.position.y) == (pytest.approx(9.0, abs=1e-3),
                                                                    pytest.approx(-2.0, abs=1e-3))
        assert (only.ground.position.x, only.ground.position.y) == (pytest.approx(4.0, abs=1e-3),
                                                                    pytest.approx(-5.0, abs=1e-3))
    ids = {tuple(sorted((tuple(g.source_cameras), g.id) for g in m.groups)) for m in ok}
    assert len(ids) == 1, ids  # fused ids stable over the steps
    step5 = next(m for m in fused if _step(m) == 5)
    assert [list(g.source_cameras) for g in step5.groups] == [['/cam1']]  # cam2 left out, cam1 goes on
    assert any(mk.ns == 'groups' and mk.header.frame_id == 'base_link' for ma in markers for mk in ma.markers)
    assert "no transform from 'cam9_optical' to 'base_link'" in err, err[-3000:]
    assert 'does the namespace /cam3 exist' in err and 'jumped by 3.00 m' in err, err[-3000:]
    assert int(diag['no_transform']) >= 1 and int(diag['tf_jumps']) >= 1, diag
    assert int(diag['silent_camera_warnings']) >= 1 and diag['cameras_silent'] == '/cam3', diag
    assert int(diag['bad_groups']) == 1 and any(_step(m) == 3 for m in ok), diag
    assert 'Traceback' not in err
