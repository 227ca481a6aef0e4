"""A pinhole camera and its mounting above a flat ground: the model behind every ground position.

Frames (metres):

* **camera frame**: the camera's optical frame (x right, y down, z forward), or, when the projection matrix
  ``P`` has a translation column (a rectified stereo rig such as KITTI's ``P2``), the rig's reference frame
  that ``P`` projects from (KITTI: the rectified camera 0 frame, the frame of the labels' ``location``).
* **level frame**: the camera frame rotated so that its y axis points straight down (gravity); origin at the
  camera's centre; the ground is the plane ``y = height``.
* **base_footprint frame** (REP 103): origin on the ground below the camera, x forward, y left, z up.

The mounting is the camera height above the ground and its pitch (positive: looking down) and roll (positive:
the image turns clockwise, i.e. the camera rotates about its optical axis towards its right), in radians. The
rotation from the level frame to the camera is ``R = Rz(roll) @ Rx(pitch)``: a level forward direction
(0, 0, 1) is seen at ``(0, -sin(pitch), cos(pitch))`` by a camera pitched down, above the image centre.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from zone_group_ros.errors import GeometryError

#: KITTI's colour cameras are 1.65 m above the ground (KITTI set-up description).
KITTI_CAMERA_HEIGHT = 1.65
#: Focal lengths a camera can have, pixels: a 1e-300 (or 1e30) focal length is a broken CameraInfo, not a lens.
FOCAL_RANGE = (1.0, 1e6)
#: Largest principal point coordinate and image side, pixels.
MAX_PIXELS_SIDE = 1e6
#: Largest distance of the camera from the frame ``P`` projects from (its translation column), metres: a stereo
#: rig's baseline is well under a metre; 1e300 would put every ground point 1e297 m away.
MAX_OFFSET = 100.0  # along each axis


@dataclass(frozen=True, slots=True)
class Mounting:
    """Camera height above the ground (m, > 0), pitch and roll (radians, |angle| < 60 degrees)."""

    height: float = KITTI_CAMERA_HEIGHT
    pitch: float = 0.0
    roll: float = 0.0

    def __post_init__(self) -> None:
        """Raise GeometryError naming the bad value."""
        for name in ('height', 'pitch', 'roll'):
            if not math.isfinite(getattr(self, name)):
                raise GeometryError(f'camera {name} must be finite, got {getattr(self, name)}')
        if not 0.0 < self.height <= 100.0:
            raise GeometryError(f'camera height must be in (0, 100] m, got {self.height}')
        for name in ('pitch', 'roll'):
            if abs(getattr(self, name)) >= math.radians(60.0):
                raise GeometryError(f'camera {name} must be within +-60 degrees, got '
                                    f'{math.degrees(getattr(self, name)):.1f}')

    @property
    def rotation(self) -> NDArray[np.float64]:
        """3x3 rotation from the level frame to the camera frame, ``Rz(roll) @ Rx(pitch)``."""
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        rx = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
        rz = np.array([[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]])
        return rz @ rx


@dataclass(frozen=True)
class CameraModel:
    """Pinhole intrinsics (pixels) + mounting; build it with :meth:`from_camera_info` or :meth:`from_matrices`.

    Attributes
    ----------
    fx, fy, cx, cy
        Focal lengths and principal point, pixels.
    offset
        Translation of ``P`` (``K^-1 P[:, 3]``): a point ``X`` of the reference frame is ``X + offset`` in the
        camera's own frame. Zero for a monocular camera.
    mounting
        Height, pitch, roll of the camera itself.
    width, height
        Image size in pixels (0: unknown).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    mounting: Mounting = field(default_factory=Mounting)
    offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    width: int = 0
    height: int = 0

    def __post_init__(self) -> None:
        """Raise GeometryError on non-finite or non-positive intrinsics."""
        values = (self.fx, self.fy, self.cx, self.cy)
        if not all(math.isfinite(v) for v in values) or not np.all(np.isfinite(self.offset)):
            raise GeometryError(f'camera intrinsics must be finite, got fx={self.fx} fy={self.fy} cx={self.cx} '
                                f'cy={self.cy} offset={list(np.round(self.offset, 4))}')
        if self.fx <= 0 or self.fy <= 0:
            raise GeometryError(f'camera focal lengths must be positive, got fx={self.fx} fy={self.fy} (an '
                                'all-zero CameraInfo K/P means an uncalibrated camera)')
        low, high = FOCAL_RANGE
        if not (low <= self.fx <= high and low <= self.fy <= high):
            raise GeometryError(f'camera focal lengths must be in [{low:g}, {high:g}] pixels, got fx={self.fx} '
                                f'fy={self.fy}')
        if max(abs(self.cx), abs(self.cy)) > MAX_PIXELS_SIDE:
            raise GeometryError(f'camera principal point must be within {MAX_PIXELS_SIDE:g} pixels, got '
                                f'cx={self.cx} cy={self.cy}')
        for name in ('width', 'height'):
            side = getattr(self, name)
            if isinstance(side, bool) or not isinstance(side, (int, np.integer)) or not 0 <= side <= MAX_PIXELS_SIDE:
                raise GeometryError(f'camera image {name} must be an integer in [0, {MAX_PIXELS_SIDE:g}] pixels, '
                                    f'got {side!r}')
        offset = np.asarray(self.offset, dtype=np.float64).reshape(3)
        distance = float(np.max(np.abs(offset)))  # not the norm: 1e300 squared overflows
        if distance > MAX_OFFSET:
            raise GeometryError(f"CameraInfo P's translation puts the camera {distance:.3g} m from its reference "
                                f'frame along an axis (at most {MAX_OFFSET:g} m)')
        object.__setattr__(self, 'offset', offset)
        object.__setattr__(self, '_rotation', self.mounting.rotation)

    @property
    def rotation(self) -> NDArray[np.float64]:
        """The mounting's level-to-camera rotation (computed once)."""
        return self._rotation  # type: ignore[attr-defined]

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_matrices(cls, k: ArrayLike | None = None, p: ArrayLike | None = None,
                      mounting: Mounting | None = None, width: int = 0, height: int = 0) -> CameraModel:
        """From a CameraInfo's ``k`` (9 values, row-major 3x3) and/or ``p`` (12 values, 3x4).

        ``p`` wins when it is set (non-zero): it describes the rectified image the boxes live in; its
        translation column becomes :attr:`offset`. Otherwise ``k`` is used.

        Raises
        ------
        GeometryError
            When neither matrix is usable (missing, wrong size, all zeros, NaN or infinite, non-positive focal).
        """
        mounting = mounting or Mounting()
        p_arr = _matrix(p, (3, 4), 'P')
        k_arr = _matrix(k, (3, 3), 'K')
        if p_arr is not None and np.any(p_arr != 0):
            if not np.all(np.isfinite(p_arr)):
                raise GeometryError(f'CameraInfo P has non-finite values: {p_arr.reshape(-1).tolist()}')
            kk = p_arr[:, :3]
            _check_upper(kk, 'P')
            try:
                offset = np.asarray(np.linalg.solve(kk, p_arr[:, 3]), dtype=np.float64)
            except np.linalg.LinAlgError:
                raise GeometryError(f'CameraInfo P is singular: {p_arr.reshape(-1).tolist()}') from None
            return cls(float(kk[0, 0]), float(kk[1, 1]), float(kk[0, 2]), float(kk[1, 2]), mounting, offset,
                       int(width), int(height))
        if k_arr is None:
            if p_arr is not None:
                raise GeometryError('CameraInfo P is all zeros (uncalibrated camera) and K is missing: no ground '
                                    'positions')
            raise GeometryError('no camera intrinsics: CameraInfo K and P are both missing')
        if not np.all(np.isfinite(k_arr)):
            raise GeometryError(f'CameraInfo K has non-finite values: {k_arr.reshape(-1).tolist()}')
        if not np.any(k_arr != 0):
            raise GeometryError('CameraInfo K and P are all zeros (uncalibrated camera): no ground positions')
        _check_upper(k_arr, 'K')
        return cls(float(k_arr[0, 0]), float(k_arr[1, 1]), float(k_arr[0, 2]), float(k_arr[1, 2]), mounting,
                   np.zeros(3), int(width), int(height))

    @classmethod
    def from_camera_info(cls, info: Any, mounting: Mounting | None = None) -> CameraModel:
        """From any object with CameraInfo's ``k``, ``p``, ``width``, ``height`` attributes (the ROS message,
        rosbags' message, or a namespace); see :meth:`from_matrices`."""
        if info is None:
            raise GeometryError('no CameraInfo received')
        return cls.from_matrices(getattr(info, 'k', None), getattr(info, 'p', None), mounting,
                                 int(getattr(info, 'width', 0) or 0), int(getattr(info, 'height', 0) or 0))

    @classmethod
    def from_yaml(cls, path: Path, mounting: Mounting | None = None) -> CameraModel:
        """From a ROS camera calibration YAML (``camera_calibration`` / ``camera_info_manager`` format:
        ``image_width``, ``image_height``, ``camera_matrix: {rows, cols, data}``, ``projection_matrix``).

        Raises
        ------
        GeometryError
            When the file cannot be read or has no usable matrix.
        """
        import yaml

        try:
            data = yaml.safe_load(Path(path).read_text(encoding='utf-8'))
        except UnicodeDecodeError as exc:
            raise GeometryError(f'cannot read camera info {path}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} '
                                f'at offset {exc.start}); expected a camera calibration YAML') from None
        except OSError as exc:
            raise GeometryError(f'cannot read camera info {path}: {exc.strerror or exc}') from None
        except yaml.YAMLError as exc:
            problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
            raise GeometryError(f'cannot read camera info {path}: not valid YAML: {problem}') from None
        if not isinstance(data, Mapping):
            raise GeometryError(f'{path}: not a camera info YAML mapping')

        def entry(name: str) -> Any:
            value = data.get(name)
            return value.get('data') if isinstance(value, Mapping) else value

        try:
            return cls.from_matrices(entry('camera_matrix') or entry('k'), entry('projection_matrix') or entry('p'),
                                     mounting, _side(data, 'image_width', 'width', path),
                                     _side(data, 'image_height', 'height', path))
        except (TypeError, ValueError, OverflowError) as exc:
            raise GeometryError(f'{path}: {exc}') from None

    def with_mounting(self, mounting: Mounting) -> CameraModel:
        """The same intrinsics with another mounting."""
        return CameraModel(self.fx, self.fy, self.cx, self.cy, mounting, self.offset, self.width, self.height)

    # ------------------------------------------------------------------ projection

    def rays(self, u: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
        """(N, 3) viewing rays through pixels (u, v) in the camera's own frame, scaled to z = 1."""
        u_arr = np.asarray(u, dtype=np.float64).reshape(-1)
        v_arr = np.asarray(v, dtype=np.float64).reshape(-1)
        return np.stack([(u_arr - self.cx) / self.fx, (v_arr - self.cy) / self.fy, np.ones_like(u_arr)], axis=1)

    def project(self, points: ArrayLike) -> NDArray[np.float64]:
        """(N, 2) pixels of (N, 3) points of the reference frame (NaN for points behind the camera)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3) + self.offset
        z = np.where(pts[:, 2] > 1e-9, pts[:, 2], np.nan)
        return np.stack([self.cx + self.fx * pts[:, 0] / z, self.cy + self.fy * pts[:, 1] / z], axis=1)

    def ground_point(self, x_right: ArrayLike, z_forward: ArrayLike) -> NDArray[np.float64]:
        """(N, 3) reference-frame points of the ground at level-frame coordinates (x right, z forward)."""
        x = np.asarray(x_right, dtype=np.float64).reshape(-1)
        z = np.asarray(z_forward, dtype=np.float64).reshape(-1)
        level = np.stack([x, np.full_like(x, self.mounting.height), z], axis=1)
        return level @ self.mounting.rotation.T - self.offset

    def horizon_row(self, u: float | None = None) -> float:
        """Image row of the horizon at column ``u`` (default: the principal point's column)."""
        r = self.mounting.rotation
        u = self.cx if u is None else float(u)
        # Level directions have y_level = 0: the row where row 1 of R^T applied to the ray vanishes.
        a = r[0, 1] * (u - self.cx) / self.fx + r[2, 1]
        return self.cy - self.fy * a / r[1, 1]

    def to_level(self, points: ArrayLike) -> NDArray[np.float64]:
        """(N, 3) reference-frame points in the level frame (origin: the camera centre)."""
        return (np.asarray(points, dtype=np.float64).reshape(-1, 3) + self.offset) @ self.mounting.rotation

    def to_base_footprint(self, points: ArrayLike) -> NDArray[np.float64]:
        """(N, 3) reference-frame points in a base_footprint frame below the camera (x forward, y left, z up)."""
        level = self.to_level(points)
        return np.stack([level[:, 2], -level[:, 0], self.mounting.height - level[:, 1]], axis=1)

    def vectors_to_base_footprint(self, vectors: ArrayLike) -> NDArray[np.float64]:
        """(N, 3) reference-frame vectors (velocities) in the base_footprint frame."""
        level = np.asarray(vectors, dtype=np.float64).reshape(-1, 3) @ self.mounting.rotation
        return np.stack([level[:, 2], -level[:, 0], -level[:, 1]], axis=1)


def _side(data: Mapping[str, Any], key: str, alias: str, path: Path) -> int:
    """An image side of a camera-info YAML: a whole number of pixels (``1.0e+400`` is refused, not an
    OverflowError)."""
    value = data.get(key, data.get(alias, 0)) or 0
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value != int(value) or not 0 <= value <= MAX_PIXELS_SIDE:
        raise GeometryError(f'{path}: {key} must be a whole number of pixels in [0, {MAX_PIXELS_SIDE:g}], got '
                            f'{value!r}')
    return int(value)


def _matrix(values: ArrayLike | None, shape: tuple[int, int], name: str) -> NDArray[np.float64] | None:
    if values is None:
        return None
    try:
        arr = np.asarray(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise GeometryError(f'CameraInfo {name} is not a list of numbers') from None
    if arr.size == 0:
        return None
    if arr.size != shape[0] * shape[1]:
        raise GeometryError(f'CameraInfo {name} has {arr.size} values, expected {shape[0] * shape[1]}')
    return arr.reshape(shape)


def _check_upper(k: NDArray[np.float64], name: str) -> None:
    lower = max(abs(k[1, 0]), abs(k[2, 0]), abs(k[2, 1]))
    if k[0, 0] <= 0 or k[1, 1] <= 0 or abs(k[2, 2] - 1.0) > 1e-6 or lower > 1e-6:
        raise GeometryError(f'CameraInfo {name} is not a pinhole intrinsic matrix (fx={k[0, 0]}, fy={k[1, 1]}, '
                            f'[2,2]={k[2, 2]}, below the diagonal {lower:g}; expected fx, fy > 0, 1 and zeros '
                            f'below the diagonal)')


def mounting_from_degrees(height: float, pitch_deg: float = 0.0, roll_deg: float = 0.0) -> Mounting:
    """A Mounting from angles in degrees."""
    return Mounting(float(height), math.radians(float(pitch_deg)), math.radians(float(roll_deg)))


def camera_from_kitti(p2: Sequence[Sequence[float]] | NDArray[np.float64], mounting: Mounting | None = None,
                      width: int = 0, height: int = 0) -> CameraModel:
    """The model of KITTI's left colour camera from its calib ``P2`` (3x4)."""
    return CameraModel.from_matrices(None, np.asarray(p2, dtype=np.float64), mounting, width, height)
