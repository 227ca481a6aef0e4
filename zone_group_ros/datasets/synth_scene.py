"""Synthetic street scene generator: MOT17-format sequences with exact boxes and walking-group labels.

The scene is the situation the zone method exists for (the paper's Section IV and Fig. 7): a pinhole camera at
vehicle eye height looks along a street, pedestrians walk in groups of 1 to 5 on both sidewalks and across the
road at depths from about 4 m to 40 m, so near and far people overlap in image x while their foot lines differ.

World frame: X right, Z forward (the optical axis), ground plane at height 0, camera at (0, eye_height, 0) with a
level optical axis, so the horizon is the image row ``cy`` and a ground point (X, Z) projects to
``u = cx + f X / Z``, ``v = cy + f eye_height / Z``. Each person is a vertical rectangle standing on the ground at
its foot point (its 3-D extent: height and width in metres); its box is the exact projection of that rectangle, and
the drawn silhouette (head, torso, arms, legs in a walking pose) lies inside it, touching its top and bottom edges.

Everything is drawn with OpenCV far-to-near (painter's algorithm) over a static textured background (sky,
buildings, sidewalks, road with markings and a zebra crossing). The visibility of a person is the fraction of its
unclipped box that is inside the image and not covered by the boxes of nearer people. Groups keep their id for
the whole sequence; a person walking alone is a group of one (as in the paper). All randomness comes from one
``numpy.random.Generator`` seeded by the caller, so a seed gives byte-identical output.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from zone_group_ros.errors import ConfigError
from zone_group_ros.types import Box, Frame, Pedestrian

#: Width of a person's 3-D extent as a fraction of their height (the mean MOT17 box aspect is about 0.41).
WIDTH_RATIO = 0.42
#: Group sizes 1..5 and their probabilities (alone is the most common case).
GROUP_SIZES = (1, 2, 3, 4, 5)
GROUP_SIZE_P = (0.32, 0.30, 0.18, 0.12, 0.08)
#: Gait cycle (two steps) length in metres: the gait phase advances by 2 pi every GAIT_CYCLE_M walked.
GAIT_CYCLE_M = 1.4
#: Least distance along a sidewalk lane between two groups walking on it (metres).
LANE_GAP_M = 6.0
#: Depth range (metres) of the zebra crossing, where many groups cross the road.
ZEBRA_Z = (12.0, 15.5)
#: Crossing (three-quarter view) pose: leg swing amplitude (rad), hip offset and torso half width (of H).
SIDE_LEG_SWING = 0.4
SIDE_HIP_DX = 0.03
SIDE_TORSO_W = 0.1
#: Crowd scenes: least distance (metres) between the reference points of two groups when one is placed (less
#: in a crowd too dense for it: 0.9 x the square root of the street area per group).
CROWD_GAP_M = 1.6
#: Crowd scenes: least camera height (metres).
CROWD_EYE_HEIGHT_M = 6.0
#: Crowd scenes: people kept in play per person asked for (some of them are beside or behind the view).
CROWD_IN_PLAY = 1.15
#: Standard deviation (grey levels) of the static per-pixel grain of the background texture.
BACKGROUND_GRAIN = 4.0


@dataclass(frozen=True, slots=True)
class Street:
    """Street layout across X, in metres (camera at X = 0, in the right lane of the road)."""

    road_left: float = -6.0
    road_right: float = 1.9
    left_facade: float = -10.0
    right_facade: float = 6.0
    curb: float = 0.15

    def sidewalk(self, side: int) -> tuple[float, float]:
        """(inner, outer) X limits of the right (side = +1) or left (side = -1) sidewalk, margins included."""
        if side > 0:
            return (self.road_right + 0.4, self.right_facade - 0.4)
        return (self.road_left - 0.4, self.left_facade + 0.4)


@dataclass(frozen=True, slots=True)
class Camera:
    """Level pinhole camera: focal length and principal point in pixels, eye height in metres."""

    width: int
    height: int
    focal: float
    cx: float
    cy: float
    eye_height: float

    @staticmethod
    def from_fov(width: int, height: int, hfov_deg: float, eye_height: float) -> Camera:
        """A camera with square pixels and the principal point in the image centre."""
        focal = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return Camera(width, height, focal, width / 2.0, height / 2.0, eye_height)

    def project(self, x: float, y_up: float, z: float) -> tuple[float, float]:
        """Image (u, v) of the world point (x, y_up, z); z must be positive."""
        return (self.cx + self.focal * x / z, self.cy - self.focal * (y_up - self.eye_height) / z)

    def person_box(self, x: float, z: float, height_m: float) -> Box:
        """Unclipped box of a person of height ``height_m`` standing at ground point (x, z)."""
        h = self.focal * height_m / z
        w = WIDTH_RATIO * h
        u, v = self.project(x, 0.0, z)
        return Box(u - w / 2.0, v - h, w, h)

    def half_view_x(self, z: float) -> float:
        """Half the width in metres of what the camera sees at depth z."""
        return z * self.cx / self.focal


@dataclass(frozen=True, slots=True)
class SynthConfig:
    """What to generate. ``groups`` is the number of walking groups the scene keeps in play at once.

    ``crowd`` > 0 makes a crowd scene instead (issue #21.4): about that many people (``groups`` is then
    ignored: groups of the usual sizes are kept in play until they hold about ``crowd`` people) walk
    anywhere between the facades, road included (a pedestrian street), in all three directions, with at least ``CROWD_GAP_M`` between the reference
    points of two groups when one is placed. A crowd is seen from a raised camera (at least
    ``CROWD_EYE_HEIGHT_M``, a camera on a pole or a first floor): from eye height the nearest people of a crowd
    hide almost everyone else (at 200 people only ~20 are a quarter visible), from 6 m most are seen. People
    stand between the depth where their feet enter the image and 2.5 x that depth.
    """

    frames: int = 150
    width: int = 1280
    height: int = 720
    fps: float = 10.0
    seed: int = 0
    groups: int = 9
    hfov_deg: float = 70.0
    eye_height: float = 1.5
    near_z: float = 4.0
    far_z: float = 40.0
    jpeg_quality: int = 90
    noise_sigma: float = 3.0
    name: str = 'SYNTH-01'
    crowd: int = 0

    @property
    def groups_in_play(self) -> int:
        """Groups kept in play: ``groups``, or with ``crowd`` as many as hold about that many people."""
        if self.crowd <= 0:
            return self.groups
        mean = sum(s * p for s, p in zip(GROUP_SIZES, GROUP_SIZE_P, strict=True))
        return max(1, int(round(CROWD_IN_PLAY * self.crowd / mean)))

    def __post_init__(self) -> None:
        checks = [
            (self.frames >= 1, f'frames must be >= 1, got {self.frames}'),
            (self.width >= 64 and self.height >= 64, f'size must be at least 64x64, got {self.width}x{self.height}'),
            (self.width <= 7680 and self.height <= 4320, f'size must be at most 7680x4320, got {self.width}x{self.height}'),
            (self.fps > 0.0 and math.isfinite(self.fps), f'fps must be positive, got {self.fps}'),
            (self.seed >= 0, f'seed must be >= 0, got {self.seed}'),
            (0 <= self.groups <= 60, f'groups must be in [0, 60], got {self.groups}'),
            (0 <= self.crowd <= 5000, f'crowd must be in [0, 5000] people, got {self.crowd}'),
            (20.0 <= self.hfov_deg <= 120.0, f'hfov_deg must be in [20, 120], got {self.hfov_deg}'),
            (0.5 <= self.eye_height <= 3.0, f'eye_height must be in [0.5, 3], got {self.eye_height}'),
            (1.0 <= self.near_z < self.far_z <= 200.0,
             f'need 1 <= near_z < far_z <= 200, got near_z={self.near_z} far_z={self.far_z}'),
            (1 <= self.jpeg_quality <= 100, f'jpeg_quality must be in [1, 100], got {self.jpeg_quality}'),
            (0.0 <= self.noise_sigma <= 50.0, f'noise_sigma must be in [0, 50], got {self.noise_sigma}'),
            (bool(self.name) and all(c.isalnum() or c in '-_.' for c in self.name),
             f'name must be non-empty letters, digits, - _ . only, got {self.name!r}'),
        ]
        for ok, message in checks:
            if not ok:
                raise ConfigError(message)


@dataclass(frozen=True, slots=True)
class Look:
    """How one person is drawn: colours (BGR), build and gait."""

    skin: tuple[int, int, int]
    hair: tuple[int, int, int]
    shirt: tuple[int, int, int]
    pants: tuple[int, int, int]
    shoes: tuple[int, int, int]
    phase0: float
    build: float  # shoulder-width factor around 1


@dataclass(slots=True)
class Walker:
    """One person: id, group, formation offset from the group's reference point (metres), height, look."""

    id: int
    group_id: int
    offset_x: float
    offset_z: float
    height_m: float
    look: Look


