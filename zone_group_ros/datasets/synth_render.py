"""Rendering of the synthetic street (see ``synth_scene``): textured background and walking people, drawn
far-to-near with OpenCV at sub-pixel precision.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.datasets.synth_scene import (
    BACKGROUND_GRAIN,
    SIDE_HIP_DX,
    SIDE_LEG_SWING,
    SIDE_TORSO_W,
    WIDTH_RATIO,
    ZEBRA_Z,
    Camera,
    PersonState,
    Street,
    SynthScene,
    scale_color,
)

#: Sub-pixel bits used for every OpenCV drawing call.
_SHIFT = 4
_ONE = 1 << _SHIFT

# --------------------------------------------------------------------------------------------------- rendering

def _pt(x: float, y: float) -> tuple[int, int]:
    return (int(round(x * _ONE)), int(round(y * _ONE)))



def _poly(img: NDArray[np.uint8], pts: Sequence[tuple[float, float]], color: tuple[int, int, int]) -> None:
    arr = np.array([_pt(x, y) for x, y in pts], dtype=np.int32)
    cv2.fillConvexPoly(img, arr, color, cv2.LINE_AA, _SHIFT)


def render_background(camera: Camera, street: Street, rng: np.random.Generator) -> NDArray[np.uint8]:
    """The static street: sky, buildings with windows, sidewalks, road with lane marks and a zebra crossing."""
    w, h = camera.width, camera.height
    rows = np.arange(h, dtype=np.float32)[:, None]
    sky_t = np.clip(rows / max(camera.cy, 1.0), 0.0, 1.0)
    img = np.empty((h, w, 3), dtype=np.uint8)
    top, bottom = np.array([200, 150, 100], np.float32), np.array([235, 220, 205], np.float32)
    img[:] = (top[None, None, :] * (1 - sky_t[:, :, None]) + bottom[None, None, :] * sky_t[:, :, None]).astype(np.uint8)
    z_far, z_near = 400.0, 0.3

    def ground(x1: float, x2: float, z1: float, z2: float, color: tuple[int, int, int]) -> None:
        pts = [camera.project(x1, 0.0, z1), camera.project(x2, 0.0, z1),
               camera.project(x2, 0.0, z2), camera.project(x1, 0.0, z2)]
        _poly(img, pts, color)

    # Ground: far strip to the horizon, then sidewalks, curbs and the road.
    _poly(img, [(0, camera.cy), (w, camera.cy), (w, h), (0, h)], (120, 125, 128))
    ground(street.road_left, street.road_right, z_near, z_far, (88, 90, 92))
    ground(street.road_right, street.right_facade, z_near, z_far, (150, 160, 168))
    ground(street.left_facade, street.road_left, z_near, z_far, (145, 155, 160))
    ground(street.road_right, street.road_right + street.curb, z_near, z_far, (185, 190, 195))
    ground(street.road_left - street.curb, street.road_left, z_near, z_far, (185, 190, 195))
    # Lane marks: a dashed centre line and a zebra crossing.
    centre = (street.road_left + street.road_right) / 2.0
    z = 3.0
    while z < 150.0:
        ground(centre - 0.07, centre + 0.07, z, z + 3.0, (225, 228, 230))
        z += 9.0
    for k in range(int((street.road_right - street.road_left) / 1.0)):
        x1 = street.road_left + 0.3 + k * 1.0
        ground(x1, x1 + 0.5, ZEBRA_Z[0], ZEBRA_Z[1], (215, 218, 220))
    # Paving joints on the sidewalks.
    for side in (1, -1):
        a = street.road_right + street.curb if side > 0 else street.left_facade
        b = street.right_facade if side > 0 else street.road_left - street.curb
        z = 2.0
        while z < 80.0:
            ground(a, b, z, z + 0.04, (120, 128, 135))
            z += 1.2
    # Buildings along both facades, far to near.
    for xf in (street.right_facade, street.left_facade):
        blocks: list[tuple[float, float, float, tuple[int, int, int]]] = []
        z = 3.0
        while z < 160.0:
            length = float(rng.uniform(8.0, 20.0))
            height_b = float(rng.uniform(7.0, 22.0))
            base = rng.integers(70, 200, size=3)
            blocks.append((z, z + length, height_b, (int(base[0]), int(base[1]), int(base[2]))))
            z += length
        for z1, z2, hb, color in reversed(blocks):
            pts = [camera.project(xf, 0.0, z1), camera.project(xf, hb, z1),
                   camera.project(xf, hb, z2), camera.project(xf, 0.0, z2)]
            _poly(img, pts, color)
            dark = scale_color(color, 0.45)
            floor = 3.2
            y = 1.0
            while y + 1.5 < hb:
                zz = z1 + 0.8
                while zz + 1.2 < z2:
                    wp = [camera.project(xf, y, zz), camera.project(xf, y + 1.5, zz),
                          camera.project(xf, y + 1.5, zz + 1.2), camera.project(xf, y, zz + 1.2)]
                    _poly(img, wp, dark)
                    zz += 2.5
                y += floor
    # Texture: static per-pixel grain plus a blurred blotch field.
    grain = rng.normal(0.0, BACKGROUND_GRAIN, size=(h, w)).astype(np.float32)
    blotch = cv2.GaussianBlur(rng.normal(0.0, 30.0, size=(h, w)).astype(np.float32), (0, 0), 6.0)
    tex = (grain + blotch)[:, :, None]
    return np.clip(img.astype(np.float32) + tex, 0, 255).astype(np.uint8)


#: Body proportions of :func:`draw_person`, fractions of the height measured down from the top of the head.
_LEG_T, _ARM_T = 0.075, 0.05  # leg and arm line thickness
_HIP_Y = 0.52
_ANKLE_Y = 1.0 - _LEG_T / 2.0 - 0.003  # round line caps end at the foot line
_SH_Y = 0.19  # shoulders


class _Body:
    """Drawing in a person's body coordinates: x from the box centre, y down from the head top, both fractions of
    the box height; every line keeps half its thickness away from the box edges."""

    def __init__(self, img: NDArray[np.uint8], p: PersonState) -> None:
        b = p.full_box
        self.img = img
        self.hpx = b.h
        self.cx, self.top = b.x + b.w / 2.0, b.y
        self.half = WIDTH_RATIO / 2.0

    def point(self, x: float, y: float) -> tuple[int, int]:
        """A body point in sub-pixel image coordinates."""
        return _pt(self.cx + x * self.hpx, self.top + y * self.hpx)

    def limb(self, pts: Sequence[tuple[float, float]], thick: float, color: tuple[int, int, int]) -> None:
        """A polyline of ``thick`` (a fraction of the height) through ``pts``, its round caps inside the box."""
        t = max(1, int(round(thick * self.hpx)))
        # Keep the round line caps inside the box.
        mx, my = self.half - thick / 2.0 - 0.004, thick / 2.0 + 0.004
        pts = [(min(max(x, -mx), mx), min(max(y, my), 1.0 - my)) for x, y in pts]
        for (xa, ya), (xb, yb) in pairwise(pts):
            cv2.line(self.img, self.point(xa, ya), self.point(xb, yb), color, t, cv2.LINE_AA, _SHIFT)

    def torso(self, corners: Sequence[tuple[float, float]], color: tuple[int, int, int]) -> None:
        """A filled polygon through body points."""
        _poly(self.img, [(self.cx + x * self.hpx, self.top + y * self.hpx) for x, y in corners], color)


def _draw_side_view(body: _Body, p: PersonState, s: float) -> float:
    """Legs, torso and arms of a person crossing the street; returns the head's x offset."""
    look, half, f = p.look, body.half, p.facing
    # Three-quarter view while crossing: scissor legs whose thigh and shin angles follow the gait phase
    # (the trailing knee bends), hips a little apart, a torso nearly as wide as from the front.
    seg = (_ANKLE_Y - _HIP_Y) / 2.0
    legs = []
    for sign in (1.0, -1.0):  # far leg first, then near leg
        a = SIDE_LEG_SWING * s * sign
        hip = (-f * sign * SIDE_HIP_DX, _HIP_Y)
        knee = (hip[0] + f * seg * math.sin(a), _HIP_Y + seg * math.cos(a))
        bend = 0.3 * max(0.0, -s * sign)
        ankle = (knee[0] + f * seg * math.sin(a - bend), knee[1] + seg * math.cos(a - bend))
        legs.append((sign, hip, knee, ankle))
    # The lower foot stands on the foot line (the legs stretch a little rather than the body bobbing).
    drop = _ANKLE_Y - max(leg[3][1] for leg in legs)
    for sign, hip, knee, ankle in legs:
        color_scale = 0.8 if sign > 0 else 1.0
        knee = (knee[0], knee[1] + drop / 2.0)
        ankle = (float(np.clip(ankle[0], -half + 0.06, half - 0.06)), ankle[1] + drop)
        body.limb([hip, knee, ankle], _LEG_T, scale_color(look.pants, color_scale))
        toe = (float(np.clip(ankle[0] + f * 0.045, -half + 0.02, half - 0.02)), ankle[1] + 0.012)
        body.limb([ankle, toe], 0.035, look.shoes)
    tw = SIDE_TORSO_W * look.build
    body.torso(((-tw, _SH_Y - 0.015), (tw, _SH_Y - 0.015), (0.085, _HIP_Y + 0.03), (-0.085, _HIP_Y + 0.03)),
               look.shirt)
    # Arms at the sides of the torso, swinging opposite to the legs.
    for sign, scale in ((-1.0, 0.8), (1.0, 1.0)):
        a = 0.35 * s * sign
        shoulder = (-f * sign * (tw - 0.02), _SH_Y + 0.015)
        elbow = (shoulder[0] + f * 0.16 * math.sin(a), shoulder[1] + 0.16 * math.cos(a))
        hand = (elbow[0] + f * 0.14 * math.sin(a + 0.3), elbow[1] + 0.14 * math.cos(a + 0.3))
        body.limb([shoulder, elbow], _ARM_T, scale_color(look.shirt, scale))
        body.limb([elbow, hand], 0.042, look.skin)
    return f * 0.01


