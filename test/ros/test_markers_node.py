"""The markers node over DDS with groups that cannot be drawn as they are (issue 19 item 7, cases 13-15): a real
``markers_node`` process on ROS_DOMAIN_ID 51 (this file's). Only finite markers come out, a group id of 2**64-1
blanks neither its message nor the next, ids 1 and 2**32+1 get two markers, and ``/diagnostics`` counts the
groups it could not draw as they were."""

from __future__ import annotations

import math
import time

import pytest
from conftest import VENV_BIN, Processes, own_node, ros_env, spin_until

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from visualization_msgs.msg import ImageMarker, Marker, MarkerArray  # noqa: E402
from zone_group_msgs.msg import Group, GroupArray  # noqa: E402

DOMAIN = 51


def groups_msg(sec: int, groups: list[tuple[int, float, float, float]]) -> GroupArray:
    msg = GroupArray(ground_frame_id='camera_optical')
    msg.header.frame_id = 'camera_optical'
    msg.header.stamp.sec = sec
    for gid, x, z, radius in groups:
        g = Group(id=gid, extent_radius=radius)
        g.ground.valid = True
        g.ground.position.x, g.ground.position.z = x, z
        g.box.x, g.box.y, g.box.width, g.box.height = 10.0 + x, 20.0, 30.0, 60.0
        msg.groups.append(g)
    return msg


def finite(m: Marker) -> bool:
    return all(math.isfinite(v) for v in (m.pose.position.x, m.pose.position.y, m.pose.position.z, m.scale.x,
                                           m.scale.y, m.scale.z))


def test_bad_groups_give_finite_markers_and_are_counted(processes: Processes) -> None:
    proc = processes.start([str(VENV_BIN / 'markers_node')], ros_env(DOMAIN))
    with own_node(DOMAIN, 'markers_test_driver') as (node, ex):
        pub = node.create_publisher(GroupArray, '/pedestrian_groups', 10)
        arrays: list[MarkerArray] = []
        overlays: list[ImageMarker] = []
        diagnostics: dict[str, str] = {}
        node.create_subscription(MarkerArray, '/pedestrian_groups/markers', arrays.append, 10)
        node.create_subscription(ImageMarker, '/pedestrian_groups/image_markers', overlays.append, 100)

        def on_diag(m: DiagnosticArray) -> None:
            for status in m.status:
                if status.name.startswith('/markers_node'):
                    diagnostics.update({kv.key: kv.value for kv in status.values})

        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 1
                          and node.count_publishers('/pedestrian_groups/markers') >= 1)
        time.sleep(0.5)
        pub.publish(groups_msg(1, [(2 ** 64 - 1, 0.0, 5.0, 0.5), (1, 1.0, 6.0, math.inf),
                                   (2 ** 32 + 1, 2.0, 7.0, 1e308), (4, math.nan, 8.0, 0.5)]))
        pub.publish(groups_msg(2, [(1, 1.0, 6.5, 0.5), (2 ** 32 + 1, 2.0, 7.5, 0.5)]))
        assert spin_until(ex, lambda: len(arrays) >= 2 and diagnostics.get('messages_drawn') == '2'), diagnostics
        first, second = arrays[0].markers, arrays[1].markers
        assert all(finite(m) for m in first + second)
        cylinders = {m.id for m in first if m.ns == 'groups' and m.action == Marker.ADD}
        assert len(cylinders) == 3 and 1 in cylinders  # 2**64-1, 1, 2**32+1: three markers; NaN: none
        assert sorted(m.text for m in first if m.ns == 'group_ids') == sorted(['1', str(2 ** 32 + 1),
                                                                              str(2 ** 64 - 1)])
        assert {m.id for m in second if m.ns == 'groups' and m.action == Marker.ADD} == cylinders - {2 ** 31 - 1}
        assert [m.id for m in second if m.ns == 'groups' and m.action == Marker.DELETE] == [2 ** 31 - 1]
        assert diagnostics['groups_not_drawable'] == '3' and diagnostics['callback_errors'] == '0'
        assert spin_until(ex, lambda: len(overlays) >= 5)  # 3 + 2: the NaN box is not drawn
        assert all(math.isfinite(p.x) for o in overlays for p in o.points)
    assert proc.poll() is None
