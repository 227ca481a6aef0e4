"""Ground positions over DDS: real grouping / tracker / markers node processes (ROS_DOMAIN_ID 200-209).

The test plays camera and detector: it publishes CameraInfo and PedestrianArrays of people drawn from a known
camera, and checks the ground points in the GroupArrays, the warnings and invalid points for bad CameraInfo, and
the markers node's MarkerArray (added, then deleted) and ImageMarkers.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from conftest import VENV_BIN, Processes, own_node, ros_env, spin_until

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from visualization_msgs.msg import ImageMarker, Marker, MarkerArray  # noqa: E402
from zone_group_msgs.msg import Group as GroupMsg  # noqa: E402
from zone_group_msgs.msg import GroupArray, ImageBox, PedestrianArray  # noqa: E402
from zone_group_msgs.msg import Pedestrian as PedestrianMsg  # noqa: E402

from zone_group_ros.geometry import CameraModel, Mounting  # noqa: E402

DOMAIN = 200
W, H = 1280, 720
K = [1000.0, 0.0, 640.0, 0.0, 1000.0, 360.0, 0.0, 0.0, 1.0]
CAM = CameraModel.from_matrices(K, None, Mounting(1.5))
# (id, x right, z forward, height): two people walking together at 10 m, one alone 5 m to the right, one far.
PEOPLE = [(1, -0.4, 10.0, 1.70), (2, 0.5, 10.2, 1.70), (3, 5.0, 10.0, 1.70), (4, -2.0, 25.0, 1.70)]


def header(i: int) -> Header:
    h = Header(frame_id='camera_optical')
    h.stamp.sec, h.stamp.nanosec = 2000 + i, 0
    return h


def people_msg(i: int) -> PedestrianArray:
    peds = []
    for pid, x, z, height in PEOPLE:
        u, v = CAM.project([[x, 1.5, z]])[0]
        h = 1000.0 * height / z
        w = 0.4 * h
        peds.append(PedestrianMsg(id=pid, box=ImageBox(x=u - w / 2, y=v - h, width=w, height=h), score=1.0,
                                  class_name='person', visibility=1.0))
    return PedestrianArray(header=header(i), image_width=W, image_height=H, pedestrians=peds)


def camera_info(k: list[float]) -> CameraInfo:
    return CameraInfo(header=header(0), width=W, height=H, k=k, p=[0.0] * 12)


LOCATED: list[PedestrianArray] = []
DIAGNOSTICS: dict[str, str] = {}


def grouping_exchange(domain: int, processes: Processes, k: list[float] | None, method: str,
                      ) -> tuple[GroupArray, str]:
    """Start a grouping node, send CameraInfo (unless None) and pedestrians until the groups come back; stop the
    node and return the last GroupArray and the node's stderr."""
    proc = processes.start([str(VENV_BIN / 'grouping_node'), '--ros-args', '-p', f'method:={method}',
                            '-p', 'camera_height:=1.5', '-p', 'horizon_ratio:=0.0'], ros_env(domain))
    with own_node(domain, 'ground_test_driver') as (node, ex):
        info_pub = node.create_publisher(CameraInfo, '/camera/camera_info', qos_profile_sensor_data)
        ped_pub = node.create_publisher(PedestrianArray, '/pedestrians', 10)
        got: list[GroupArray] = []
        node.create_subscription(GroupArray, '/keyframe_groups', got.append, 10)
        LOCATED.clear()
        DIAGNOSTICS.clear()
        from diagnostic_msgs.msg import DiagnosticArray

        def on_diag(m: DiagnosticArray) -> None:
            for st in m.status:
                values = {kv.key: kv.value for kv in st.values}
                if values.get('messages_in', '0') != '0':
                    DIAGNOSTICS.update(values)

        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
        node.create_subscription(PedestrianArray, '/tracked_pedestrians', LOCATED.append, 10)
        assert spin_until(ex, lambda: ped_pub.get_subscription_count() >= 1 and info_pub.get_subscription_count() >= 1)
        for i in range(1, 40):
            if k is not None:
                info_pub.publish(camera_info(k))
                spin_until(ex, lambda: False, 0.2)
            ped_pub.publish(people_msg(i))
            spin_until(ex, lambda i=i: len(got) >= i and len(LOCATED) >= i, 10.0)
            if k is None or (got and got[-1].groups and got[-1].groups[0].ground.valid) or (i > 5 and got):
                break
        assert got, 'no GroupArray came back'
        spin_until(ex, lambda: bool(DIAGNOSTICS), 5.0)
    assert proc.poll() is None, 'the grouping node died'
    proc.send_signal(2)
    _, err = proc.communicate(timeout=20)
    return got[-1], err


