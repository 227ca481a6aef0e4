"""Markers node: the groups for RViz (3-D MarkerArray) and Foxglove's image panel (ImageMarker overlays).

Subscribes ``input_topic`` (default ``/pedestrian_groups``, GroupArray) and publishes, per message:

* ``markers_topic`` (default ``/pedestrian_groups/markers``, ``visualization_msgs/MarkerArray``): per group with a
  valid ground position, a CYLINDER at it (diameter 2 x ``extent_radius``, ``cylinder_height`` tall, standing on the
  ground) and its id as TEXT_VIEW_FACING above it; a group that is no longer there (or lost its position) gets
  a DELETE of both. Frame = the message's ``ground_frame_id``, stamp = its header's. Namespaces ``groups`` and
  ``group_ids``, marker id = group id.
* ``image_markers_topic`` (default ``/pedestrian_groups/image_markers``, ``visualization_msgs/ImageMarker``): one
  closed LINE_STRIP per group box, in image pixels, header = the message's (Foxglove matches overlays to the
  image by stamp; RViz never displays ImageMarker: ros-visualization/rviz issue 125). ImageMarker has no text
  type, so the ids are in the 3-D markers only.

Ground positions in the camera's optical frame (y down) are drawn with the cylinder's axis along -y; in a
base_footprint-style frame (z up) along z.

``/diagnostics`` (every :data:`DIAGNOSTICS_PERIOD` seconds): messages drawn, markers published, and the callback
errors: the callback is guarded (``node_base.guard``), so that a message that cannot be drawn is logged, counted
(``callback_errors.groups``) and the node goes on with the next.
"""

from __future__ import annotations

import colorsys
from typing import Any

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
from rclpy.node import Node
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import ImageMarker, Marker, MarkerArray
from zone_group_msgs.msg import GroupArray

from zone_group_ros.ros.node_base import (
    QOS_OVERRIDES,
    callback_errors,
    declare_parameter_table,
    guard,
    run_node,
    watch_parameters,
)
from zone_group_ros.settings.spec import ParamSpec, ParamTable, validate

PARAMETERS = ParamTable((
    ParamSpec('input_topic', 'pedestrian_groups', 'groups to draw (zone_group_msgs/GroupArray); read at start-up',
              read_only=True),
    ParamSpec('markers_topic', 'pedestrian_groups/markers', 'RViz markers (visualization_msgs/MarkerArray); read '
              'at start-up', read_only=True),
    ParamSpec('image_markers_topic', 'pedestrian_groups/image_markers', 'box overlays for Foxglove '
              '(visualization_msgs/ImageMarker, one per group); read at start-up', read_only=True),
    ParamSpec('cylinder_height', 1.8, 'height of a group cylinder, metres, > 0', minimum=0.0, exclusive_minimum=True),
    ParamSpec('line_width', 2.0, 'box outline width in the image overlays, pixels, > 0', minimum=0.0,
              exclusive_minimum=True),
))
NS_GROUPS, NS_IDS, NS_BOXES = 'groups', 'group_ids', 'group_boxes'
#: seconds between /diagnostics messages
DIAGNOSTICS_PERIOD = 1.0


def validate_values(values: dict[str, Any]) -> dict[str, Any]:
    """The node's parameter values checked and converted; raises ConfigError naming the first bad one."""
    return validate(PARAMETERS, values)


def group_color(gid: int, alpha: float = 0.6) -> ColorRGBA:
    """A stable colour per group id (golden-ratio hue steps)."""
    r, g, b = colorsys.hsv_to_rgb((gid * 0.618034) % 1.0, 0.8, 0.95)
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(alpha))


