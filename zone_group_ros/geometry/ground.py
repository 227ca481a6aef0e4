"""Ground positions of pedestrians from their image boxes: two range cues, fused by inverse-variance weighting.

**Foot-line cue.** The ray through the box's foot point (bottom centre) meets the ground plane ``y = height`` of
the level frame at range ``Z_foot``. Its error comes from the foot row (``sigma_foot_px``, the box edge) and
from the ground not being the plane the mounting describes (slopes, camber, a pitching vehicle:
``sigma_ground_deg``, an angle error of the ray), so ``sigma_Z_foot ~ Z^2 / (fy * height) * sqrt(sigma_foot_px^2
+ (fy * sigma_ground)^2)`` plus ``Z * sigma_height / height`` for the mounting height: it grows with the range
squared, and the cue is undefined at and above the horizon.

**Box-height cue.** A person of height ``H`` (prior: mean ``person_height``, spread ``sigma_person``) whose box is
``h`` pixels tall stands at depth ``Z_height = fy * H / h``, whatever the ground does;
``sigma_Z_height = Z * sqrt((sigma_person / H)^2 + (sigma_box_px / h)^2)``: it grows linearly with range.

**Fusion.** ``Z = (Z_foot / s_f^2 + Z_height / s_h^2) / (1 / s_f^2 + 1 / s_h^2)``, ``sigma_Z = (1 / s_f^2 +
1 / s_h^2)^-1/2``: near the camera the foot line dominates (it does not depend on the person's height), far away
and on uneven ground the box height takes over. The position is the point at depth ``Z`` on the foot ray, so
the lateral position always follows the foot point. All functions are vectorised over boxes (no Python loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from zone_group_ros.errors import GeometryError
from zone_group_ros.geometry.camera import CameraModel

#: Half a body width added to a group's extent radius, metres (GroupArray.extent_radius).
BODY_RADIUS = 0.3


@dataclass(frozen=True, slots=True)
class CueModel:
    """The error model of the two range cues (see the module docstring); every value finite and >= 0.

    Attributes
    ----------
    person_height, sigma_person
        Prior on a pedestrian's height, metres: 1.70 +- 0.09 (adult mean and spread of both sexes together,
        about 5 %).
    sigma_box_px
        One-sigma error of a box's height, pixels.
    sigma_foot_px
        One-sigma error of the foot row, pixels.
    sigma_ground_deg
        Ground-plane error seen as a ray-angle error, degrees (a 1 degree slope or pitch error moves the foot
        row by ``fy * 0.0175`` px); 0.5 by default.
    sigma_camera_height
        One-sigma error of the camera height, metres.
    sigma_lateral_px
        One-sigma error of the foot point's column, pixels (on top of 10 % of the box width).
    use_height
        False: the foot-line cue only (positions of non-person boxes, e.g. a group's union box).
    """

    person_height: float = 1.70
    sigma_person: float = 0.09
    sigma_box_px: float = 2.0
    sigma_foot_px: float = 2.0
    sigma_ground_deg: float = 0.5
    sigma_camera_height: float = 0.05
    sigma_lateral_px: float = 2.0
    use_height: bool = True

    def __post_init__(self) -> None:
        """Raise GeometryError naming the bad value."""
        for name in ('person_height', 'sigma_person', 'sigma_box_px', 'sigma_foot_px', 'sigma_ground_deg',
                     'sigma_camera_height', 'sigma_lateral_px'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise GeometryError(f'{name} must be finite and >= 0, got {value}')
        if self.person_height <= 0:
            raise GeometryError(f'person_height must be > 0, got {self.person_height}')


_DEFAULT_CUES = CueModel()


@dataclass(frozen=True)
class GroundEstimate:
    """Ground positions of N boxes (reference frame of the camera model, metres); rows with ``valid`` False are 0.

    Attributes
    ----------
    valid
        (N,) bool: a position was found (finite box, foot line below the horizon).
    position
        (N, 3) ground contact points.
    sigma_range, sigma_lateral
        (N,) one-sigma errors along and across the viewing direction, metres.
    depth_foot, depth_height
        (N,) depth of each cue alone (NaN where the cue is undefined), for diagnostics and evaluation.
    """

    valid: NDArray[np.bool_]
    position: NDArray[np.float64]
    sigma_range: NDArray[np.float64]
    sigma_lateral: NDArray[np.float64]
    depth_foot: NDArray[np.float64]
    depth_height: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.valid.size)


def _boxes(boxes_xywh: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(boxes_xywh, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 4))
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise GeometryError(f'boxes must be an (N, 4) array of x, y, w, h, got shape {arr.shape}')
    return arr


def locate_boxes(camera: CameraModel, boxes_xywh: ArrayLike, cues: CueModel | None = None) -> GroundEstimate:
    """Ground positions of pedestrian boxes (x, y, w, h pixels, (N, 4)).

    Boxes with NaN, infinite or non-positive sizes, and boxes whose foot line is at or above the horizon, come
    back invalid; nothing raises for a bad row. (Written as few whole-array operations as possible: at 50 boxes
    the cost is NumPy's per-call overhead, not arithmetic.)
    """
    cues = cues or _DEFAULT_CUES
    b = _boxes(boxes_xywh)
    n = b.shape[0]
    x, y, w, h = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    rot = camera.rotation
    cam_h = camera.mounting.height
    with np.errstate(invalid='ignore', divide='ignore', over='ignore'):
        rays = np.empty((n, 3))
        rays[:, 0] = (x + 0.5 * w - camera.cx) / camera.fx   # foot point (bottom centre), camera frame, z = 1
        rays[:, 1] = (y + h - camera.cy) / camera.fy
        rays[:, 2] = 1.0
        level_y = rays @ rot[:, 1]                            # y of the level-frame ray
        ok = (w > 0) & (h > 0) & (level_y > 1e-6)             # NaN compares False: non-finite rows drop out
        depth_foot = cam_h / level_y                          # camera z at which the ray meets the ground
        # d(depth)/d(row) = depth^2 / (fy * cam_h) for a level camera (rows per ray angle: fy).
        sigma_row = math.hypot(cues.sigma_foot_px, camera.fy * math.radians(cues.sigma_ground_deg))
        k_row = sigma_row / (camera.fy * cam_h)
        k_h = cues.sigma_camera_height / cam_h
        var_foot = depth_foot ** 2 * ((depth_foot * k_row) ** 2 + k_h ** 2)
        if cues.use_height:
            depth_height = (camera.fy * cues.person_height) / h
            rel = cues.sigma_person / cues.person_height
            var_height = depth_height ** 2 * (rel * rel + (cues.sigma_box_px / h) ** 2)
            w_f, w_h = 1.0 / var_foot, 1.0 / var_height
            total = w_f + w_h
            depth = (depth_foot * w_f + depth_height * w_h) / total
            sigma_depth = np.sqrt(1.0 / total)
        else:
            depth_height = (camera.fy * cues.person_height) / h
            depth, sigma_depth = depth_foot, np.sqrt(var_foot)
        points = rays * depth[:, None]
        if camera.offset.any():
            points -= camera.offset                           # reference frame
        ok &= np.isfinite(points).all(axis=1) & (depth > 0)
        ray_len = np.sqrt(rays[:, 0] ** 2 + rays[:, 1] ** 2 + 1.0)
        sigma_range = sigma_depth * ray_len
        sigma_lateral = depth * ray_len * np.sqrt(cues.sigma_lateral_px ** 2 + (0.1 * w) ** 2) / camera.fx
    bad = ~ok
    if bad.any():
        points[bad] = 0.0
        sigma_range[bad] = 0.0
        sigma_lateral[bad] = 0.0
        depth_foot[bad] = np.nan
        depth_height[bad] = np.nan
    return GroundEstimate(ok, points, sigma_range, sigma_lateral, depth_foot, depth_height)


@dataclass(frozen=True)
class GroupGround:
    """Ground position of groups: (G,) valid, (G, 3) position, (G,) sigmas and extent radius (metres)."""

    valid: NDArray[np.bool_]
    position: NDArray[np.float64]
    sigma_range: NDArray[np.float64]
    sigma_lateral: NDArray[np.float64]
    extent_radius: NDArray[np.float64]


def group_ground(estimate: GroundEstimate, labels: ArrayLike, n_groups: int) -> GroupGround:
    """Each group's ground position: the mean of its members' valid ground points; its extent radius: the
    largest member distance from it plus :data:`BODY_RADIUS`; its sigmas: the members' mean sigmas (members'
    errors share the calibration, so they do not average out). ``labels[i]`` is member i's group in 0..G-1."""
    lab = np.asarray(labels, dtype=np.int64).reshape(-1)
    if lab.size != len(estimate):
        raise GeometryError(f'{lab.size} labels for {len(estimate)} ground points')
    valid = estimate.valid & (lab >= 0) & (lab < n_groups)
    idx = lab[valid]
    pos = estimate.position[valid]
    count = np.bincount(idx, minlength=n_groups)
    has = count > 0
    inv = 1.0 / np.maximum(count, 1)
    mean = np.empty((n_groups, 3))
    for k in range(3):
        mean[:, k] = np.bincount(idx, pos[:, k], n_groups) * inv
    diff = pos - mean[idx]
    dist = np.sqrt((diff * diff).sum(axis=1))
    radius = np.zeros(n_groups)
    np.maximum.at(radius, idx, dist)
    s_range = np.bincount(idx, estimate.sigma_range[valid], n_groups) * inv
    s_lat = np.bincount(idx, estimate.sigma_lateral[valid], n_groups) * inv
    return GroupGround(has, mean, s_range, s_lat, np.where(has, radius + BODY_RADIUS, 0.0))


def box_ground(camera: CameraModel, boxes_xywh: ArrayLike) -> GroupGround:
    """Ground positions of group boxes (the tracker's union / tracked boxes) from their foot line alone (a union
    box's height is no person's height); the extent radius is half the box width on the ground plus nothing
    more (the box already holds the bodies)."""
    b = _boxes(boxes_xywh)
    est = locate_boxes(camera, b, CueModel(use_height=False))
    with np.errstate(invalid='ignore'):
        depth = np.where(est.valid, est.depth_foot, 0.0)
        radius = np.where(est.valid, 0.5 * b[:, 2] * depth / camera.fx, 0.0) if b.size else np.zeros(0)
    return GroupGround(est.valid, est.position, est.sigma_range, est.sigma_lateral, np.maximum(radius, 0.0))


class GroundVelocity:
    """Ground velocity per id (m/s) from successive positions: exponential smoothing of position differences.

    ``update(ids, stamps, positions, valid)`` returns (N, 3) velocities and an (N,) validity mask: a velocity is
    valid from an id's second valid position on (a later stamp than the one before). Ids not updated for
    ``forget_after`` seconds of stamps are forgotten.
    """

    def __init__(self, smoothing: float = 0.5, forget_after: float = 5.0) -> None:
        if not (math.isfinite(smoothing) and 0.0 < smoothing <= 1.0):
            raise GeometryError(f'velocity smoothing must be in (0, 1], got {smoothing}')
        self.smoothing = float(smoothing)
        self.forget_after = float(forget_after)
        self._state: dict[int, tuple[float, NDArray[np.float64], NDArray[np.float64] | None]] = {}

    def update(self, ids: ArrayLike, stamp: float, positions: ArrayLike,
               valid: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Velocities of the ids at ``stamp`` (seconds) given their positions (N, 3) and validity (N,)."""
        id_list = [int(i) for i in np.asarray(ids).reshape(-1)]
        pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        ok = np.asarray(valid, dtype=bool).reshape(-1)
        out = np.zeros((len(id_list), 3))
        out_ok = np.zeros(len(id_list), dtype=bool)
        for row, gid in enumerate(id_list):
            if not ok[row]:
                continue
            prev = self._state.get(gid)
            vel: NDArray[np.float64] | None = None
            if prev is not None:
                t0, p0, v0 = prev
                dt = stamp - t0
                if dt <= 0:
                    vel = v0
                else:
                    raw = (pos[row] - p0) / dt
                    vel = raw if v0 is None else v0 + self.smoothing * (raw - v0)
            if prev is None or stamp > prev[0]:
                self._state[gid] = (stamp, pos[row].copy(), vel)
            if vel is not None:
                out[row], out_ok[row] = vel, True
        for gid in [g for g, (t, _, _) in self._state.items() if stamp - t > self.forget_after]:
            del self._state[gid]
        return out, out_ok
