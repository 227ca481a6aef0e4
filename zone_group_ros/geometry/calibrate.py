"""Self-calibration of the mounting from the pedestrians themselves (Hoiem, Efros and Hebert, "Putting Objects
in Perspective", CVPR 2006).

For a roughly level camera a person of height ``H`` whose feet are on image row ``v`` is ``h = (v - v0) * H / hc``
pixels tall, with ``v0`` the horizon row and ``hc`` the camera height: box height is linear in the foot row. So

1. a robust line ``h = a v + b`` through many boxes (scikit-learn's RANSAC, which drops occluded, sitting and
   mis-detected people) gives the horizon ``v0 = -b / a`` and ``hc = H / a`` in units of the mean person height;
2. with the intrinsics known, the pitch is ``atan((cy - v0) / fy)``, and a robust nonlinear least-squares fit
   (scipy, soft-L1 loss) of height and pitch refines it on the inliers with the exact pitched-camera model:
   residual ``log(Z_foot(hc, pitch)) - log(fy H / h)`` per box;
3. the spread is residual-based: the covariance ``s^2 (J^T J)^-1`` of the refined fit, ``s^2`` the inliers'
   residual variance, widened by the prior's own spread (``hc`` scales with ``H``: +-``sigma_person / H``).

The roll is taken as zero (boxes cannot tell it from a lateral slope of the ground).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from zone_group_ros.errors import GeometryError
from zone_group_ros.geometry.camera import CameraModel, Mounting
from zone_group_ros.geometry.ground import CueModel

#: Fewest usable boxes for a fit; fewer is an error.
MIN_BOXES = 10


@dataclass(frozen=True)
class Calibration:
    """Estimated mounting and its one-sigma spread.

    Attributes
    ----------
    height, height_sd
        Camera height above the ground and its spread, metres.
    pitch, pitch_sd
        Pitch (positive: looking down) and its spread, radians.
    horizon_row
        Horizon image row at the principal point's column.
    boxes, inliers
        Boxes used, and those the robust line kept.
    """

    height: float
    height_sd: float
    pitch: float
    pitch_sd: float
    horizon_row: float
    boxes: int
    inliers: int

    @property
    def mounting(self) -> Mounting:
        """The estimated mounting (roll 0)."""
        return Mounting(self.height, self.pitch, 0.0)

    def describe(self) -> str:
        """One line: height and pitch with their spreads."""
        return (f'camera height {self.height:.2f} +- {self.height_sd:.2f} m, pitch {math.degrees(self.pitch):.2f} '
                f'+- {math.degrees(self.pitch_sd):.2f} deg, horizon row {self.horizon_row:.1f} '
                f'({self.inliers} of {self.boxes} boxes)')


def _line_fit(foot: NDArray[np.float64], height: NDArray[np.float64],
              seed: int) -> tuple[float, float, NDArray[np.bool_]]:
    from sklearn.linear_model import LinearRegression, RANSACRegressor

    mad = float(np.median(np.abs(height - np.median(height))))
    ransac = RANSACRegressor(LinearRegression(), min_samples=2, residual_threshold=max(1.0, 0.5 * mad),
                             max_trials=200, random_state=seed)
    ransac.fit(foot[:, None], height)
    a = float(ransac.estimator_.coef_[0])
    b = float(ransac.estimator_.intercept_)
    return a, b, np.asarray(ransac.inlier_mask_, dtype=bool)


def self_calibrate(boxes_xywh: ArrayLike, camera: CameraModel, cues: CueModel | None = None,
                   seed: int = 0) -> Calibration:
    """Estimate camera height and pitch from many pedestrian boxes (x, y, w, h; of many frames) seen by a camera
    whose intrinsics are known (its mounting is ignored).

    Raises
    ------
    GeometryError
        With fewer than :data:`MIN_BOXES` finite boxes, foot rows spanning less than 5 % of the image, or a fit
        that makes no sense (box height not growing with the foot row, horizon below the boxes).
    """
    from scipy.optimize import least_squares

    cues = cues or CueModel()
    b = np.asarray(boxes_xywh, dtype=np.float64).reshape(-1, 4)
    b = b[np.isfinite(b).all(axis=1) & (b[:, 2] > 0) & (b[:, 3] > 0)]
    if len(b) < MIN_BOXES:
        raise GeometryError(f'self-calibration needs at least {MIN_BOXES} pedestrian boxes, got {len(b)}')
    foot = b[:, 1] + b[:, 3]
    u = b[:, 0] + b[:, 2] / 2.0
    hpx = b[:, 3]
    span = float(np.ptp(foot))
    scale = float(camera.height or (np.max(foot) - np.min(b[:, 1])))
    if span < 0.05 * max(scale, 1.0):
        raise GeometryError(f'self-calibration needs pedestrians at several distances: the foot rows span only '
                            f'{span:.1f} px')
    a, c, inliers = _line_fit(foot, hpx, seed)
    if not a > 0:
        raise GeometryError(f'self-calibration failed: box height does not grow with the foot row (slope {a:.4f})')
    horizon = -c / a
    if horizon >= float(np.median(foot[inliers])):
        raise GeometryError(f'self-calibration failed: the horizon (row {horizon:.1f}) is below the pedestrians')
    h0 = cues.person_height / a
    pitch0 = math.atan2(camera.cy - horizon, camera.fy)
    rays = camera.rays(u[inliers], foot[inliers])
    log_zh = np.log(camera.fy * cues.person_height / hpx[inliers])

    def residual(params: NDArray[np.float64]) -> NDArray[np.float64]:
        height, pitch = params
        cp, sp = math.cos(pitch), math.sin(pitch)
        level_y = rays[:, 1] * cp + rays[:, 2] * sp      # Rx(pitch) column 1 (roll 0)
        return np.log(height / np.maximum(level_y, 1e-6)) - log_zh

    fit = least_squares(residual, x0=np.array([max(h0, 0.05), pitch0]), loss='soft_l1', f_scale=0.1,
                        bounds=([0.05, -1.0], [100.0, 1.0]))
    height, pitch = (float(v) for v in fit.x)
    res = residual(fit.x)
    dof = max(1, res.size - 2)
    s2 = float(np.sum(res ** 2) / dof)
    try:
        jac = np.asarray(fit.jac, dtype=np.float64)  # dense (the default jac='2-point'), whatever the stubs allow
        cov = np.linalg.inv(jac.T @ jac) * s2
    except np.linalg.LinAlgError:
        raise GeometryError('self-calibration failed: the boxes do not determine height and pitch') from None
    height_sd = math.hypot(math.sqrt(max(cov[0, 0], 0.0)), height * cues.sigma_person / cues.person_height)
    pitch_sd = math.sqrt(max(cov[1, 1], 0.0))
    try:
        mounting = Mounting(height, pitch, 0.0)
    except GeometryError as exc:
        raise GeometryError(f'self-calibration failed: {exc}') from None
    return Calibration(height, height_sd, pitch, pitch_sd, camera.with_mounting(mounting).horizon_row(), len(b),
                       int(inliers.sum()))


#: Depth (m) below which the foot-line cue of a known mounting is precise enough to measure person heights.
NEAR_DEPTH = 10.0


@dataclass(frozen=True)
class HeightScale:
    """Person height as seen in this camera's boxes (metres), its spread and the boxes it comes from."""

    height: float
    spread: float
    boxes: int


