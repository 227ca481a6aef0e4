"""Ground positions in the nodes' messages: CameraInfo in, GroundPoint fields out (the geometry is ROS-free, in
``zone_group_ros.geometry``).

:class:`GroundFiller` declares its parameters on a node (:data:`GROUND_PARAMETERS`), subscribes ``camera_info_topic``
and fills the GroundPoint fields of outgoing messages.

Mounting and frames (see ``msg_defs/msg/GroundPoint.msg``): with ``vehicle_frame`` set (default ``base_link``) the
camera's height, pitch and roll and its pose on the vehicle come from the transform ``vehicle_frame <- camera
frame`` on ``/tf_static`` / ``/tf`` (``ros/tf.py``; the camera frame is the CameraInfo's ``frame_id``, else the
message header's), and the positions are published in ``vehicle_frame``. Until such a transform arrives (or with
``vehicle_frame`` empty) the ``camera_*`` parameters are the mounting, with a throttled warning that counts the
messages (:attr:`GroundFiller.tf_fallbacks`), and: with ``ground_frame_id`` empty the positions are in the
camera's optical frame and ``ground_frame_id`` of the message is the header's ``frame_id`` (or the CameraInfo's,
or ``camera`` when both are empty); otherwise they are in a frame of that name on the ground right below the
camera (x forward along the camera's view, y left, z up), which is not the vehicle's base_footprint.

A bad CameraInfo (K and P zero, NaN, wrong sizes) or none at all gives a throttled warning and ground points with
``valid`` false; nothing raises out of here: the CameraInfo callback and the ground computations are guarded
(``node_base.guard``), so that an unexpected exception is logged and counted in the node's ``/diagnostics``
(``callback_errors.camera_info``, ``callback_errors.ground_positions``) and the message goes out without ground
positions. When to re-calibrate is :class:`~zone_group_ros.geometry.online.OnlineCalibration`'s (ROS-free).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo
from zone_group_msgs.msg import GroundPoint, GroupArray, PedestrianArray

from zone_group_ros.errors import ZoneGroupError
from zone_group_ros.geometry.calibrate import Calibration
from zone_group_ros.geometry.camera import CameraModel, mounting_from_degrees
from zone_group_ros.geometry.ground import (
    CueModel,
    GroundEstimate,
    GroundVelocity,
    GroupGround,
    box_ground,
    group_ground,
    locate_boxes,
)
from zone_group_ros.geometry.online import OnlineCalibration
from zone_group_ros.geometry.parameters import GROUND_PARAMETERS
from zone_group_ros.geometry.transform import RigidTransform, VehicleMounting, vehicle_mounting
from zone_group_ros.ros.node_base import guard, throttled
from zone_group_ros.ros.tf import TfListener
from zone_group_ros.tracking.velocity import PlausibleVelocity

_WARN = 5.0


def _point(valid: bool, pos: NDArray[np.float64], s_range: float, s_lat: float,
           vel: NDArray[np.float64] | None = None) -> GroundPoint:
    gp = GroundPoint(valid=bool(valid))
    if valid:
        gp.position.x, gp.position.y, gp.position.z = (float(v) for v in pos)
        gp.sigma_range, gp.sigma_lateral = float(s_range), float(s_lat)
        if vel is not None:
            gp.velocity_valid = True
            gp.velocity.x, gp.velocity.y, gp.velocity.z = (float(v) for v in vel)
    return gp


class GroundFiller:
    """Camera model from CameraInfo + the mounting parameters; fills the GroundPoint fields of messages.

    ``values`` is the node's parameter dict (it must hold :data:`GROUND_PARAMETERS`; it is read on every use, so
    parameter changes apply at once).
    """

    def __init__(self, node: Node, values: dict[str, Any]) -> None:
        self._node = node
        self._values = values
        self._info: CameraInfo | None = None
        self._camera: CameraModel | None = None
        self._problem: str | None = f"no CameraInfo received on {values['camera_info_topic']} yet"
        self.bad_camera_infos = 0
        self.invalid_messages = 0
        self._online = OnlineCalibration()  # the boxes kept and when to re-calibrate (geometry/online.py)
        self._velocity = GroundVelocity()
        #: the tracker node's plausible ground velocities (window fit, max_speed, re-anchoring jumps taken out);
        #: None: GroundVelocity's smoothed differences
        self.velocity_filter: PlausibleVelocity | None = None
        #: called with each good CameraInfo's stamp (the tracker node's input watchdog)
        self.on_camera_info: Callable[[float], None] | None = None
        self.tf_fallbacks = 0
        self._tf = TfListener(node) if values['vehicle_frame'] else None
        self._header_frame = ''
        self._from_tf: tuple[RigidTransform, VehicleMounting] | None = None
        self._vehicle: VehicleMounting | None = None  # the mounting of the message being filled, when from TF
        node.create_subscription(CameraInfo, str(values['camera_info_topic']),
                                 guard(node, 'camera_info')(self._on_camera_info), qos_profile_sensor_data)
        # the ground computations a node's callbacks call: an unexpected error is counted, the message goes on
        self._locate = guard(node, 'ground_positions')(self._locate_pedestrians)
        self._groups_from_members = guard(node, 'ground_positions')(self._fill_groups_from_members)
        self._groups_from_boxes = guard(node, 'ground_positions')(self._fill_groups_from_boxes)

    @property
    def calibration(self) -> Calibration | None:
        """The latest self-calibration (``auto_calibrate``), or None."""
        return self._online.calibration

    # ------------------------------------------------------------------ camera

    def _on_camera_info(self, msg: CameraInfo) -> None:
        try:
            intrinsics = CameraModel.from_camera_info(msg)
        except Exception as exc:
            # an odd CameraInfo is a bad one; an unexpected error also goes on to the guard (counted, logged)
            self.bad_camera_infos += 1
            self._info, self._camera = None, None
            self._problem = f"bad CameraInfo on {self._values['camera_info_topic']}: {exc}"
            throttled(self._node).warning(f'{self._problem}; ground positions are marked invalid '
                                          f'({self.bad_camera_infos} bad so far)', throttle_duration_sec=_WARN)
            if not isinstance(exc, ZoneGroupError):
                raise
            return
        self._info, self._camera, self._problem = msg, intrinsics, None
        if self.on_camera_info is not None:
            self.on_camera_info(float(msg.header.stamp.sec) + float(msg.header.stamp.nanosec) * 1e-9)

    def camera(self) -> CameraModel | None:
        """The camera model with the current mounting, or None (with a throttled warning saying why)."""
        if self._camera is None:
            self.invalid_messages += 1
            throttled(self._node).warning(f'{self._problem}; ground positions are marked invalid',
                                          throttle_duration_sec=_WARN)
            return None
        self._vehicle = self._tf_mounting()
        if self._vehicle is not None:
            return self._camera.with_mounting(self._vehicle.mounting)
        v = self._values
        if v['auto_calibrate'] and self.calibration is not None:
            return self._camera.with_mounting(self.calibration.mounting)
        try:
            mounting = mounting_from_degrees(v['camera_height'], v['camera_pitch'], v['camera_roll'])
        except ZoneGroupError as exc:  # validated parameters make this unreachable; never raise from a callback
            throttled(self._node).warning(f'bad mounting: {exc}', throttle_duration_sec=_WARN)
            return None
        return self._camera.with_mounting(mounting)

    def _tf_mounting(self) -> VehicleMounting | None:
        """The mounting from TF (vehicle_frame <- camera frame), or None (throttled, counted warning)."""
        if self._tf is None:
            return None
        vehicle = str(self._values['vehicle_frame'])
        camera = (self._info.header.frame_id if self._info is not None else '') or self._header_frame
        try:
            transform = self._tf.buffer.lookup(vehicle, camera.lstrip('/'))
            if self._from_tf is None or self._from_tf[0] is not transform:
                self._from_tf = (transform, vehicle_mounting(transform))
                throttled(self._node).info(f'camera mounting from TF: {self._from_tf[1].describe()}',
                                           throttle_duration_sec=60.0)
            return self._from_tf[1]
        except ZoneGroupError as exc:
            self.tf_fallbacks += 1
            throttled(self._node).warning(
                f'{exc}: the mounting comes from camera_height/pitch/roll, positions in '
                f"{self._fallback_frame(self._header_frame)!r} ({self.tf_fallbacks} messages so far)",
                throttle_duration_sec=_WARN)
            return None

    def frame_id(self, header_frame: str) -> str:
        """The ground_frame_id the messages carry."""
        if self._vehicle is not None:
            return str(self._values['vehicle_frame'])
        return self._fallback_frame(header_frame)

    def _fallback_frame(self, header_frame: str) -> str:
        name = str(self._values['ground_frame_id'])
        if name:
            return name
        info_frame = self._info.header.frame_id if self._info is not None else ''
        return header_frame or info_frame or 'camera'

    def _cues(self) -> CueModel:
        height = self._online.person_height or float(self._values['person_height'])
        return CueModel(person_height=height, sigma_ground_deg=float(self._values['ground_sigma_deg']),
                        use_height=bool(self._values['height_cue']))

    def _learn(self, boxes: NDArray[np.float64], camera: CameraModel) -> None:
        """Keep the boxes; OnlineCalibration says when to re-measure the person height (known mounting) or
        self-calibrate (auto_calibrate); a calibration that fails is logged and tried again later."""
        try:
            made = self._online.learn(boxes, camera, float(self._values['person_height']),
                                      auto=bool(self._values['auto_calibrate']))
        except ZoneGroupError as exc:
            throttled(self._node).warning(f'calibration skipped: {exc}', throttle_duration_sec=_WARN)
            return
        if made is not None:
            throttled(self._node).info(f'self-calibration: {made.describe()}', throttle_duration_sec=60.0)

    # ------------------------------------------------------------------ messages

    def _convert(self, camera: CameraModel, points: NDArray[np.float64],
                 vectors: NDArray[np.float64] | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        if self._vehicle is not None:
            return (self._vehicle.to_vehicle(points),
                    None if vectors is None else self._vehicle.vectors_to_vehicle(vectors))
        if not self._values['ground_frame_id']:
            return points, vectors
        return camera.to_base_footprint(points), (None if vectors is None else camera.vectors_to_base_footprint(vectors))

    def locate_pedestrians(self, boxes_xywh: NDArray[np.float64], learn: bool = True) -> GroundEstimate | None:
        """Ground positions of pedestrian boxes in the camera frame (None without a camera, or when they failed:
        counted as ``callback_errors.ground_positions``)."""
        return self._locate(boxes_xywh, learn)

    def _locate_pedestrians(self, boxes_xywh: NDArray[np.float64], learn: bool) -> GroundEstimate | None:
        camera = self.camera()
        if camera is None:
            return None
        if learn and len(boxes_xywh):
            self._learn(boxes_xywh, camera)
        return locate_boxes(camera, boxes_xywh, self._cues())

    def fill_pedestrians(self, msg: PedestrianArray, estimate: GroundEstimate | None) -> None:
        """Set each pedestrian's ground point (message order = estimate order) and the ground_frame_id."""
        self._header_frame = msg.header.frame_id
        camera = self.camera() if estimate is not None else None
        if estimate is None or camera is None or len(estimate) != len(msg.pedestrians):
            for p in msg.pedestrians:
                p.ground = GroundPoint()
            return
        pos, _ = self._convert(camera, estimate.position)
        for i, p in enumerate(msg.pedestrians):
            p.ground = _point(estimate.valid[i], pos[i], estimate.sigma_range[i], estimate.sigma_lateral[i])
        msg.ground_frame_id = self.frame_id(msg.header.frame_id)

    def fill_groups_from_members(self, out: GroupArray, member_ids: list[int],
                                 estimate: GroundEstimate | None) -> None:
        """Groups' ground points and extents from their members' (``member_ids[i]`` is row i of ``estimate``);
        a failure is counted as ``callback_errors.ground_positions``."""
        self._groups_from_members(out, member_ids, estimate)

    def _fill_groups_from_members(self, out: GroupArray, member_ids: list[int],
                                  estimate: GroundEstimate | None) -> None:
        self._header_frame = out.header.frame_id
        camera = self.camera() if estimate is not None else None
        if estimate is None or camera is None:
            return
        row = {pid: i for i, pid in enumerate(member_ids)}
        labels = np.full(len(estimate), -1, dtype=np.int64)
        for g_index, g in enumerate(out.groups):
            for m in g.member_ids:
                if int(m) in row:
                    labels[row[int(m)]] = g_index
        self._set_groups(out, camera, group_ground(estimate, labels, len(out.groups)), velocity=False)

    def fill_groups_from_boxes(self, out: GroupArray, stamp: float) -> None:
        """Groups' ground points from their (tracked) boxes' foot lines, and their ground velocity (m/s); a
        failure is counted as ``callback_errors.ground_positions``."""
        self._groups_from_boxes(out, stamp)

    def _fill_groups_from_boxes(self, out: GroupArray, stamp: float) -> None:
        self._header_frame = out.header.frame_id
        camera = self.camera()
        if camera is None:
            return
        boxes = np.array([[g.box.x, g.box.y, g.box.width, g.box.height] for g in out.groups],
                         dtype=np.float64).reshape(-1, 4)
        self._set_groups(out, camera, box_ground(camera, boxes), velocity=True, stamp=stamp)

    def _set_groups(self, out: GroupArray, camera: CameraModel, gg: GroupGround, velocity: bool,
                    stamp: float = 0.0) -> None:
        vel, vel_ok = (None, None)
        if velocity and self.velocity_filter is not None:  # a keyframe's DETECTED boxes are re-anchored ones
            coasted = np.array([g.source == g.SOURCE_COASTED for g in out.groups], dtype=bool)
            vel, vel_ok = self.velocity_filter.update([int(g.id) for g in out.groups], stamp, gg.position,
                                                      gg.valid & ~coasted,  # a coasted box is not measured
                                                      reanchored=[g.source == g.SOURCE_DETECTED for g in out.groups])
            for row in np.flatnonzero(coasted & gg.valid).tolist():  # it keeps its last velocity
                last = self.velocity_filter.last(int(out.groups[row].id))
                if last is not None:
                    vel[row], vel_ok[row] = last, True
        elif velocity:
            vel, vel_ok = self._velocity.update([g.id for g in out.groups], stamp, gg.position, gg.valid)
        pos, vel_out = self._convert(camera, gg.position, vel)
        for i, g in enumerate(out.groups):
            v = vel_out[i] if vel_out is not None and vel_ok is not None and vel_ok[i] else None
            g.ground = _point(gg.valid[i], pos[i], gg.sigma_range[i], gg.sigma_lateral[i], v)
            g.extent_radius = float(gg.extent_radius[i]) if gg.valid[i] else 0.0
        out.ground_frame_id = self.frame_id(out.header.frame_id)


def attach(node: Node) -> GroundFiller:
    """Declare :data:`~zone_group_ros.geometry.parameters.GROUND_PARAMETERS` on ``node`` (validated at start-up:
    a bad value raises ConfigError, refused with the reason at run time; ``camera_info_topic`` is read-only) and
    return its GroundFiller."""
    from zone_group_ros.ros.node_base import declare_parameter_table, watch_parameters

    values = declare_parameter_table(node, GROUND_PARAMETERS)  # validated
    watch_parameters(node, values, GROUND_PARAMETERS)
    return GroundFiller(node, values)
