"""A second camera on the synthetic street: the same scene (same seed, same walkers) seen from another pose.

The scene of ``synth_scene`` is simulated once, for its own camera (camera 1: level, at the world origin, looking
along Z); :func:`generate_view` renders it from a :class:`ViewPose` on the same vehicle (a position on the ground
plane and a yaw, the same eye height and intrinsics) and writes it in the same MOT17 layout. The people are the
scene's walkers at the scene's positions (who is in the street at a frame is the scene's own rule, so a walker
leaves the street where camera 1 stops following it); the background is the street drawn with polygons clipped at
the camera's near plane (camera 1's renderer never needs that: everything it draws is in front of it).

World frame (``synth_scene``): X right, Z forward, y up; a pose's yaw turns the camera to the right (towards +X).
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.datasets.groups_csv import write_group_labels
from zone_group_ros.datasets.mot import write_mot_boxes
from zone_group_ros.datasets.synth import _write_calib, _write_seqinfo
from zone_group_ros.datasets.synth_render import _poly, draw_person
from zone_group_ros.datasets.synth_scene import (
    BACKGROUND_GRAIN,
    GAIT_CYCLE_M,
    ZEBRA_Z,
    Camera,
    PersonState,
    Street,
    SynthConfig,
    SynthScene,
    _Spawner,
    simulate,
    visible_fractions,
)
from zone_group_ros.errors import DatasetError
from zone_group_ros.types import Box

#: Nearest depth (metres, camera frame) drawn; polygons are clipped there.
NEAR_Z = 0.2


@dataclass(frozen=True, slots=True)
class ViewPose:
    """Where a camera sits on the ground plane (X right, Z forward, metres) and its yaw (degrees, to the right)."""

    x: float = 0.0
    z: float = 0.0
    yaw_deg: float = 0.0


#: The second camera of ``zone-group demo --cameras 2``: on the vehicle's right side, turned 45 degrees right,
#: so that with a 70 degree field of view the two views share 25 degrees (the right sidewalk from about 8 m).
RIGHT_CAMERA = ViewPose(x=0.8, z=0.0, yaw_deg=45.0)


@dataclass(frozen=True, slots=True)
class PosedCamera:
    """Camera 1's intrinsics at another pose: world points to its level camera frame, and projections."""

    base: Camera
    pose: ViewPose

    def to_camera(self, x: float, z: float) -> tuple[float, float]:
        """(x right, z forward) of a world ground position in this camera's frame."""
        yaw = math.radians(self.pose.yaw_deg)
        dx, dz = x - self.pose.x, z - self.pose.z
        return (math.cos(yaw) * dx - math.sin(yaw) * dz, math.sin(yaw) * dx + math.cos(yaw) * dz)

    def project(self, x: float, y_up: float, z: float) -> tuple[float, float]:
        """Image (u, v) of a world point in front of the camera."""
        xc, zc = self.to_camera(x, z)
        return self.base.project(xc, y_up, zc)

    def person_box(self, x: float, z: float, height_m: float) -> Box:
        """Unclipped box of a person standing at world ground point (x, z) (a billboard facing the camera)."""
        xc, zc = self.to_camera(x, z)
        return self.base.person_box(xc, zc, height_m)

    def polygon(self, pts: Sequence[tuple[float, float, float]]) -> list[tuple[float, float]]:
        """Image polygon of a world polygon, clipped at :data:`NEAR_Z` (Sutherland-Hodgman on one plane)."""
        cam = [(*self.to_camera(x, z), y) for x, y, z in pts]  # (xc, zc, y_up)
        out: list[tuple[float, float, float]] = []
        for i, a in enumerate(cam):
            b = cam[(i + 1) % len(cam)]
            a_in, b_in = a[1] >= NEAR_Z, b[1] >= NEAR_Z
            if a_in:
                out.append(a)
            if a_in != b_in:
                t = (NEAR_Z - a[1]) / (b[1] - a[1])
                out.append((a[0] + t * (b[0] - a[0]), NEAR_Z, a[2] + t * (b[2] - a[2])))
        return [self.base.project(xc, y, zc) for xc, zc, y in out]


