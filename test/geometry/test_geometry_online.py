"""zone_group_ros.geometry.online without ROS: which boxes a node keeps and when it re-calibrates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from zone_group_ros.errors import GeometryError
from zone_group_ros.geometry.camera import CameraModel, Mounting
from zone_group_ros.geometry.online import HISTORY, MIN_AUTO_BOXES, REFRESH, OnlineCalibration

K = [1000.0, 0.0, 640.0, 0.0, 1000.0, 360.0, 0.0, 0.0, 1.0]


def person_boxes(camera: CameraModel, xz: np.ndarray, heights: np.ndarray) -> np.ndarray:
    """Exact boxes (x, y, w, h) of people standing at ground points (x, z) of the level frame."""
    feet = camera.project(camera.ground_point(xz[:, 0], xz[:, 1]))
    level_heads = np.stack([xz[:, 0], camera.mounting.height - heights, xz[:, 1]], axis=1)
    heads = camera.project(level_heads @ camera.mounting.rotation.T - camera.offset)
    h = feet[:, 1] - heads[:, 1]
    w = 0.4 * h
    return np.stack([feet[:, 0] - w / 2, feet[:, 1] - h, w, h], axis=1)


def messages(camera: CameraModel, n: int, per_message: int, seed: int = 7, height: float = 1.70) -> list[np.ndarray]:
    """n messages of ``per_message`` exact pedestrian boxes each, spread over 5-40 m."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        xz = np.stack([rng.uniform(-8, 8, per_message), rng.uniform(5, 40, per_message)], axis=1)
        out.append(person_boxes(camera, xz, rng.normal(height, 0.05, per_message)))
    return out


def test_with_a_known_mounting_the_person_height_is_measured_every_refresh_messages() -> None:
    cam = CameraModel.from_matrices(K, None, Mounting(1.5))
    online = OnlineCalibration()
    runs_at = []
    for i, boxes in enumerate(messages(cam, 3 * REFRESH, 8, height=1.95), start=1):
        assert online.learn(boxes, cam, 1.70, auto=False) is None  # no self-calibration made
        if online.runs > len(runs_at):
            runs_at.append(i)
    assert runs_at == [REFRESH, 2 * REFRESH, 3 * REFRESH]
    assert online.person_height == pytest.approx(1.95, abs=0.05)
    assert online.calibration is None and online.boxes == 3 * REFRESH * 8


def test_self_calibration_runs_as_soon_as_there_are_enough_boxes_then_every_refresh_messages() -> None:
    cam = CameraModel.from_matrices(K, None, Mounting(2.0, math.radians(2.0)))
    unknown = cam.with_mounting(Mounting(1.0))
    online = OnlineCalibration()
    made_at = []
    for i, boxes in enumerate(messages(cam, 2 * REFRESH + 10, 10), start=1):
        made = online.learn(boxes, unknown, 1.70, auto=True)
        if made is not None:
            made_at.append(i)
            assert made is online.calibration
    first = math.ceil(MIN_AUTO_BOXES / 10)
    assert made_at == [first, first + REFRESH, first + 2 * REFRESH]
    assert online.calibration is not None and online.calibration.height == pytest.approx(2.0, rel=0.05)
    assert math.degrees(online.calibration.pitch) == pytest.approx(2.0, abs=0.5)
    assert online.person_height is None  # the height scale is measured only at a known mounting


def test_without_enough_boxes_self_calibration_waits() -> None:
    cam = CameraModel.from_matrices(K, None, Mounting(1.5))
    online = OnlineCalibration()
    for boxes in messages(cam, 3 * REFRESH, 1):  # one box a message: 60 boxes after 60 messages
        online.learn(boxes, cam, 1.70, auto=True)
    assert online.runs >= 1 and online.calibration is not None
    few = OnlineCalibration()
    for boxes in messages(cam, 2 * REFRESH, 1):  # 40 boxes: under MIN_AUTO_BOXES, even at the refresh
        assert few.learn(boxes, cam, 1.70, auto=True) is None
    assert few.runs == 0 and few.calibration is None and few.boxes == 2 * REFRESH


def test_the_history_keeps_the_most_recent_boxes() -> None:
    cam = CameraModel.from_matrices(K, None, Mounting(1.5))
    online = OnlineCalibration(history=25, refresh=1000)
    for boxes in messages(cam, 10, 4):
        online.learn(boxes, cam, 1.70, auto=False)
    assert online.boxes == 25 and HISTORY > 25
    online.learn(np.zeros((0, 4)), cam, 1.70, auto=False)  # a message without boxes still counts
    assert online.boxes == 25 and online.runs == 0


def test_a_failing_self_calibration_raises_and_is_retried_on_every_message_until_one_succeeds() -> None:
    cam = CameraModel.from_matrices(K, None, Mounting(1.5))
    online = OnlineCalibration()
    same = np.tile([[100.0, 300.0, 40.0, 100.0]], (10, 1))  # all at one distance: no self-calibration
    failures = []
    for i in range(1, 2 * REFRESH + 6):
        try:
            online.learn(same, cam, 1.70, auto=True)
        except GeometryError as exc:
            assert 'several distances' in str(exc)
            failures.append(i)
    first = math.ceil(MIN_AUTO_BOXES / 10)
    assert failures == list(range(first, 2 * REFRESH + 6))
    assert online.calibration is None and online.runs == len(failures)
    known = OnlineCalibration()  # the height scale at a known mounting fails quietly (too few near boxes)
    for _ in range(REFRESH):
        known.learn(same, cam, 1.70, auto=False)
    assert known.runs == 1 and known.person_height is None
