"""Rigid transforms and a camera's mounting read from the transform vehicle <- optical frame."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.errors import GeometryError
from zone_group_ros.geometry.camera import CameraModel
from zone_group_ros.geometry.transform import RigidTransform, optical_transform, vehicle_mounting


def test_level_forward_camera_looks_along_x() -> None:
    t = optical_transform('base_link', 'cam', 0.0, 0.0, 1.5, 0.0)
    # the optical z axis (forward) is the vehicle's x, optical x (right) is -y, optical y (down) is -z
    np.testing.assert_allclose(t.apply_vectors(np.eye(3)), [[0, -1, 0], [0, 0, -1], [1, 0, 0]], atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(x=st.floats(-5, 5), y=st.floats(-5, 5), h=st.floats(0.2, 4.0), yaw=st.floats(-3.1, 3.1),
       pitch=st.floats(-0.9, 0.9), roll=st.floats(-0.9, 0.9))
def test_mounting_round_trip(x: float, y: float, h: float, yaw: float, pitch: float, roll: float) -> None:
    vm = vehicle_mounting(optical_transform('base_link', 'cam', x, y, h, yaw, pitch, roll))
    assert vm.mounting.height == pytest.approx(h)
    assert vm.mounting.pitch == pytest.approx(pitch, abs=1e-9)
    assert vm.mounting.roll == pytest.approx(roll, abs=1e-9)
    assert math.remainder(vm.yaw - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert (vm.x, vm.y) == pytest.approx((x, y))


def test_ground_points_land_on_the_vehicle_ground() -> None:
    yaw, pitch = math.radians(-40.0), math.radians(5.0)
    vm = vehicle_mounting(optical_transform('base_link', 'cam', 1.2, -0.4, 1.5, yaw, pitch, math.radians(2.0)))
    camera = CameraModel(500.0, 500.0, 480.0, 270.0, vm.mounting)
    on_vehicle = vm.to_vehicle(camera.ground_point([0.5], [10.0]))[0]
    # 10 m along the viewing direction and 0.5 m to its right, from where the camera sits
    expected = (1.2 + 10 * math.cos(yaw) + 0.5 * math.sin(yaw), -0.4 + 10 * math.sin(yaw) - 0.5 * math.cos(yaw), 0.0)
    np.testing.assert_allclose(on_vehicle, expected, atol=1e-9)


def test_not_an_optical_frame_is_refused() -> None:
    # a camera_link-style frame (x forward, z up) is 90 degrees off an optical frame
    t = RigidTransform.from_quaternion('base_link', 'camera_link', [0, 0, 1.5], [0, 0, 0, 1])
    with pytest.raises(GeometryError, match='is camera_link an optical frame'):
        vehicle_mounting(t)


def test_below_the_ground_is_refused() -> None:
    with pytest.raises(GeometryError, match='camera height must be in'):
        vehicle_mounting(optical_transform('base_link', 'cam', 0.0, 0.0, -0.2, 0.0))


@pytest.mark.parametrize(('t', 'q', 'match'), [
    ([0, 0, math.nan], [0, 0, 0, 1], 'non-finite'),
    ([0, 0, 0], [0, 0, 0, 0], 'zero quaternion'),
    ([0, 0, 0], [0, 0, math.inf, 1], 'non-finite'),
])
def test_bad_transform_values(t: list[float], q: list[float], match: str) -> None:
    with pytest.raises(GeometryError, match=match):
        RigidTransform.from_quaternion('a', 'b', t, q)


def test_inverse_and_chain() -> None:
    a = RigidTransform.from_quaternion('odom', 'base_link', [5, 2, 0], [0, 0, math.sin(0.2), math.cos(0.2)])
    b = optical_transform('base_link', 'cam', 1.0, 0.0, 1.5, 0.3)
    p = np.array([[0.3, 1.5, 10.0]])
    np.testing.assert_allclose(a.then(b).apply(p), a.apply(b.apply(p)), atol=1e-9)
    np.testing.assert_allclose(b.inverse().apply(b.apply(p)), p, atol=1e-12)
    with pytest.raises(GeometryError, match='cannot chain'):
        b.then(a)