def calibrate_person_height(boxes_xywh: ArrayLike, camera: CameraModel, cues: CueModel | None = None,
                            near_depth: float = NEAR_DEPTH, min_boxes: int = 5) -> HeightScale:
    """The box-height cue's scale from the pedestrians nearer than ``near_depth``, where the foot line of a known
    mounting is precise (its error grows with range squared): the median of ``h * Z_foot / fy``, its spread
    1.4826 x MAD. Detectors and annotators draw boxes of their own tightness (KITTI 0016's boxes imply 1.99 m
    people, 0013's 1.71 m), so a fixed prior would bias the far ranges. With fewer than ``min_boxes`` near boxes
    the prior (``cues.person_height``) is returned with ``boxes`` 0."""
    from zone_group_ros.geometry.ground import locate_boxes

    cues = cues or CueModel()
    b = np.asarray(boxes_xywh, dtype=np.float64).reshape(-1, 4)
    est = locate_boxes(camera, b, CueModel(use_height=False))
    near = est.valid & (est.depth_foot < near_depth)
    if int(near.sum()) < min_boxes:
        return HeightScale(cues.person_height, cues.sigma_person, 0)
    heights = b[near, 3] * est.depth_foot[near] / camera.fy
    med = float(np.median(heights))
    mad = float(np.median(np.abs(heights - med))) * 1.4826
    return HeightScale(med, max(mad, 0.01), int(near.sum()))
