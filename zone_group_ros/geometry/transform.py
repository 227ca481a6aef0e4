"""Rigid transforms between frames and a camera's mounting on the vehicle read from one (ROS-free).

A :class:`RigidTransform` is the pose of a ``child`` frame in a ``parent`` frame, as a TF transform is: a point
``p`` of the child frame is ``rotation.apply(p) + translation`` in the parent frame. Rotations are scipy's
:class:`~scipy.spatial.transform.Rotation` (quaternions x, y, z, w as in ``geometry_msgs/Quaternion``).

:func:`vehicle_mounting` reads a camera's mounting from the transform ``vehicle frame <- optical frame``: the
vehicle frame is a REP 103 body frame (x forward, y left, z up) whose ``z = 0`` plane is the ground (``base_link``
or ``base_footprint`` of a car), the optical frame is the image's ``frame_id`` (x right, y down, z forward).
Its height is the optical centre's ``z``; its yaw, pitch and roll come from one Euler decomposition of the
rotation (see :class:`~zone_group_ros.geometry.camera.Mounting` for the pitch and roll conventions).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from zone_group_ros.errors import GeometryError
from zone_group_ros.geometry.camera import Mounting

#: The level frame of :mod:`~zone_group_ros.geometry.camera` (x right, y down, z forward) in a vehicle frame
#: (x forward, y left, z up) for a camera looking along the vehicle's x axis: its columns are the level axes.
LEVEL_IN_VEHICLE = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True)
class RigidTransform:
    """Pose of ``child`` in ``parent``: ``p_parent = rotation.apply(p_child) + translation`` (metres)."""

    parent: str
    child: str
    translation: NDArray[np.float64]
    rotation: Rotation
    stamp: float = 0.0

    @classmethod
    def from_quaternion(cls, parent: str, child: str, translation: ArrayLike, quaternion_xyzw: ArrayLike,
                        stamp: float = 0.0) -> RigidTransform:
        """From a translation (x, y, z) and a quaternion (x, y, z, w), as TF carries them.

        Raises
        ------
        GeometryError
            When a frame name is empty, parent and child are the same, or a value is not finite, or the quaternion
            has (near) zero length.
        """
        if not parent or not child:
            raise GeometryError(f'a transform needs two frame names, got parent {parent!r} child {child!r}')
        if parent == child:
            raise GeometryError(f'a transform from {child!r} to itself')
        t = np.asarray(translation, dtype=np.float64).reshape(3)
        q = np.asarray(quaternion_xyzw, dtype=np.float64).reshape(4)
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
            raise GeometryError(f'transform {parent} <- {child} has non-finite values: translation {t.tolist()}, '
                                f'rotation {q.tolist()}')
        norm = float(np.linalg.norm(q))
        if norm < 1e-6:
            raise GeometryError(f'transform {parent} <- {child} has a zero quaternion')
        return cls(parent, child, t, Rotation.from_quat(q / norm), float(stamp))

    @classmethod
    def identity(cls, frame: str) -> RigidTransform:
        """The transform of a frame to itself."""
        return cls(frame, frame, np.zeros(3), Rotation.identity())

    def apply(self, points: ArrayLike) -> NDArray[np.float64]:
        """(N, 3) child-frame points in the parent frame."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return np.asarray(self.rotation.apply(pts), dtype=np.float64).reshape(-1, 3) + self.translation

    def apply_vectors(self, vectors: ArrayLike) -> NDArray[np.float64]:
        """(N, 3) child-frame vectors (velocities) in the parent frame: rotated only."""
        vec = np.asarray(vectors, dtype=np.float64).reshape(-1, 3)
        return np.asarray(self.rotation.apply(vec), dtype=np.float64).reshape(-1, 3)

    def inverse(self) -> RigidTransform:
        """The pose of ``parent`` in ``child``."""
        inv = self.rotation.inv()
        return RigidTransform(self.child, self.parent, -np.asarray(inv.apply(self.translation)), inv, self.stamp)

    def then(self, inner: RigidTransform) -> RigidTransform:
        """``self`` after ``inner``: the pose of ``inner.child`` in ``self.parent`` (``inner.parent`` must be
        ``self.child``)."""
        if inner.parent != self.child:
            raise GeometryError(f'cannot chain {self.parent} <- {self.child} with {inner.parent} <- {inner.child}')
        return RigidTransform(self.parent, inner.child, self.apply(inner.translation)[0],
                              self.rotation * inner.rotation, max(self.stamp, inner.stamp))

    def distance_to(self, other: RigidTransform) -> tuple[float, float]:
        """(metres, degrees) between this pose and ``other``: translation distance and rotation angle."""
        metres = float(np.linalg.norm(self.translation - other.translation))
        degrees = float(np.degrees((self.rotation.inv() * other.rotation).magnitude()))
        return metres, degrees


