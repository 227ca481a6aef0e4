"""Markers node: the groups for RViz (3-D MarkerArray) and Foxglove's image panel (ImageMarker overlays).

Subscribes ``input_topic`` (default ``/pedestrian_groups``, GroupArray) and publishes, per message:

* ``markers_topic`` (default ``/pedestrian_groups/markers``, ``visualization_msgs/MarkerArray``): per group with a
  valid ground position, a CYLINDER at it (diameter 2 x ``extent_radius``, ``cylinder_height`` tall, standing on the
  ground) and its id as TEXT_VIEW_FACING above it; a group that is no longer there (or lost its position) gets
  a DELETE of both. Frame = the message's ``ground_frame_id``, stamp = its header's. Namespaces ``groups`` and
  ``group_ids``; marker id = group id, except that marker ids are int32 and group ids uint64: a group id that
  does not fit (or whose number is taken) gets a free one (:class:`MarkerIds`; released once its DELETE is out),
  so that ids 1 and 2**32 + 1 never share a marker.
* ``image_markers_topic`` (default ``/pedestrian_groups/image_markers``, ``visualization_msgs/ImageMarker``): one
  LINE_LIST per message with every group box (four lines each, in the group's colour), in image pixels, header =
  the message's (Foxglove matches overlays to the image by stamp and keeps the newest per topic; RViz never
  displays ImageMarker: ros-visualization/rviz issue 125). ImageMarker has no text type, so the ids are in the
  3-D markers only.

Ground positions in the camera's optical frame (y down) are drawn with the cylinder's axis along -y; in a
base_footprint-style frame (z up) along z.

Nothing that is not finite and sane is published: a group whose ground position is not finite (or farther than
:data:`MAX_RANGE`) gets no 3-D markers, an ``extent_radius`` that is not finite or over :data:`MAX_RADIUS` is
drawn at that cap (``cylinder_height`` and ``line_width`` at :data:`MAX_SIZE`), a box that is not finite (or over
:data:`MAX_BOX` pixels) gets no overlay, and at most :data:`MAX_GROUPS` groups of one message are drawn; these
are counted (``groups_not_drawable``, ``groups_over_limit``) in ``/diagnostics`` with a throttled warning.

Lazy, as image_transport's publishers are: an output nobody subscribes to is not built, and a message that comes
while neither output has a subscriber is only counted (``messages_unwatched``).

``/diagnostics`` (every :data:`DIAGNOSTICS_PERIOD` seconds): messages drawn and unwatched, the subscribers of
each output (``markers_subscribers``, ``image_markers_subscribers``), groups not drawn, and the callback
errors: the callback is guarded (``node_base.guard``), so that a message that cannot be drawn is logged, counted
(``callback_errors.groups``) and the node goes on with the next.
"""

from __future__ import annotations

import colorsys
import functools
import math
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
    throttled,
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
#: metres: a ground position farther than this from the frame's origin is not drawn (a monocular camera cannot
#: place anybody there; 1e300 would break a viewer)
MAX_RANGE = 1e4
#: metres: the largest radius a group cylinder is drawn with
MAX_RADIUS = 100.0
#: the largest cylinder height (metres) and box outline width (pixels) drawn, whatever the parameters say
MAX_SIZE = 100.0
#: pixels: a box coordinate or side beyond this is not drawn
MAX_BOX = 1e6
#: groups of one message drawn at most
MAX_GROUPS = 1000
#: the marker ids handed out: ROS Marker.id is int32
_MARKER_ID_LIMIT = 2 ** 31
_WARN_PERIOD = 5.0


class MarkerIds:
    """Group id (uint64) -> marker id (int32, >= 0), one to one among the groups shown: a group id below 2**31
    keeps its own number as marker id when that is free (the usual case: marker id = group id); any other (2**32
    + 1, 2**64 - 1, or a number taken) gets the highest free marker id. The same while shown, free again once
    released."""

    def __init__(self) -> None:
        self._ids: dict[int, int] = {}
        self._used: set[int] = set()

    def __contains__(self, gid: object) -> bool:
        return gid in self._ids

    def get(self, gid: int) -> int:
        """The marker id of a group id (handed out on first use)."""
        marker = self._ids.get(gid)
        if marker is None:
            if 0 <= gid < _MARKER_ID_LIMIT and gid not in self._used:
                marker = gid
            else:
                marker = _MARKER_ID_LIMIT - 1
                while marker in self._used:  # at most as many steps as groups shown
                    marker -= 1
            self._ids[gid] = marker
            self._used.add(marker)
        return marker

    def release(self, gid: int) -> None:
        """Free the marker id of a group id that is no longer shown."""
        marker = self._ids.pop(gid, None)
        if marker is not None:
            self._used.discard(marker)


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def drawable_ground(g: Any) -> bool:
    """Whether a group's ground position is there, finite and within MAX_RANGE."""
    p = g.ground.position
    return bool(g.ground.valid) and _finite(p.x, p.y, p.z) and math.hypot(p.x, p.y, p.z) <= MAX_RANGE