@dataclass(slots=True)
class WalkingGroup:
    """A group walking with one velocity: reference point at ``start_frame``, velocity in m/s, lane kind."""

    id: int
    kind: str  # 'toward', 'away' (along a sidewalk) or 'cross' (across the road)
    side: int  # sidewalk side (+1 right, -1 left) or crossing direction (+1 rightwards)
    start_frame: int
    x0: float
    z0: float
    vx: float
    vz: float
    members: list[Walker] = field(default_factory=list)

    def position(self, frame: int, fps: float) -> tuple[float, float]:
        """Reference point (X, Z) at a frame."""
        t = (frame - self.start_frame) / fps
        return (self.x0 + self.vx * t, self.z0 + self.vz * t)


@dataclass(frozen=True, slots=True)
class PersonState:
    """One person in one frame: ground position, height, view, gait phase, unclipped and visible boxes."""

    id: int
    group_id: int
    x: float
    z: float
    height_m: float
    side_view: bool
    facing: int  # +1 facing right (side view) / towards the camera (front view), -1 the other way
    phase: float
    look: Look
    full_box: Box
    box: Box  # clipped to the image
    visibility: float


@dataclass(slots=True)
class SynthScene:
    """A simulated scene: camera, street, the groups and, per 1-based frame, the people in view, far to near."""

    config: SynthConfig
    camera: Camera
    street: Street
    groups: list[WalkingGroup]
    frames: dict[int, list[PersonState]]

    def annotations(self) -> dict[int, Frame]:
        """Ground truth per 1-based frame (every frame present, possibly empty), people ordered by id."""
        out: dict[int, Frame] = {}
        for index, people in self.frames.items():
            peds = [
                Pedestrian(p.id, p.box, 1.0, '1', p.visibility)
                for p in sorted(people, key=lambda q: q.id)
            ]
            out[index] = Frame(index, peds, self.config.width, self.config.height)
        return out

    def group_labels(self) -> dict[int, dict[int, int]]:
        """{frame: {pedestrian id: group id}} for every person in view."""
        return {index: {p.id: p.group_id for p in sorted(people, key=lambda q: q.id)}
                for index, people in self.frames.items()}


