"""The synthetic street from a second camera: the same walkers, boxes consistent with the camera's /tf_static."""

from __future__ import annotations

import math

import numpy as np
import pytest

from zone_group_ros.cli.demo_cameras import camera_poses
from zone_group_ros.datasets.synth_scene import SynthConfig, simulate
from zone_group_ros.datasets.synth_view import NEAR_Z, RIGHT_CAMERA, PosedCamera, ViewPose, view_scene
from zone_group_ros.geometry.camera import CameraModel
from zone_group_ros.geometry.transform import vehicle_mounting

CFG = SynthConfig(frames=40, width=960, height=540, seed=0)  # from frame 31 cam2 sees people cam1 does not


@pytest.fixture(scope='module')
def scene():  # type: ignore[no-untyped-def]
    return simulate(CFG)


def test_identity_pose_sees_what_camera_1_sees(scene) -> None:  # type: ignore[no-untyped-def]
    view, _ = view_scene(scene, ViewPose())
    for frame in (1, 15, 30):
        mine = {p.id: p.full_box for p in view.frames[frame]}
        theirs = {p.id: p.full_box for p in scene.frames[frame]}
        assert mine == theirs


def test_right_camera_overlaps_in_part(scene) -> None:  # type: ignore[no-untyped-def]
    view, _ = view_scene(scene, RIGHT_CAMERA)
    both = only1 = only2 = 0
    for frame in scene.frames:  # per frame: someone seen by both cameras, someone by one of them only
        ids1, ids2 = {p.id for p in scene.frames[frame]}, {p.id for p in view.frames[frame]}
        both, only1, only2 = both + len(ids1 & ids2), only1 + len(ids1 - ids2), only2 + len(ids2 - ids1)
    assert both and only1 and only2, (both, only1, only2)


def test_boxes_agree_with_the_cameras_transform(scene) -> None:  # type: ignore[no-untyped-def]
    """The foot point of a rendered box, located with the mounting read from the bag's transform, is where the
    person stands (base_link: x = Z, y = -X)."""
    view, _ = view_scene(scene, RIGHT_CAMERA)
    vm = vehicle_mounting(camera_poses()['/cam2'][1])
    assert (vm.mounting.height, vm.mounting.pitch, vm.mounting.roll) == pytest.approx((1.5, 0.0, 0.0), abs=1e-9)
    assert math.degrees(vm.yaw) == pytest.approx(-45.0)
    c = scene.camera
    model = CameraModel(c.focal, c.focal, c.cx, c.cy, vm.mounting)
    checked = 0
    for p in view.frames[20]:
        b = p.full_box
        u, v = b.x + b.w / 2.0, b.y + b.h
        ray = model.rays([u], [v])[0]
        point = ray * (1.5 / ray[1])  # level camera: the ground is y = 1.5 below it
        base = vm.to_vehicle(point[None, :])[0]
        assert (base[0], base[1]) == (pytest.approx(p.z, abs=1e-6), pytest.approx(-p.x, abs=1e-6))
        checked += 1
    assert checked


def test_polygons_are_clipped_at_the_near_plane(scene) -> None:  # type: ignore[no-untyped-def]
    cam = PosedCamera(scene.camera, ViewPose(yaw_deg=90.0))  # looking along +X
    # a ground quad from behind the camera (X < 0) to in front of it (X > 0)
    pts = cam.polygon([(-5.0, 0.0, -1.0), (5.0, 0.0, -1.0), (5.0, 0.0, 1.0), (-5.0, 0.0, 1.0)])
    assert len(pts) == 4 and all(np.isfinite(pts).ravel())
    near_u = [u for u, _ in pts]
    # the clipped edge lies at depth NEAR_Z: its image rows are the ground's row at that depth
    rows = sorted(v for _, v in pts)
    assert rows[-1] == pytest.approx(scene.camera.cy + scene.camera.focal * 1.5 / NEAR_Z)
    assert math.isfinite(sum(near_u))