def drawable_box(g: Any) -> bool:
    """Whether a group's image box is finite and within MAX_BOX pixels."""
    b = g.box
    return _finite(b.x, b.y, b.width, b.height) and max(abs(b.x), abs(b.y), abs(b.width), abs(b.height)) <= MAX_BOX


def insane(g: Any) -> bool:
    """Whether something of a group cannot be drawn as it is (a valid ground position that is not drawable,
    an extent_radius that is not finite or over MAX_RADIUS, a box that is not drawable)."""
    r = float(g.extent_radius)
    return (bool(g.ground.valid) and not drawable_ground(g)) or not (math.isfinite(r) and r <= MAX_RADIUS) \
        or not drawable_box(g)


def cylinder_diameter(extent_radius: float) -> float:
    """The drawn diameter: 2 x extent_radius in [0.1, 2 x MAX_RADIUS] m (NaN: the smallest, inf: the cap)."""
    r = float(extent_radius)
    if math.isnan(r):
        return 0.1
    return min(max(2.0 * r, 0.1), 2.0 * MAX_RADIUS)


def validate_values(values: dict[str, Any]) -> dict[str, Any]:
    """The node's parameter values checked and converted; raises ConfigError naming the first bad one."""
    return validate(PARAMETERS, values)


_WHITE = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)


@functools.lru_cache(maxsize=4096)
def group_color(gid: int, alpha: float = 0.6) -> ColorRGBA:
    """A stable colour per group id (golden-ratio hue steps); cached, so the object is shared: do not modify it."""
    r, g, b = colorsys.hsv_to_rgb((gid * 0.618034) % 1.0, 0.8, 0.95)
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(alpha))


def _pooled(pool: dict[tuple[str, int], Marker] | None, ns: str, marker_id: int) -> Marker:
    """The pool's Marker for (ns, id), a new one when there is no pool or none yet: a crowd's hundreds of markers
    a frame cost more to construct than to fill (the caller sets every field it uses on each message)."""
    if pool is None:
        return Marker()
    marker = pool.get((ns, marker_id))
    if marker is None:
        marker = pool[(ns, marker_id)] = Marker()
    return marker


def group_markers(msg: GroupArray, previous: set[int], cylinder_height: float, ids: MarkerIds | None = None,
                  pool: dict[tuple[str, int], Marker] | None = None) -> tuple[MarkerArray, set[int]]:
    """The MarkerArray of one GroupArray and the set of group ids it shows; ``previous`` are the ids shown before.

    ``ids`` gives the marker ids (a fresh :class:`MarkerIds` when None; the node keeps one): the ids of groups
    that are gone are released after this message's DELETEs, so that no ADD in it reuses them. ``pool`` (the
    node's) reuses the Marker objects of earlier messages: the returned array is then only valid until the next
    call with the same pool (the node publishes it at once).
    """
    ids = MarkerIds() if ids is None else ids
    cylinder_height = min(float(cylinder_height), MAX_SIZE)
    out = MarkerArray()
    frame = msg.ground_frame_id or msg.header.frame_id
    # one header for the 3-D markers, not msg.header itself: setting its frame_id would rename the message's
    # (and so the image overlays') frame
    header = Header(stamp=msg.header.stamp, frame_id=frame)
    z_up = bool(msg.ground_frame_id) and msg.ground_frame_id != msg.header.frame_id
    up = cylinder_height / 2.0  # the cylinder's centre and the text above the ground point
    above = cylinder_height + 0.3
    markers: list[Marker] = []
    shown: set[int] = set()
    for g in list(msg.groups)[:MAX_GROUPS]:
        if not drawable_ground(g):
            continue
        gid = int(g.id)
        shown.add(gid)
        marker_id = ids.get(gid)
        p = g.ground.position
        cyl = _pooled(pool, NS_GROUPS, marker_id)
        cyl.header, cyl.ns, cyl.id, cyl.type, cyl.action = header, NS_GROUPS, marker_id, Marker.CYLINDER, Marker.ADD
        d = cylinder_diameter(g.extent_radius)
        cyl.scale.x = cyl.scale.y = d
        cyl.scale.z = float(cylinder_height)
        pos, rot = cyl.pose.position, cyl.pose.orientation
        if z_up:
            pos.x, pos.y, pos.z = p.x, p.y, p.z + up
            rot.x, rot.w = 0.0, 1.0
        else:  # optical frame: y down; turn the cylinder's z axis onto -y (rotation of +90 deg about x)
            pos.x, pos.y, pos.z = p.x, p.y - up, p.z
            rot.x = rot.w = 0.7071067811865476
        cyl.color = group_color(gid)
        text = _pooled(pool, NS_IDS, marker_id)
        text.header, text.ns, text.id, text.type, text.action = (header, NS_IDS, marker_id,
                                                                  Marker.TEXT_VIEW_FACING, Marker.ADD)
        text.text = str(gid)
        text.scale.z = 0.5
        pos = text.pose.position
        if z_up:
            pos.x, pos.y, pos.z = p.x, p.y, p.z + above
        else:
            pos.x, pos.y, pos.z = p.x, p.y - above, p.z
        text.pose.orientation.w = 1.0
        text.color = _WHITE
        markers += [cyl, text]
    for gid in sorted(previous - shown):
        if gid not in ids:  # shown with another MarkerIds: nothing of ours to delete
            continue
        marker_id = ids.get(gid)
        markers += [Marker(header=header, ns=ns, id=marker_id, action=Marker.DELETE) for ns in (NS_GROUPS, NS_IDS)]
        ids.release(gid)
        if pool is not None:  # the pool holds the groups shown, no more
            pool.pop((NS_GROUPS, marker_id), None)
            pool.pop((NS_IDS, marker_id), None)
    out.markers = markers
    return out, shown