def _fill(img: NDArray[np.uint8], pts: list[tuple[float, float]], color: tuple[int, int, int]) -> None:
    if len(pts) >= 3:
        h, w = img.shape[:2]
        clipped = [(min(max(u, -4.0 * w), 5.0 * w), min(max(v, -4.0 * h), 5.0 * h)) for u, v in pts]
        _poly(img, clipped, color)


def render_view_background(camera: PosedCamera, street: Street, rng: np.random.Generator) -> NDArray[np.uint8]:
    """The street of ``synth_render.render_background`` (sky, ground, road, sidewalks, marks, facades, texture),
    drawn from a posed camera; windows are left out."""
    c = camera.base
    w, h = c.width, c.height
    rows = np.arange(h, dtype=np.float32)[:, None]
    sky_t = np.clip(rows / max(c.cy, 1.0), 0.0, 1.0)
    top, bottom = np.array([200, 150, 100], np.float32), np.array([235, 220, 205], np.float32)
    img = np.empty((h, w, 3), dtype=np.uint8)
    img[:] = (top[None, None, :] * (1 - sky_t[:, :, None]) + bottom[None, None, :] * sky_t[:, :, None]).astype(np.uint8)
    _poly(img, [(0, c.cy), (w, c.cy), (w, h), (0, h)], (120, 125, 128))
    z_far, z_near = 400.0, -40.0

    def ground(x1: float, x2: float, z1: float, z2: float, color: tuple[int, int, int]) -> None:
        _fill(img, camera.polygon([(x1, 0.0, z1), (x2, 0.0, z1), (x2, 0.0, z2), (x1, 0.0, z2)]), color)

    ground(street.road_left, street.road_right, z_near, z_far, (88, 90, 92))
    ground(street.road_right, street.right_facade, z_near, z_far, (150, 160, 168))
    ground(street.left_facade, street.road_left, z_near, z_far, (145, 155, 160))
    ground(street.road_right, street.road_right + street.curb, z_near, z_far, (185, 190, 195))
    ground(street.road_left - street.curb, street.road_left, z_near, z_far, (185, 190, 195))
    centre = (street.road_left + street.road_right) / 2.0
    for z in np.arange(3.0, 150.0, 9.0):
        ground(centre - 0.07, centre + 0.07, float(z), float(z) + 3.0, (225, 228, 230))
    for k in range(int(street.road_right - street.road_left)):
        x1 = street.road_left + 0.3 + k
        ground(x1, x1 + 0.5, ZEBRA_Z[0], ZEBRA_Z[1], (215, 218, 220))
    a, b = street.road_right + street.curb, street.right_facade
    for z in np.arange(-10.0, 80.0, 1.2):
        ground(a, b, float(z), float(z) + 0.04, (120, 128, 135))
    for xf in (street.right_facade, street.left_facade):
        blocks: list[tuple[float, float, float, tuple[int, int, int]]] = []
        z = -40.0
        while z < 160.0:
            length, height_b = float(rng.uniform(8.0, 20.0)), float(rng.uniform(7.0, 22.0))
            base = rng.integers(70, 200, size=3)
            blocks.append((z, z + length, height_b, (int(base[0]), int(base[1]), int(base[2]))))
            z += length
        # far to near from this camera: the facade blocks by their distance, farthest first
        for z1, z2, hb, color in sorted(blocks, key=lambda q: -abs(camera.to_camera(xf, (q[0] + q[1]) / 2)[1])):
            _fill(img, camera.polygon([(xf, 0.0, z1), (xf, hb, z1), (xf, hb, z2), (xf, 0.0, z2)]), color)
    grain = rng.normal(0.0, BACKGROUND_GRAIN, size=(h, w)).astype(np.float32)
    blotch = cv2.GaussianBlur(rng.normal(0.0, 30.0, size=(h, w)).astype(np.float32), (0, 0), 6.0)
    return np.clip(img.astype(np.float32) + (grain + blotch)[:, :, None], 0, 255).astype(np.uint8)