def test_grouping_node_fills_ground_points_and_groups_in_metres(processes: Processes) -> None:
    out, _ = grouping_exchange(DOMAIN, processes, K, 'ground-dbscan')
    assert out.method == 'ground-dbscan' and out.ground_frame_id == 'camera_optical'
    members = [tuple(g.member_ids) for g in out.groups]
    assert sorted(members) == [(1, 2), (3,), (4,)]
    by = {tuple(g.member_ids): g for g in out.groups}
    pair = by[(1, 2)]
    assert pair.ground.valid and pair.ground.position.z == pytest.approx(10.1, rel=0.02)
    assert pair.ground.position.x == pytest.approx(0.05, abs=0.05)
    assert pair.extent_radius == pytest.approx(0.3 + math.hypot(0.45, 0.1), abs=0.05)
    far = by[(4,)].ground
    assert far.position.z == pytest.approx(25.0, rel=0.02) and far.sigma_range > pair.ground.sigma_range > 0
    located = LOCATED[-1]
    assert located.header.stamp.sec == out.header.stamp.sec and located.ground_frame_id == 'camera_optical'
    for p, (pid, x, z, _) in zip(located.pedestrians, PEOPLE):
        assert p.id == pid and p.ground.valid
        assert (p.ground.position.x, p.ground.position.z) == (pytest.approx(x, abs=0.02 * z), pytest.approx(z, rel=0.02))


@pytest.mark.parametrize('offset,k,message', [
    (1, [0.0] * 9, 'all zeros'),
    (2, [float('nan')] * 9, 'non-finite'),
    (3, None, 'no CameraInfo received'),
])
def test_bad_camera_info_warns_and_marks_invalid(processes: Processes, offset: int, k: list[float] | None,
                                                 message: str) -> None:
    out, err = grouping_exchange(DOMAIN + offset, processes, k, 'z-dbscan')
    assert out.groups and all(not g.ground.valid and g.extent_radius == 0.0 for g in out.groups)
    assert LOCATED and all(not p.ground.valid for p in LOCATED[-1].pedestrians)
    assert int(DIAGNOSTICS['messages_without_camera']) > 0
    assert (int(DIAGNOSTICS['bad_camera_infos']) > 0) == (k is not None)
    assert message in err and 'ground positions are marked invalid' in err, err[-2000:]
    assert 'Traceback' not in err


def group(gid: int, x: float, z: float, radius: float, valid: bool = True) -> GroupMsg:
    g = GroupMsg(id=gid, box=ImageBox(x=100.0 * gid, y=200.0, width=80.0, height=160.0), member_ids=[gid])
    g.ground.valid = valid
    g.ground.position.x, g.ground.position.y, g.ground.position.z = x, 1.5, z
    g.extent_radius = radius
    return g


def test_markers_published_and_deleted(processes: Processes) -> None:
    domain = DOMAIN + 4
    proc = processes.start([str(VENV_BIN / 'markers_node')], ros_env(domain))
    with own_node(domain, 'ground_test_driver') as (node, ex):
        pub = node.create_publisher(GroupArray, '/pedestrian_groups', 10)
        arrays: list[MarkerArray] = []
        overlays: list[ImageMarker] = []
        node.create_subscription(MarkerArray, '/pedestrian_groups/markers', arrays.append, 10)
        node.create_subscription(ImageMarker, '/pedestrian_groups/image_markers', overlays.append, 100)
        seen: dict[str, str] = {}  # the markers node's /diagnostics: it draws only once it sees our subscribers
        node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: seen.update(
            {kv.key: kv.value for st in m.status if st.name.startswith('/markers_node') for kv in st.values}), 10)
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 1 and seen.get('markers_subscribers') == '1'
                          and seen.get('image_markers_subscribers') == '1'), seen
        first = GroupArray(header=header(1), groups=[group(3, 1.0, 10.0, 0.8), group(5, -2.0, 20.0, 0.3),
                                                     group(6, 0.0, 0.0, 0.0, valid=False)],
                           ground_frame_id='camera_optical')
        first.header.frame_id = 'camera_optical'
        pub.publish(first)
        assert spin_until(ex, lambda: len(arrays) >= 1 and len(overlays) >= 1)
        added = arrays[0].markers
        cylinders = {m.id: m for m in added if m.type == Marker.CYLINDER}
        texts = {m.id: m for m in added if m.type == Marker.TEXT_VIEW_FACING}
        assert set(cylinders) == {3, 5} and {i: t.text for i, t in texts.items()} == {3: '3', 5: '5'}
        c = cylinders[3]
        assert c.action == Marker.ADD and c.header.frame_id == 'camera_optical' and c.header.stamp.sec == 2001
        assert c.scale.x == pytest.approx(1.6) and c.pose.position.x == pytest.approx(1.0)
        assert c.pose.position.z == pytest.approx(10.0)
        boxes = [o for o in overlays if o.header.stamp.sec == 2001]  # one LINE_LIST, four lines a box
        assert len(boxes) == 1 and boxes[0].type == ImageMarker.LINE_LIST and len(boxes[0].points) == 3 * 8
        assert (boxes[0].points[0].x, boxes[0].points[3].y) == (300.0, 360.0)
        assert boxes[0].header.frame_id == 'camera_optical'  # the image's frame, not renamed by the 3-D markers
        second = GroupArray(header=header(2), groups=[group(5, -2.0, 19.0, 0.3)], ground_frame_id='camera_optical')
        pub.publish(second)
        assert spin_until(ex, lambda: len(arrays) >= 2)
        deleted = [(m.ns, m.id) for m in arrays[1].markers if m.action == Marker.DELETE]
        assert sorted(deleted) == [('group_ids', 3), ('groups', 3)]
        assert [m.id for m in arrays[1].markers if m.action == Marker.ADD and m.type == Marker.CYLINDER] == [5]
    assert proc.poll() is None


