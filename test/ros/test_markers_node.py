"""The markers node over DDS with groups that cannot be drawn as they are (issue 19 item 7, cases 13-15): a real
``markers_node`` process on ROS_DOMAIN_ID 51 and 52 (this file's). Only finite markers come out, a group id of 2**64-1
blanks neither its message nor the next, ids 1 and 2**32+1 get two markers, and ``/diagnostics`` counts the
groups it could not draw as they were."""

from __future__ import annotations

import math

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
        # the node draws only for subscribers (lazy): wait until it sees ours
        assert spin_until(ex, lambda: diagnostics.get('markers_subscribers') == '1'
                          and diagnostics.get('image_markers_subscribers') == '1'), diagnostics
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
        assert spin_until(ex, lambda: len(overlays) >= 2)  # one per message
        assert [len(o.points) for o in overlays] == [3 * 8, 2 * 8]  # 3 + 2 boxes: the NaN box is not drawn
        assert all(math.isfinite(p.x) for o in overlays for p in o.points)
    assert proc.poll() is None


def test_markers_keep_the_message_frame_and_reuse_their_objects() -> None:
    from zone_group_ros.ros import markers_node as mod

    msg = groups_msg(3, [(1, 0.0, 5.0, 0.5), (2, 1.0, 6.0, 0.5)])
    msg.header.frame_id, msg.ground_frame_id = 'camera_optical', 'base_link'
    ids, pool = mod.MarkerIds(), {}
    markers, shown = mod.group_markers(msg, set(), 1.8, ids, pool)
    assert {m.header.frame_id for m in markers.markers} == {'base_link'}
    assert msg.header.frame_id == 'camera_optical'  # not renamed by the markers' header
    assert mod.box_overlays(msg, 2.0).header.frame_id == 'camera_optical'
    first_cylinder = next(m for m in markers.markers if m.ns == mod.NS_GROUPS and m.id == 1)
    assert len(pool) == 4
    moved = groups_msg(4, [(1, 3.0, 7.0, 0.5)])
    moved.ground_frame_id = 'base_link'
    again, shown = mod.group_markers(moved, shown, 1.8, ids, pool)
    cylinder = next(m for m in again.markers if m.ns == mod.NS_GROUPS and m.action == Marker.ADD)
    assert cylinder is first_cylinder and cylinder.pose.position.x == 3.0 and cylinder.header.stamp.sec == 4
    assert [(m.ns, m.id) for m in again.markers if m.action == Marker.DELETE] == [('groups', 2), ('group_ids', 2)]
    assert len(pool) == 2 and shown == {1}  # group 2's markers left the pool with their DELETE


def test_nothing_is_drawn_for_nobody_and_that_is_counted(processes: Processes) -> None:
    proc = processes.start([str(VENV_BIN / 'markers_node')], ros_env(DOMAIN + 1))
    with own_node(DOMAIN + 1, 'markers_test_driver') as (node, ex):
        pub = node.create_publisher(GroupArray, '/pedestrian_groups', 10)
        diagnostics: dict[str, str] = {}

        def on_diag(m: DiagnosticArray) -> None:
            for status in m.status:
                if status.name.startswith('/markers_node'):
                    diagnostics.update({kv.key: kv.value for kv in status.values})

        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 1 and 'messages_in' in diagnostics)
        for sec in range(3):
            pub.publish(groups_msg(sec, [(1, 0.0, 5.0, 0.5)]))
        assert spin_until(ex, lambda: diagnostics.get('messages_in') == '3'), diagnostics
        assert diagnostics['messages_unwatched'] == '3' and diagnostics['messages_drawn'] == '0'
        assert diagnostics['markers_subscribers'] == '0' and diagnostics['callback_errors'] == '0'
    assert proc.poll() is None