def view_scene(scene: SynthScene, pose: ViewPose) -> tuple[SynthScene, PosedCamera]:
    """The scene's walkers as seen from ``pose``: a SynthScene whose frames hold this camera's people (boxes,
    visibility, far to near), and the posed camera. Its ``camera`` is camera 1's (same intrinsics)."""
    cfg = scene.config
    camera = PosedCamera(scene.camera, pose)
    # who is in the street at a frame: the scene's own rule (spawned, not yet finished along its path)
    finished = _Spawner(cfg, scene.camera, scene.street, np.random.default_rng(0)).finished
    frames: dict[int, list[PersonState]] = {}
    for frame in range(1, cfg.frames + 1):
        states = []
        for g in scene.groups:
            if g.start_frame > frame or (frame > g.start_frame and finished(g, frame)):
                continue
            gx, gz = g.position(frame, cfg.fps)
            for m in g.members:
                x, z = gx + m.offset_x, gz + m.offset_z
                zc = camera.to_camera(x, z)[1]
                if zc >= 1.5 and z >= 1.5:
                    states.append((zc, m, g, x, z))
        states.sort(key=lambda s: (-s[0], s[1].id))
        boxes = [camera.person_box(x, z, m.height_m) for _, m, _, x, z in states]
        vis = visible_fractions(boxes, cfg.width, cfg.height)
        people = []
        t = (frame - 1) / cfg.fps
        for (_, m, g, x, z), full, v in zip(states, boxes, vis, strict=True):
            x1, y1 = max(full.x, 0.0), max(full.y, 0.0)
            x2, y2 = min(full.x2, float(cfg.width)), min(full.y2, float(cfg.height))
            if x2 - x1 < 1.0 or y2 - y1 < 1.0:
                continue
            side_view = g.kind == 'cross'
            facing = g.side if side_view else (1 if g.kind == 'toward' else -1)
            phase = m.look.phase0 + 2.0 * math.pi * math.hypot(g.vx, g.vz) * t / GAIT_CYCLE_M
            box = Box(round(x1, 2), round(y1, 2), round(x2 - x1, 2), round(y2 - y1, 2))
            people.append(PersonState(m.id, g.id, x, z, m.height_m, side_view, facing, phase, m.look, full, box,
                                      round(v, 4)))
        frames[frame] = people
    return SynthScene(cfg, scene.camera, scene.street, scene.groups, frames), camera


def generate_view(out_dir: Path, config: SynthConfig, pose: ViewPose,
                  progress: Callable[[int], object] | None = None) -> SynthScene:
    """Simulate the scene of ``config`` and write its view from ``pose`` into ``out_dir`` (MOT17 layout, as
    ``synth.generate_sequence``; written into a hidden sibling first). Returns the view's scene.

    Raises
    ------
    DatasetError
        If ``out_dir`` exists and is not empty, or a file cannot be written.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
        raise DatasetError(f'output folder {out_dir} exists and is not empty')
    view, camera = view_scene(simulate(config), pose)
    rng = np.random.default_rng([config.seed, 2])
    background = render_view_background(camera, view.street, rng)
    noise = [rng.normal(0.0, config.noise_sigma, size=(config.height, config.width, 1)).astype(np.int16)
             .repeat(3, axis=2) for _ in range(4)] if config.noise_sigma > 0 else []
    tmp = out_dir.with_name(f'.{out_dir.name}.partial-{os.getpid()}')
    try:
        (tmp / 'img1').mkdir(parents=True)
        buf = np.empty_like(background)
        for frame in range(1, config.frames + 1):
            np.copyto(buf, background)
            for p in view.frames[frame]:
                draw_person(buf, p)
            if noise:
                cv2.add(buf, noise[frame % len(noise)], dst=buf, dtype=cv2.CV_8U)
            if not cv2.imwrite(str(tmp / 'img1' / f'{frame:06d}.jpg'), buf,
                               [cv2.IMWRITE_JPEG_QUALITY, config.jpeg_quality]):
                raise DatasetError(f'cannot write image {out_dir / "img1" / f"{frame:06d}.jpg"}')
            if progress is not None:
                progress(1)
        write_mot_boxes(tmp / 'gt' / 'gt.txt', view.annotations())
        write_group_labels(tmp / 'groups.csv', view.group_labels())
        _write_seqinfo(tmp / 'seqinfo.ini', config)
        _write_calib(tmp / 'calib.txt', view)
        tmp.replace(out_dir)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise DatasetError(f'cannot write the sequence {out_dir}: {exc}') from exc
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return view