@dataclass(frozen=True)
class VehicleMounting:
    """A camera's mounting read from TF: its height, pitch and roll over the ground (``mounting``), where it sits
    on the vehicle (``x``, ``y``, metres) and where it looks (``yaw``, radians, counter-clockwise from the
    vehicle's x axis), and the full transform ``vehicle <- optical`` that puts its ground points on the vehicle."""

    mounting: Mounting
    x: float
    y: float
    yaw: float
    transform: RigidTransform

    def to_vehicle(self, points: ArrayLike) -> NDArray[np.float64]:
        """(N, 3) optical-frame points in the vehicle frame."""
        return self.transform.apply(points)

    def vectors_to_vehicle(self, vectors: ArrayLike) -> NDArray[np.float64]:
        """(N, 3) optical-frame vectors in the vehicle frame."""
        return self.transform.apply_vectors(vectors)

    def describe(self) -> str:
        """One line: where the camera sits and looks."""
        m = self.mounting
        return (f'{self.transform.child} on {self.transform.parent}: height {m.height:.3f} m, pitch '
                f'{math.degrees(m.pitch):.2f} deg, roll {math.degrees(m.roll):.2f} deg, at x {self.x:.2f} y '
                f'{self.y:.2f} m, yaw {math.degrees(self.yaw):.1f} deg')


def vehicle_mounting(transform: RigidTransform) -> VehicleMounting:
    """The mounting of the camera whose optical frame is ``transform.child`` on the vehicle ``transform.parent``.

    The rotation ``vehicle <- optical`` is ``Rz(yaw) @ LEVEL_IN_VEHICLE @ (Rz(roll) @ Rx(pitch))^T``; scipy's
    intrinsic ``YXZ`` Euler angles of ``LEVEL_IN_VEHICLE^T @ R`` are then ``(-yaw, -pitch, -roll)`` (the vehicle's
    z axis is the level frame's -y).

    Raises
    ------
    GeometryError
        When the camera is not above the ground (z <= 0) or is pitched or rolled 60 degrees or more (an optical
        frame that is not one: x forward instead of z, say), naming the values.
    """
    matrix = LEVEL_IN_VEHICLE.T @ transform.rotation.as_matrix()
    with warnings.catch_warnings():  # gimbal lock: pitch at 90 degrees, refused below anyway
        warnings.simplefilter('ignore', UserWarning)
        a, b, c = Rotation.from_matrix(matrix).as_euler('YXZ')
    height = float(transform.translation[2])
    try:
        mounting = Mounting(height, float(-b), float(-c))
    except GeometryError as exc:
        raise GeometryError(f'transform {transform.parent} <- {transform.child} is no camera mounting over the '
                            f'ground ({exc}; is {transform.child} an optical frame: x right, y down, z forward?)'
                            ) from None
    yaw = math.remainder(float(-a), 2.0 * math.pi)
    return VehicleMounting(mounting, float(transform.translation[0]), float(transform.translation[1]), yaw,
                           transform)


def optical_transform(vehicle: str, optical: str, x: float, y: float, height: float, yaw: float,
                      pitch: float = 0.0, roll: float = 0.0) -> RigidTransform:
    """The transform ``vehicle <- optical`` of a camera at (x, y, height) looking at ``yaw`` (radians, from the
    vehicle's x axis, counter-clockwise), pitched and rolled as :class:`Mounting` says: the inverse of
    :func:`vehicle_mounting` (the synthetic two-camera scene writes its ``/tf_static`` with it)."""
    level_to_camera = Rotation.from_euler('ZX', [roll, pitch])  # Rz(roll) @ Rx(pitch)
    matrix = (Rotation.from_euler('z', yaw).as_matrix() @ LEVEL_IN_VEHICLE @ level_to_camera.as_matrix().T)
    return RigidTransform(vehicle, optical, np.array([x, y, height], dtype=np.float64), Rotation.from_matrix(matrix))