# --------------------------------------------------------------------------------------------------- simulation

def scale_color(color: tuple[int, int, int], k: float) -> tuple[int, int, int]:
    return (int(color[0] * k), int(color[1] * k), int(color[2] * k))


def _random_look(rng: np.random.Generator) -> Look:
    skins = ((60, 90, 140), (80, 120, 175), (110, 150, 205), (140, 180, 225), (45, 65, 95))
    hairs = ((20, 20, 25), (30, 45, 70), (40, 70, 110), (140, 170, 190), (15, 15, 15))
    pants = ((110, 60, 30), (40, 40, 40), (25, 25, 30), (90, 90, 90), (110, 150, 170), (80, 50, 30))
    hue = int(rng.integers(0, 180))
    sat = int(rng.integers(60, 230))
    val = int(rng.integers(50, 240))
    shirt_bgr = cv2.cvtColor(np.array([[[hue, sat, val]]], dtype=np.uint8), cv2.COLOR_HSV2BGR)[0, 0]
    return Look(
        skin=skins[int(rng.integers(len(skins)))],
        hair=hairs[int(rng.integers(len(hairs)))],
        shirt=(int(shirt_bgr[0]), int(shirt_bgr[1]), int(shirt_bgr[2])),
        pants=pants[int(rng.integers(len(pants)))],
        shoes=scale_color((1, 1, 1), float(rng.integers(10, 60))),
        phase0=float(rng.uniform(0.0, 2.0 * math.pi)),
        build=float(rng.uniform(0.92, 1.06)),
    )