def _draw_front_view(body: _Body, p: PersonState, s: float) -> float:
    """Legs, torso and arms of a person seen from the front or back; returns the head's x offset (0)."""
    look = p.look
    sh_w = 0.115 * look.build
    # Front or back view: two straight legs a little apart, the swing leg lifted, arms at the sides.
    for sign in (-1.0, 1.0):
        lift = 0.03 * max(0.0, s * sign)
        knee = (sign * 0.052, 0.745 - lift)
        ankle = (sign * 0.055, _ANKLE_Y - lift)
        body.limb([(sign * 0.05, _HIP_Y), knee, ankle], _LEG_T, look.pants)
        body.limb([ankle, (sign * 0.06, _ANKLE_Y + 0.012 - lift)], 0.04, look.shoes)
    body.torso(((-sh_w, _SH_Y - 0.015), (sh_w, _SH_Y - 0.015), (0.1, _HIP_Y + 0.03), (-0.1, _HIP_Y + 0.03)),
               look.shirt)
    for sign in (-1.0, 1.0):
        swing = 0.02 * s * sign
        shoulder = (sign * (sh_w - 0.015), _SH_Y + 0.01)
        elbow = (sign * (sh_w + 0.025), 0.35 + swing)
        hand = (sign * (sh_w + 0.035), 0.49 + swing)
        body.limb([shoulder, elbow], _ARM_T, look.shirt)
        body.limb([elbow, hand], 0.042, look.skin)
    return 0.0