def box_overlays(msg: GroupArray, line_width: float) -> ImageMarker:
    """The message's group boxes as one LINE_LIST ImageMarker (ns ``group_boxes``, id 0, header = the message's):
    four lines per drawable box (pixels, :func:`drawable_box`), ``outline_colors`` one per line in the group's
    colour; no points when no box is drawable, which clears the previous boxes.

    One marker per message, not one per box: Foxglove's image panel keeps only the newest message of an
    annotation topic (so a marker per box showed one box a frame), and a crowd's hundred publishes a frame cost
    more than the drawing (issue #21).
    """
    points: list[Point] = []
    colors: list[ColorRGBA] = []
    for g in list(msg.groups)[:MAX_GROUPS]:
        if not drawable_box(g):
            continue
        b = g.box
        x1, y1, x2, y2 = float(b.x), float(b.y), float(b.x + b.width), float(b.y + b.height)
        corners = (Point(x=x1, y=y1), Point(x=x2, y=y1), Point(x=x2, y=y2), Point(x=x1, y=y2))
        points += [corners[0], corners[1], corners[1], corners[2], corners[2], corners[3], corners[3], corners[0]]
        colors += [group_color(int(g.id), 1.0)] * 4
    m = ImageMarker(header=msg.header, ns=NS_BOXES, id=0, type=ImageMarker.LINE_LIST, action=ImageMarker.ADD,
                    scale=min(float(line_width), MAX_SIZE), filled=0, points=points, outline_colors=colors)
    m.lifetime = Duration()
    return m


class MarkersNode(Node):
    """GroupArray in, MarkerArray + ImageMarkers out."""

    def __init__(self) -> None:
        super().__init__('markers_node')
        self._values = declare_parameter_table(self, PARAMETERS)  # validated
        watch_parameters(self, self._values, PARAMETERS)
        v = self._values
        self._shown: set[int] = set()
        self._marker_ids = MarkerIds()   # 3-D markers (released with their DELETE)
        self._marker_pool: dict[tuple[str, int], Marker] = {}  # their Marker objects, reused (group_markers)
        self.messages_in = 0
        self.messages_drawn = 0
        self.messages_unwatched = 0      # came while nobody subscribed to either output: not drawn
        self.groups_not_drawable = 0     # not finite or not sane (see the module docstring)
        self.groups_over_limit = 0       # beyond MAX_GROUPS in one message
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
        # Drawn only for someone: with no subscriber on either output (no RViz or Foxglove open, the usual case on
        # a vehicle) a message is counted and left, as image_transport's lazy publishers do; a crowd's markers
        # cost a third of a core at 30 fps (issue #21)
        want_markers = self._markers_pub.get_subscription_count() > 0
        want_boxes = self._image_pub.get_subscription_count() > 0
        if not (want_markers or want_boxes):
            self.messages_unwatched += 1
            return
        over = max(0, len(msg.groups) - MAX_GROUPS)
        bad = sum(1 for g in list(msg.groups)[:MAX_GROUPS] if insane(g))
        if over or bad:
            self.groups_over_limit += over
            self.groups_not_drawable += bad
            throttled(self).warning(
                f'{bad} group(s) with values that are not finite or not sane drawn in part or not at all, '
                f'{over} beyond {MAX_GROUPS} a message not drawn ({self.groups_not_drawable} and '
                f'{self.groups_over_limit} so far)', throttle_duration_sec=_WARN_PERIOD)
        if want_markers:
            markers, self._shown = group_markers(msg, self._shown, float(self._values['cylinder_height']),
                                                 self._marker_ids, self._marker_pool)
            if markers.markers:
                self._markers_pub.publish(markers)
        if want_boxes:
            self._image_pub.publish(box_overlays(msg, float(self._values['line_width'])))
        self.messages_drawn += 1

    def _report(self) -> None:
        values = {'input_topic': str(self._values['input_topic']), 'messages_in': str(self.messages_in),
                  'messages_drawn': str(self.messages_drawn), 'messages_unwatched': str(self.messages_unwatched),
                  'markers_subscribers': str(self._markers_pub.get_subscription_count()),
                  'image_markers_subscribers': str(self._image_pub.get_subscription_count()),
                  'groups_not_drawable': str(self.groups_not_drawable),
                  'groups_over_limit': str(self.groups_over_limit), **self.callback_errors.values()}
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