def _formation(n: int, spacing: float, row_gap: float, rng: np.random.Generator) -> list[tuple[float, float]]:
    """Offsets (across, along) of n people walking side by side: one row up to 3, two rows for 4 and 5."""
    rows = [n] if n <= 3 else [n - n // 2, n // 2]
    out: list[tuple[float, float]] = []
    for r, count in enumerate(rows):
        for i in range(count):
            across = (i - (count - 1) / 2.0) * spacing + float(rng.uniform(-0.08, 0.08))
            along = -r * row_gap + float(rng.uniform(-0.12, 0.12))
            out.append((across, along))
    return out


class _Spawner:
    """Creates walking groups on the lanes of the street without two groups sharing space."""

    def __init__(self, config: SynthConfig, camera: Camera, street: Street, rng: np.random.Generator) -> None:
        self.config = config
        self.camera = camera
        self.street = street
        self.rng = rng
        self.next_group = 1
        self.next_person = 1
        # One walking speed per sidewalk lane (so groups on a lane never overtake each other), m/s.
        self.lane_speed = {key: float(rng.uniform(1.0, 1.5)) for key in
                           (('toward', 1), ('away', 1), ('toward', -1), ('away', -1))}

    def _lane_x(self, kind: str, side: int, half_width: float) -> float:
        inner, outer = self.street.sidewalk(side)
        lo, hi = min(inner, outer), max(inner, outer)
        mid = (lo + hi) / 2.0
        # Walking towards the camera: the outer half (near the facade); away: the inner half (near the curb).
        outer_half = (mid, hi) if side > 0 else (lo, mid)
        inner_half = (lo, mid) if side > 0 else (mid, hi)
        a, b = outer_half if kind == 'toward' else inner_half
        a, b = a + half_width, b - half_width
        return float(self.rng.uniform(a, b)) if b > a else (a + b) / 2.0

    def spawn(self, frame: int, active: list[WalkingGroup], progress: float | None,
              kind: str | None = None, near: bool = False) -> WalkingGroup | None:
        """One new group at ``frame``, entering the view, or at ``progress`` (0..1) along its path; None if
        the chosen lane has no room. ``kind`` forces the lane kind, ``near`` a crossing close to the camera."""
        rng, cam, cfg = self.rng, self.camera, self.config
        if cfg.crowd > 0:
            return self._spawn_crowd(frame, active, progress)
        n = int(rng.choice(GROUP_SIZES, p=GROUP_SIZE_P))
        drawn = str(rng.choice(['toward', 'away', 'cross'], p=[0.36, 0.26, 0.38]))
        kind = drawn if kind is None else kind
        spacing = float(rng.uniform(0.6, 0.8))
        offsets = _formation(n, spacing, float(rng.uniform(0.8, 1.0)), rng)
        half_across = max(abs(a) for a, _ in offsets) + 0.3
        if kind == 'cross':
            side = 1 if rng.random() < 0.5 else -1
            speed = float(rng.uniform(1.0, 1.6))
            if near:
                z = float(rng.uniform(cfg.near_z + 0.5, cfg.near_z + 5.0))
            elif rng.random() < 0.4:
                z = float(rng.uniform(ZEBRA_Z[0] + 0.4, ZEBRA_Z[1] - 0.4))  # on the zebra crossing
            else:  # jaywalking, more often near than far
                z = cfg.near_z + 1.0 + (min(cfg.far_z, 30.0) - cfg.near_z - 1.0) * float(rng.random()) ** 1.7
            if any(g.kind == 'cross' and abs(g.z0 - z) < 2.5 + half_across for g in active):
                return None
            x_out = cam.half_view_x(z) + 1.5
            x_start = -side * x_out
            if progress is not None:
                x_start += side * progress * 2.0 * x_out
            vx, vz, x0, z0 = side * speed, 0.0, x_start, z
        else:
            side = 1 if rng.random() < 0.6 else -1
            speed = self.lane_speed[(kind, side)] + float(rng.uniform(-0.03, 0.03))
            x0 = self._lane_x(kind, side, half_across)
            z_in, z_out = (cfg.far_z + 4.0, 2.0) if kind == 'toward' else (2.0, cfg.far_z + 6.0)
            z0 = z_in if progress is None else z_in + progress * (z_out - z_in)
            vz = -speed if kind == 'toward' else speed
            vx = 0.0
            if side < 0 and kind == 'away' and progress is None:
                # The left sidewalk enters the view only further away: start where it is about to be seen.
                z0 = max(z0, abs(x0) * cam.focal / cam.cx - 1.0)
            for g in active:
                if g.kind == kind and g.side == side:
                    gz = g.position(frame, cfg.fps)[1]
                    if abs(gz - z0) < LANE_GAP_M:
                        return None
        group = WalkingGroup(self.next_group, kind, side, frame, x0, z0, vx, vz)
        self.next_group += 1
        for across, along in offsets:
            if kind == 'cross':
                # Side by side across the walking direction (X) means spread in depth, in a loose echelon so
                # that they do not hide each other completely; rows trail in X.
                ox, oz = -side * along + 0.5 * across, across
            else:
                ox, oz = across, (along if kind == 'away' else -along)
            height = float(np.clip(rng.normal(1.72, 0.08), 1.5, 1.95))
            group.members.append(Walker(self.next_person, group.id, ox, oz, height, _random_look(rng)))
            self.next_person += 1
        return group

    def _members(self, group: WalkingGroup, offsets: list[tuple[float, float]]) -> WalkingGroup:
        """Add one walker per formation offset (across, along the walking direction) to ``group``."""
        side, kind = group.side, group.kind
        for across, along in offsets:
            if kind == 'cross':
                ox, oz = -side * along + 0.5 * across, across
            else:
                ox, oz = across, (along if kind == 'away' else -along)
            height = float(np.clip(self.rng.normal(1.72, 0.08), 1.5, 1.95))
            group.members.append(Walker(self.next_person, group.id, ox, oz, height, _random_look(self.rng)))
            self.next_person += 1
        return group

    def _spawn_crowd(self, frame: int, active: list[WalkingGroup], progress: float | None) -> WalkingGroup | None:
        """A crowd group anywhere between the facades (``progress`` given) or entering the view (None);
        None when it would start within ``CROWD_GAP_M`` of another group."""
        rng, cam, cfg = self.rng, self.camera, self.config
        n = int(rng.choice(GROUP_SIZES, p=GROUP_SIZE_P))
        kind = str(rng.choice(['toward', 'away', 'cross'], p=[0.36, 0.26, 0.38]))
        offsets = _formation(n, float(rng.uniform(0.6, 0.8)), float(rng.uniform(0.8, 1.0)), rng)
        side = 1 if rng.random() < 0.5 else -1
        speed = float(rng.uniform(0.9, 1.5))
        z_lo, z_hi = crowd_depths(cfg, cam)
        lo, hi = self.street.left_facade + 0.8, self.street.right_facade - 0.8  # between the facades
        if kind == 'cross':
            z = float(rng.uniform(z_lo, z_hi))
            x_out = min(cam.half_view_x(z) + 1.5, max(-lo, hi))
            x0 = float(rng.uniform(lo, hi)) if progress is not None else -side * x_out
            z0, vx, vz = z, side * speed, 0.0
        else:
            z_in, z_out = (z_hi + 2.0, z_lo - 2.0) if kind == 'toward' else (z_lo - 2.0, z_hi + 2.0)
            z0 = z_in if progress is None else z_in + progress * (z_out - z_in)
            x0 = float(rng.uniform(lo, hi))
            vx, vz = 0.0, (-speed if kind == 'toward' else speed)
        area = (z_hi - z_lo) * (hi - lo)
        gap = min(CROWD_GAP_M, 0.9 * math.sqrt(area / cfg.groups_in_play))
        for g in active:
            gx, gz = g.position(frame, cfg.fps)
            if abs(gx - x0) < gap and abs(gz - z0) < gap:
                return None
        group = WalkingGroup(self.next_group, kind, side, frame, x0, z0, vx, vz)
        self.next_group += 1
        return self._members(group, offsets)

    def finished(self, group: WalkingGroup, frame: int) -> bool:
        """True once every member has left along its path."""
        gx, gz = group.position(frame, self.config.fps)
        if self.config.crowd > 0 and group.kind != 'cross':
            z_lo, z_hi = crowd_depths(self.config, self.camera)
            return not z_lo - 2.5 <= gz <= z_hi + 2.5
        if group.kind == 'toward':
            return gz + max(m.offset_z for m in group.members) < 2.0
        if group.kind == 'away':
            return gz + min(m.offset_z for m in group.members) > self.config.far_z + 6.0
        nearest_edge = min(gx + m.offset_x for m in group.members) if group.side > 0 else \
            max(gx + m.offset_x for m in group.members)
        z_max = max(group.z0 + m.offset_z for m in group.members)
        return group.side * nearest_edge > self.camera.half_view_x(z_max) + 1.5


def crowd_depths(config: SynthConfig, camera: Camera) -> tuple[float, float]:
    """Depths (metres) between which crowd groups walk: from where the feet enter the image to 2.5 x that."""
    z_lo = max(config.near_z, 1.05 * camera.focal * camera.eye_height / max(camera.height - camera.cy, 1.0))
    return z_lo, 2.5 * z_lo


def visible_fractions(boxes_far_to_near: Sequence[Box], width: int, height: int) -> list[float]:
    """Visibility of each box: the fraction of its area inside the image and not covered by a later box.

    Exact area of the union of rectangles by coordinate compression (numpy broadcasting over the cells).
    """
    out: list[float] = []
    # all boxes as (x1, y1, x2, y2) once: a crowd frame holds hundreds, a Python loop over the pairs is slow
    corners = np.array([[o.x, o.y, o.x2, o.y2] for o in boxes_far_to_near], dtype=np.float64).reshape(-1, 4)
    for i, b in enumerate(boxes_far_to_near):
        area = b.w * b.h
        x1, y1 = max(b.x, 0.0), max(b.y, 0.0)
        x2, y2 = min(b.x2, float(width)), min(b.y2, float(height))
        if area <= 0.0 or x2 <= x1 or y2 <= y1:
            out.append(0.0)
            continue
        later = corners[i + 1:]
        occ = np.stack([np.maximum(later[:, 0], x1), np.maximum(later[:, 1], y1), np.minimum(later[:, 2], x2),
                        np.minimum(later[:, 3], y2)], axis=1).reshape(-1, 4)
        occ = occ[(occ[:, 2] > occ[:, 0]) & (occ[:, 3] > occ[:, 1])]
        inside = (x2 - x1) * (y2 - y1)
        if len(occ) == 0:
            out.append(min(1.0, inside / area))
            continue
        xs = np.unique(np.concatenate([[x1, x2], occ[:, 0], occ[:, 2]]))
        ys = np.unique(np.concatenate([[y1, y2], occ[:, 1], occ[:, 3]]))
        mx, my = (xs[:-1] + xs[1:]) / 2.0, (ys[:-1] + ys[1:]) / 2.0
        cover_x = (occ[:, 0:1] <= mx[None, :]) & (mx[None, :] < occ[:, 2:3])
        cover_y = (occ[:, 1:2] <= my[None, :]) & (my[None, :] < occ[:, 3:4])
        covered = np.any(cover_x[:, :, None] & cover_y[:, None, :], axis=0)
        hidden = float(np.sum(np.diff(xs)[:, None] * np.diff(ys)[None, :] * covered))
        out.append(float(np.clip((inside - hidden) / area, 0.0, 1.0)))
    return out


def simulate(config: SynthConfig) -> SynthScene:
    """Run the walking simulation and project everyone: deterministic for ``config.seed``."""
    rng = np.random.default_rng(config.seed)
    eye = max(config.eye_height, CROWD_EYE_HEIGHT_M) if config.crowd > 0 else config.eye_height
    camera = Camera.from_fov(config.width, config.height, config.hfov_deg, eye)
    street = Street()
    spawner = _Spawner(config, camera, street, rng)
    groups: list[WalkingGroup] = []
    active: list[WalkingGroup] = []
    tries = 0
    # Whatever the seed, the first frame shows a group crossing near the camera and one approaching on the
    # right sidewalk at mid depth (both in front of far people): the case the zone method is for.
    openers: list[tuple[str | None, bool, float]] = [('cross', True, float(rng.uniform(0.35, 0.6))),
                                                      ('toward', False, float(rng.uniform(0.6, 0.8)))]
    target = config.groups_in_play
    if config.crowd > 0:
        openers = []
    while len(active) < target and tries < 20 * max(target, 1):
        tries += 1
        kind, near, progress = openers.pop(0) if openers else (None, False, float(rng.uniform(0.05, 0.95)))
        g = spawner.spawn(1, active, progress, kind, near)
        if g is not None:
            active.append(g)
            groups.append(g)
    frames: dict[int, list[PersonState]] = {}
    # While the scene is short of groups, a new one arrives with probability 0.25 a frame.
    for frame in range(1, config.frames + 1):
        active = [g for g in active if not spawner.finished(g, frame)]
        if frame > 1 and len(active) < config.groups and rng.random() < 0.25 and config.crowd <= 0:
            g = spawner.spawn(frame, active, None)
            if g is not None:
                active.append(g)
                groups.append(g)
        # a crowd refills faster: one try per missing group (at most 1 + target / 20 a frame)
        for _ in range(min(target - len(active), 1 + target // 20) if frame > 1 and config.crowd > 0 else 0):
            g = spawner.spawn(frame, active, None)
            if g is not None:
                active.append(g)
                groups.append(g)
        frames[frame] = _project_frame(frame, active, camera, config)
    return SynthScene(config, camera, street, groups, frames)


def _project_frame(frame: int, active: list[WalkingGroup], camera: Camera, config: SynthConfig) -> list[PersonState]:
    states: list[tuple[float, Walker, WalkingGroup, float, float]] = []
    for g in active:
        gx, gz = g.position(frame, config.fps)
        for m in g.members:
            x, z = gx + m.offset_x, gz + m.offset_z
            if z < 1.5:
                continue
            states.append((z, m, g, x, z))
    states.sort(key=lambda s: (-s[0], s[1].id))  # far to near
    boxes = [camera.person_box(x, z, m.height_m) for _, m, _, x, z in states]
    vis = visible_fractions(boxes, config.width, config.height)
    out: list[PersonState] = []
    t = (frame - 1) / config.fps
    for (_, m, g, x, z), full, v in zip(states, boxes, vis):
        x1, y1 = max(full.x, 0.0), max(full.y, 0.0)
        x2, y2 = min(full.x2, float(config.width)), min(full.y2, float(config.height))
        if x2 - x1 < 1.0 or y2 - y1 < 1.0:
            continue  # not in view
        speed = math.hypot(g.vx, g.vz)
        side_view = g.kind == 'cross'
        facing = g.side if side_view else (1 if g.kind == 'toward' else -1)
        phase = m.look.phase0 + 2.0 * math.pi * speed * t / GAIT_CYCLE_M
        # The written gt box: clipped to the image, to 0.01 px (what gt.txt holds, so it reads back equal).
        box = Box(round(x1, 2), round(y1, 2), round(x2 - x1, 2), round(y2 - y1, 2))
        out.append(PersonState(m.id, g.id, x, z, m.height_m, side_view, facing, phase, m.look, full, box,
                               round(v, 4)))
    return out