def draw_person(img: NDArray[np.uint8], p: PersonState) -> None:
    """Draw a walking silhouette (head, torso, arms, legs) inside the person's unclipped box.

    Body proportions are fractions of the height H, measured down from the top of the head; every part keeps
    half its line thickness away from the box edges, so the drawing stays inside the box.
    """
    body = _Body(img, p)
    look = p.look
    s = math.sin(p.phase)
    head_dx = _draw_side_view(body, p, s) if p.side_view else _draw_front_view(body, p, s)
    # Neck and head (the head top touches the box top).
    body.limb([(head_dx, 0.12), (head_dx, _SH_Y)], 0.045, look.skin)
    hr = 0.062
    center = body.point(head_dx, hr)
    axes = (int(round(0.052 * body.hpx * _ONE)), int(round(hr * body.hpx * _ONE)))
    face_front = (not p.side_view) and p.facing > 0
    cv2.ellipse(img, center, axes, 0.0, 0.0, 360.0, look.skin if face_front or p.side_view else look.hair,
                -1, cv2.LINE_AA, _SHIFT)
    hair_axes = (axes[0], max(1, int(axes[1] * 0.55)))
    cv2.ellipse(img, body.point(head_dx, hr * 0.75), hair_axes, 0.0, 180.0, 360.0, look.hair, -1, cv2.LINE_AA,
                _SHIFT)


class Renderer:
    """Renders frames of a scene: one background for the sequence, per-frame sensor noise."""

    def __init__(self, scene: SynthScene) -> None:
        self.scene = scene
        # A separate stream for the pixels, so the simulation does not depend on the image size's noise draws.
        rng = np.random.default_rng([scene.config.seed, 1])
        self.background = render_background(scene.camera, scene.street, rng)
        self._noise: list[NDArray[np.int16]] = []
        sigma = scene.config.noise_sigma
        if sigma > 0.0:
            h, w = scene.config.height, scene.config.width
            self._noise = [rng.normal(0.0, sigma, size=(h, w, 1)).astype(np.int16).repeat(3, axis=2)
                           for _ in range(4)]
        self._buf = np.empty_like(self.background)

    def render(self, frame: int) -> NDArray[np.uint8]:
        """The image of a 1-based frame (a buffer reused by the next call: copy it to keep it)."""
        np.copyto(self._buf, self.background)
        for p in self.scene.frames[frame]:  # far to near
            draw_person(self._buf, p)
        if self._noise:
            # Saturating add of the signed noise field (one of a few, cycled).
            cv2.add(self._buf, self._noise[frame % len(self._noise)], dst=self._buf, dtype=cv2.CV_8U)
        return self._buf