def group_markers(msg: GroupArray, previous: set[int], cylinder_height: float) -> tuple[MarkerArray, set[int]]:
    """The MarkerArray of one GroupArray and the set of ids it shows; ``previous`` are the ids shown before."""
    out = MarkerArray()
    frame = msg.ground_frame_id or msg.header.frame_id
    z_up = bool(msg.ground_frame_id) and msg.ground_frame_id != msg.header.frame_id
    shown: set[int] = set()
    for g in msg.groups:
        if not g.ground.valid:
            continue
        gid = int(g.id)
        shown.add(gid)
        p = g.ground.position
        cyl = Marker(header=msg.header, ns=NS_GROUPS, id=gid, type=Marker.CYLINDER, action=Marker.ADD)
        cyl.header.frame_id = frame
        cyl.lifetime = Duration()
        d = max(2.0 * float(g.extent_radius), 0.1)
        cyl.scale.x = cyl.scale.y = d
        cyl.scale.z = float(cylinder_height)
        cyl.pose.position.x, cyl.pose.position.y, cyl.pose.position.z = p.x, p.y, p.z
        if z_up:
            cyl.pose.position.z = p.z + cylinder_height / 2.0
            cyl.pose.orientation.w = 1.0
        else:  # optical frame: y down; turn the cylinder's z axis onto -y (rotation of +90 deg about x)
            cyl.pose.position.y = p.y - cylinder_height / 2.0
            cyl.pose.orientation.x = cyl.pose.orientation.w = 0.7071067811865476
        cyl.color = group_color(gid)
        text = Marker(header=msg.header, ns=NS_IDS, id=gid, type=Marker.TEXT_VIEW_FACING, action=Marker.ADD,
                      text=str(gid))
        text.header.frame_id = frame
        text.scale.z = 0.5
        text.pose.position.x, text.pose.position.y, text.pose.position.z = p.x, p.y, p.z
        if z_up:
            text.pose.position.z = p.z + cylinder_height + 0.3
        else:
            text.pose.position.y = p.y - cylinder_height - 0.3
        text.pose.orientation.w = 1.0
        text.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
        out.markers += [cyl, text]
    for gid in sorted(previous - shown):
        for ns in (NS_GROUPS, NS_IDS):
            gone = Marker(header=msg.header, ns=ns, id=gid, action=Marker.DELETE)
            gone.header.frame_id = frame
            out.markers.append(gone)
    return out, shown


def box_overlays(msg: GroupArray, line_width: float) -> list[ImageMarker]:
    """One closed LINE_STRIP ImageMarker per group box (pixels), header = the message's."""
    overlays = []
    for g in msg.groups:
        b = g.box
        corners = [(b.x, b.y), (b.x + b.width, b.y), (b.x + b.width, b.y + b.height), (b.x, b.y + b.height),
                   (b.x, b.y)]
        m = ImageMarker(header=msg.header, ns=NS_BOXES, id=int(g.id) % 2**31, type=ImageMarker.LINE_STRIP,
                        action=ImageMarker.ADD, scale=float(line_width), filled=0,
                        outline_color=group_color(int(g.id), 1.0),
                        points=[Point(x=float(x), y=float(y), z=0.0) for x, y in corners])
        m.lifetime = Duration()
        overlays.append(m)
    return overlays


class MarkersNode(Node):
    """GroupArray in, MarkerArray + ImageMarkers out."""

    def __init__(self) -> None:
        super().__init__('markers_node')
        self._values = declare_parameter_table(self, PARAMETERS)  # validated
        watch_parameters(self, self._values, PARAMETERS)
        v = self._values
        self._shown: set[int] = set()
        self.messages_in = 0
        self.messages_drawn = 0
        self.callback_errors = callback_errors(self)
        self._markers_pub = self.create_publisher(MarkerArray, v['markers_topic'], 10,
                                                  qos_overriding_options=QOS_OVERRIDES)
        self._image_pub = self.create_publisher(ImageMarker, v['image_markers_topic'], 100,
                                                qos_overriding_options=QOS_OVERRIDES)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._input_sub = self.create_subscription(GroupArray, v['input_topic'], guard(self, 'groups')(self._on_groups),
                                                   10, qos_overriding_options=QOS_OVERRIDES)
        self.create_timer(DIAGNOSTICS_PERIOD, guard(self, 'diagnostics')(self._report))
        self.get_logger().info(f'drawing {self._input_sub.topic_name} on {self._markers_pub.topic_name} and '
                               f'{self._image_pub.topic_name}')

    def _on_groups(self, msg: GroupArray) -> None:
        self.messages_in += 1
        markers, self._shown = group_markers(msg, self._shown, float(self._values['cylinder_height']))
        if markers.markers:
            self._markers_pub.publish(markers)
        for overlay in box_overlays(msg, float(self._values['line_width'])):
            self._image_pub.publish(overlay)
        self.messages_drawn += 1

    def _report(self) -> None:
        values = {'input_topic': str(self._values['input_topic']), 'messages_in': str(self.messages_in),
                  'messages_drawn': str(self.messages_drawn), **self.callback_errors.values()}
        new_errors = self.callback_errors.new_since_last_report()
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if new_errors else DiagnosticStatus.OK,
            name=f'{self.get_fully_qualified_name()}: markers', hardware_id=self._input_sub.topic_name,
            message=f'{new_errors} message(s) could not be drawn (see the log)' if new_errors else 'ok',
            values=[KeyValue(key=k, value=val) for k, val in values.items()])
        self._diag_pub.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()),
                                               status=[status]))


def main(args: list[str] | None = None) -> None:
    """Run the markers node until shut down."""
    run_node('markers_node', MarkersNode, args)


if __name__ == '__main__':
    main()