def test_tracker_node_ground_points_and_velocity(processes: Processes) -> None:
    """Tracked groups carry a ground point from their box's foot line on every frame, and a velocity in m/s."""
    domain = DOMAIN + 5
    proc = processes.start([str(VENV_BIN / 'tracker_node'), '--ros-args', '-p', 'qos_reliability:=reliable',
                            '-p', 'keyframe_interval:=0', '-p', 'tracker:=kcf', '-p', 'camera_height:=1.5',
                            '-p', 'ground_frame_id:=base_footprint'], ros_env(domain))
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    rng = np.random.default_rng(0)
    background = rng.integers(0, 60, (H, W, 3)).astype(np.uint8)
    person = rng.integers(120, 255, (170, 68, 3)).astype(np.uint8)

    def image(i: int) -> Image:
        img = background.copy()
        x = 806 + 10 * i
        img[340:510, x:x + 68] = person
        msg = Image(header=header(i), height=H, width=W, encoding='bgr8', is_bigendian=0, step=W * 3)
        msg.data = img.tobytes()
        return msg

    with own_node(domain, 'ground_test_driver') as (node, ex):
        info_pub = node.create_publisher(CameraInfo, '/camera/camera_info', qos_profile_sensor_data)
        img_pub = node.create_publisher(Image, '/camera/image_raw', reliable)
        kf_pub = node.create_publisher(GroupArray, '/keyframe_groups', 10)
        got: list[GroupArray] = []
        node.create_subscription(GroupArray, '/pedestrian_groups', got.append, reliable)
        assert spin_until(ex, lambda: img_pub.get_subscription_count() >= 1 and kf_pub.get_subscription_count() >= 1
                          and info_pub.get_subscription_count() >= 1)
        time.sleep(0.5)
        for _ in range(5):
            info_pub.publish(camera_info(K))
            spin_until(ex, lambda: False, 0.1)
        kf = GroupArray(header=header(0), method='z-dbscan', keyframe=True, image_width=W, image_height=H,
                        groups=[GroupMsg(id=0, box=ImageBox(x=806.0, y=340.0, width=68.0, height=170.0),
                                         member_ids=[1])])
        kf_pub.publish(kf)
        spin_until(ex, lambda: False, 0.5)
        for i in range(6):
            img_pub.publish(image(i))
            spin_until(ex, lambda i=i: len(got) > i, 20.0)
    assert proc.poll() is None
    assert len(got) >= 5
    assert all(m.ground_frame_id == 'base_footprint' for m in got)
    g0 = got[0].groups[0].ground
    assert g0.valid and g0.position.x == pytest.approx(10.0, rel=0.05) and g0.position.z == pytest.approx(0.0, abs=1e-6)
    assert g0.position.y == pytest.approx(-2.0, abs=0.2)  # 2 m right of the camera = y -2 in base_footprint
    last = got[-1].groups[0].ground
    # 10 px per frame at 10 m, 1000 px focal length, frames 1 s apart: 0.1 m/s to the right (-y)
    assert last.velocity_valid and last.velocity.y == pytest.approx(-0.1, abs=0.05)
