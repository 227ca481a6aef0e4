"""ETH/UCY scenes with human group labels, converted to MOT-format boxes and a ``frame,id,group`` CSV.

ROS-free. The OpenTraj copies of ETH (``seq_eth``) and UCY (``zara01``, ``students03``) under
``shared/data/eth-ucy-groups`` give, per scene, ground-plane positions in metres (``obsmat.txt``), the walking
groups that people marked by hand (``groups.txt``), a homography (``H.txt``) and one real frame
(``reference.png``). They have **no boxes**; this module projects the positions into the image and synthesises
an upright pedestrian box at each foot point, so the same zone-based evaluation (paper, Section V) runs on real
human group labels.

Conventions (checked against the data, see ``PROVENANCE.md`` of the data folder):

* ``obsmat.txt`` rows are ``frame id pos_x pos_z pos_y v_x v_z v_y``; the ground plane is (pos_x, pos_y).
* For ``seq_eth`` and ``zara01`` ``H.txt`` maps image to world with the image point written as (row, col):
  ``world ~ H @ [row, col, 1]``. World to pixel (col, row) is therefore ``swap @ inv(H)``.
* For ``students03`` that recipe lands outside the image (its ``H.txt`` follows another, undocumented
  convention). The scene ships the original UCY spline annotation ``annotation.vsp`` in pixels (origin at the
  image centre, y up). :func:`fit_homography_from_splines` matches obsmat tracks to splines and fits the
  world-to-pixel homography by least squares (RANSAC), which reproduces the splines to about 2.5 px (median).
  The same fit on ``zara01`` reproduces its ``H.txt`` exactly, which is how the spline convention was checked.

Box synthesis: the homography only describes the ground plane, and the UCY ones are affine (no perspective
row), so a camera cannot be recovered to project a head point at 1.75 m. Instead the *local metric scale* of the
homography at the foot point is used: ``s_h``, pixels per metre along the image row through the foot point
(an image row is parallel to the ground for a camera without roll, so it is not foreshortened). The box is
``width_m * s_h`` wide and ``height_m * s_h * upright_factor`` tall with its bottom centre on the foot point.
These cameras look down obliquely, which shortens an upright person in the image, so the height is multiplied
by :data:`UPRIGHT_FACTOR` (0.75). That value was read off the reference frames (people in zara01 measure 58-65 px
where ``1.75 m * s_h`` gives 81 px; students03 about 0.75 too; seq_eth, seen almost from above, about 0.7):
an approximation, like the box itself.
"""

from __future__ import annotations

import configparser
import io
import re
import shutil
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from zone_group_ros.datasets.text import read_text, text_lines
from zone_group_ros.errors import DatasetError
from zone_group_ros.types import Box, Frame, Pedestrian

#: Assumed pedestrian size on the ground plane, metres.
PERSON_HEIGHT_M = 1.75
PERSON_WIDTH_M = 0.5
#: Image height of an upright person relative to ``PERSON_HEIGHT_M * s_h`` in these oblique views (see above).
UPRIGHT_FACTOR = 0.75
#: Annotation rate of every OpenTraj ETH/UCY scene (ETH: every 6th frame, UCY: every 10th of 25 fps), Hz.
ANNOTATION_RATE_HZ = 2.5
#: Fraction of projected positions that must land inside the reference frame for ``H.txt`` to be trusted.
MIN_INSIDE_FRACTION = 0.98


@dataclass(frozen=True)
class Obsmat:
    """The rows of an ``obsmat.txt``: source frame numbers, person ids and ground-plane positions (metres)."""

    frames: NDArray[np.int64]
    ids: NDArray[np.int64]
    xy: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.frames.size)


@dataclass(frozen=True)
class SceneConversion:
    """The result of :func:`convert_scene`.

    Attributes
    ----------
    name:
        Scene name (the folder name, e.g. ``seq_eth``).
    frames:
        MOT frame number (1-based) -> Frame with synthetic boxes.
    labels:
        MOT frame number -> {person id: group id}; people in no listed group are singletons.
    world_to_image:
        3x3 homography from ground-plane metres (pos_x, pos_y) to pixels (col, row).
    homography_source:
        ``'H.txt'`` or ``'annotation.vsp fit'``.
    width, height:
        Reference frame size in pixels.
    first_source_frame, source_step:
        First annotated source frame and the annotation step (see :func:`mot_frame_numbers`).
    source_frames:
        MOT frame number -> source frame number.
    dropped_outside:
        Positions whose foot point fell outside the image and were left out.
    inside_fraction:
        Fraction of all positions whose foot point is inside the image.
    """

    name: str
    frames: dict[int, Frame]
    labels: dict[int, dict[int, int]]
    world_to_image: NDArray[np.float64]
    homography_source: str
    width: int
    height: int
    first_source_frame: int
    source_step: int
    source_frames: dict[int, int]
    dropped_outside: int
    inside_fraction: float


# --- readers ----------------------------------------------------------------------------------------------------

def read_obsmat(path: Path) -> Obsmat:
    """Read an ETH/UCY ``obsmat.txt`` (``frame id pos_x pos_z pos_y v_x v_z v_y``).

    Raises
    ------
    DatasetError
        If the file is missing, empty, or a line does not have 8 numbers.
    """
    path = Path(path)
    rows: list[list[float]] = []
    for line_no, line in text_lines(path):
        cols = line.split()
        if not cols:
            continue
        if len(cols) != 8:
            raise DatasetError(f'{path}:{line_no}: expected 8 columns (frame id pos_x pos_z pos_y v_x v_z v_y), '
                               f'got {len(cols)}')
        try:
            rows.append([float(c) for c in cols])
        except ValueError:
            raise DatasetError(f'{path}:{line_no}: a column is not a number') from None
    if not rows:
        raise DatasetError(f'{path}: no rows')
    arr = np.asarray(rows, dtype=np.float64)
    if not np.isfinite(arr).all():
        raise DatasetError(f'{path}: has non-finite values')
    return Obsmat(frames=np.rint(arr[:, 0]).astype(np.int64), ids=np.rint(arr[:, 1]).astype(np.int64),
                  xy=arr[:, [2, 4]].copy())


def read_groups(path: Path) -> list[tuple[int, ...]]:
    """Read a ``groups.txt``: one group per line, whitespace-separated person ids.

    A first line holding a single number equal to the number of group lines that follow is a count line
    (``students03`` has one) and is skipped. Groups that share a person are merged (``seq_eth`` and
    ``students03`` list a few people in two lines): the result is the connected components, each sorted,
    in order of first appearance.

    Raises
    ------
    DatasetError
        If the file is missing or an id is not an integer.
    """
    path = Path(path)
    lines: list[tuple[int, list[int]]] = []
    for line_no, line in text_lines(path):
        cols = line.split()
        if not cols:
            continue
        try:
            lines.append((line_no, [int(c) for c in cols]))
        except ValueError:
            raise DatasetError(f'{path}:{line_no}: person ids must be integers, got {line.strip()!r}') from None
    if lines and len(lines[0][1]) == 1 and lines[0][1][0] == len(lines) - 1:
        lines = lines[1:]
    parent: dict[int, int] = {}

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    order: list[int] = []
    for _, ids in lines:
        for i in ids:
            if i not in parent:
                parent[i] = i
                order.append(i)
        for i in ids[1:]:
            ra, rb = find(ids[0]), find(i)
            if ra != rb:
                parent[rb] = ra
    comps: dict[int, list[int]] = {}
    for i in order:
        comps.setdefault(find(i), []).append(i)
    return [tuple(sorted(c)) for c in comps.values()]


def read_vsp(path: Path) -> list[NDArray[np.float64]]:
    """Read a UCY ``annotation.vsp``: a spline count, then per spline a point count and ``x y frame gaze`` lines.

    Comments start with `` - `` and run to the end of the line. Returns one (N, 3) array of x, y, frame per
    spline, x right and y up in pixels from the image centre.

    Raises
    ------
    DatasetError
        If the file is missing or truncated, or a value is not a number.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f'{path}: file not found')
    items: list[tuple[int, list[str]]] = []
    for line_no, line in enumerate(path.read_text(encoding='utf-8', errors='replace').splitlines(), start=1):
        text = re.split(r'\s-\s', line, maxsplit=1)[0].strip()
        if text:
            items.append((line_no, text.split()))
    pos = 0

    def take() -> tuple[int, list[str]]:
        nonlocal pos
        if pos >= len(items):
            raise DatasetError(f'{path}: truncated (ended inside a spline)')
        pos += 1
        return items[pos - 1]

    def count() -> int:
        line_no, cols = take()
        try:
            n = int(cols[0])
        except ValueError:
            raise DatasetError(f'{path}:{line_no}: expected a count, got {" ".join(cols)!r}') from None
        if n < 0:
            raise DatasetError(f'{path}:{line_no}: count {n} is negative')
        if n > len(items) - pos:  # cannot be right, and must not be allocated (np.empty of a huge count)
            raise DatasetError(f'{path}: truncated (ended inside a spline): line {line_no} counts {n}, '
                               f'{len(items) - pos} lines are left')
        return n

    splines: list[NDArray[np.float64]] = []
    for _ in range(count()):
        n = count()
        pts = np.empty((n, 3), dtype=np.float64)
        for j in range(n):
            line_no, cols = take()
            try:
                pts[j] = [float(c) for c in cols[:3]]
            except ValueError:
                raise DatasetError(f'{path}:{line_no}: expected x y frame gaze, got {" ".join(cols)!r}') from None
            if not np.isfinite(pts[j]).all():
                raise DatasetError(f'{path}:{line_no}: x y frame must be finite, got {" ".join(cols[:3])!r}')
        splines.append(pts)
    return splines


def read_homography(path: Path) -> NDArray[np.float64]:
    """Read a 3x3 ``H.txt``.

    Raises
    ------
    DatasetError
        If the file is missing, not 3x3 numbers, or singular.
    """
    path = Path(path)
    text = read_text(path)
    if not text.strip():
        raise DatasetError(f'{path}: empty, expected a 3x3 matrix')
    try:
        h = np.loadtxt(io.StringIO(text), dtype=np.float64)
    except ValueError as exc:
        reason = ' '.join(str(exc).split())
        raise DatasetError(f'{path}: not a matrix of numbers: {reason}') from None
    if h.shape != (3, 3):
        raise DatasetError(f'{path}: expected a 3x3 matrix, got shape {h.shape}')
    if abs(np.linalg.det(h)) < 1e-15:
        raise DatasetError(f'{path}: homography is singular')
    return h


# --- projection -------------------------------------------------------------------------------------------------

def world_to_image_from_h(h_image_rowcol_to_world: NDArray[np.float64]) -> NDArray[np.float64]:
    """World-to-pixel (col, row) homography from an ETH/UCY ``H.txt`` that maps (row, col, 1) to world."""
    swap = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    m = swap @ np.linalg.inv(h_image_rowcol_to_world)
    return m / m[2, 2]


def project(world_to_image: NDArray[np.float64], xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """Project (N, 2) ground-plane points to (N, 2) pixels (col, row)."""
    pts = np.c_[np.asarray(xy, dtype=np.float64).reshape(-1, 2), np.ones(len(xy))]
    q = pts @ world_to_image.T
    return q[:, :2] / q[:, 2:3]


def _interp_splines(spline: NDArray[np.float64], frames: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.c_[np.interp(frames, spline[:, 2], spline[:, 0]), np.interp(frames, spline[:, 2], spline[:, 1])]


def fit_homography_from_splines(obsmat: Obsmat, splines: Sequence[NDArray[np.float64]], width: int, height: int,
                                match_px: float = 10.0, frame_offset: int = 1) -> tuple[NDArray[np.float64], int]:
    """Fit the world-to-pixel homography of a UCY scene from its ``annotation.vsp`` splines.

    The obsmat ids of the first tracks follow the spline order, but not all of them (students03 has 428 ids for
    434 splines), so the fit is iterative: seed with ids 1..8 against splines 0..7, fit, then assign every
    obsmat track to the spline that it overlaps for at least 80 % of its frames with the smallest mean
    distance under the current fit (kept if under ``match_px``), and refit on all matches (OpenCV
    ``findHomography`` with RANSAC). Obsmat frame ``f`` is spline frame ``f - frame_offset``.

    Returns
    -------
    (homography, matched):
        World (pos_x, pos_y) to pixel (col, row) with the origin top-left, and the number of tracks matched.

    Raises
    ------
    DatasetError
        If fewer than 8 tracks can be matched.
    """
    import cv2

    to_pixel = np.array([[1.0, 0.0, width / 2.0], [0.0, -1.0, height / 2.0], [0.0, 0.0, 1.0]])
    spans = np.array([[s[0, 2], s[-1, 2]] for s in splines])
    tracks: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
    for pid in np.unique(obsmat.ids):
        sel = obsmat.ids == pid
        tracks[int(pid)] = (obsmat.frames[sel].astype(np.float64) - frame_offset, obsmat.xy[sel])
    assign = {pid: pid - 1 for pid in range(1, 9) if pid in tracks and pid - 1 < len(splines)}
    h = np.eye(3)
    for _ in range(3):
        src: list[NDArray[np.float64]] = []
        dst: list[NDArray[np.float64]] = []
        for pid, k in assign.items():
            f, xy = tracks[pid]
            m = (f >= spans[k, 0]) & (f <= spans[k, 1])
            src.append(xy[m])
            dst.append(_interp_splines(splines[k], f[m]))
        if len(assign) < 8 or sum(len(s) for s in src) < 8:
            raise DatasetError(f'only {len(assign)} obsmat tracks match an annotation.vsp spline; cannot fit')
        h_fit, _ = cv2.findHomography(np.vstack(src), np.vstack(dst), cv2.RANSAC, match_px)
        if h_fit is None:
            raise DatasetError('homography fit to annotation.vsp failed')
        h = h_fit.astype(np.float64, copy=False)  # findHomography's result is float64 (astype copies nothing)
        assign = {}
        for pid, (f, xy) in tracks.items():
            q = project(h, xy)
            best = (np.inf, -1)
            for k in np.nonzero((spans[:, 0] <= f[-1]) & (spans[:, 1] >= f[0]))[0].tolist():
                m = (f >= spans[k, 0]) & (f <= spans[k, 1])
                if m.sum() < 0.8 * len(f):
                    continue
                err = float(np.hypot(*(_interp_splines(splines[k], f[m]) - q[m]).T).mean())
                if err < best[0]:
                    best = (err, int(k))
            if best[0] < match_px:
                assign[pid] = best[1]
    m = to_pixel @ h
    return m / m[2, 2], len(assign)


def local_row_scale(world_to_image: NDArray[np.float64], xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pixels per metre along the image row through each projected ground point (N,).

    With ``J`` the 2x2 Jacobian of the world-to-image map at the point, the ground direction that images
    onto the row is ``J^-1 e_x``; one pixel along the row is ``|J^-1 e_x|`` metres.
    """
    m = world_to_image
    pts = np.c_[np.asarray(xy, dtype=np.float64).reshape(-1, 2), np.ones(len(xy))]
    q = pts @ m.T
    w = q[:, 2]
    u = q[:, 0] / w
    v = q[:, 1] / w
    # d(u, v)/d(x, y) of the projective map
    j = np.empty((len(pts), 2, 2))
    j[:, 0, 0] = (m[0, 0] - u * m[2, 0]) / w
    j[:, 0, 1] = (m[0, 1] - u * m[2, 1]) / w
    j[:, 1, 0] = (m[1, 0] - v * m[2, 0]) / w
    j[:, 1, 1] = (m[1, 1] - v * m[2, 1]) / w
    metres_per_px = np.linalg.solve(j, np.broadcast_to(np.array([1.0, 0.0]), (len(pts), 2))[..., None])[..., 0]
    return 1.0 / np.linalg.norm(metres_per_px, axis=1)


def synthesise_boxes(world_to_image: NDArray[np.float64], xy: NDArray[np.float64],
                     height_m: float = PERSON_HEIGHT_M, width_m: float = PERSON_WIDTH_M,
                     upright_factor: float = UPRIGHT_FACTOR) -> NDArray[np.float64]:
    """Upright pedestrian boxes (N, 4) x, y, w, h whose bottom centre is each projected foot point.

    Size from :func:`local_row_scale`: ``w = width_m * s``, ``h = height_m * s * upright_factor``.
    """
    foot = project(world_to_image, xy)
    s = local_row_scale(world_to_image, xy)
    w = width_m * s
    h = height_m * s * upright_factor
    return np.c_[foot[:, 0] - w / 2.0, foot[:, 1] - h, w, h]


# --- conversion -------------------------------------------------------------------------------------------------

def _image_size(path: Path) -> tuple[int, int]:
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise DatasetError(f'{path}: not a readable image')
    return int(img.shape[1]), int(img.shape[0])


def _inside(px: NDArray[np.float64], width: int, height: int) -> NDArray[np.bool_]:
    return (px[:, 0] >= 0) & (px[:, 0] < width) & (px[:, 1] >= 0) & (px[:, 1] < height)


def scene_homography(scene_dir: Path, obsmat: Obsmat, width: int, height: int,
                     source: str = 'auto') -> tuple[NDArray[np.float64], str]:
    """Choose the world-to-pixel homography of a scene.

    Parameters
    ----------
    source:
        ``'h'``: ``H.txt`` in the (row, col) image-to-world convention; ``'vsp'``: fitted to
        ``annotation.vsp``; ``'auto'``: ``H.txt`` if at least :data:`MIN_INSIDE_FRACTION` of the positions
        land inside the image, else the spline fit.

    Raises
    ------
    DatasetError
        If the source is unknown, a needed file is missing, or ``auto`` finds neither usable.
    """
    scene_dir = Path(scene_dir)
    if source not in ('auto', 'h', 'vsp'):
        raise DatasetError(f"homography source must be 'auto', 'h' or 'vsp', got {source!r}")
    if source in ('auto', 'h'):
        m = world_to_image_from_h(read_homography(scene_dir / 'H.txt'))
        frac = float(_inside(project(m, obsmat.xy), width, height).mean())
        if source == 'h' or frac >= MIN_INSIDE_FRACTION:
            return m, 'H.txt'
        if not (scene_dir / 'annotation.vsp').is_file():
            raise DatasetError(f'{scene_dir}: only {frac:.0%} of positions project inside the image with H.txt '
                               f'and there is no annotation.vsp to fit a homography from')
    m, _ = fit_homography_from_splines(obsmat, read_vsp(scene_dir / 'annotation.vsp'), width, height)
    return m, 'annotation.vsp fit'


def frame_step(frames: NDArray[np.int64]) -> int:
    """Annotation step of a scene: the most common gap between consecutive annotated source frames."""
    uniq = np.unique(frames)
    if uniq.size < 2:
        return 1
    return int(Counter(np.diff(uniq).tolist()).most_common(1)[0][0])


def mot_frame_numbers(frames: NDArray[np.int64], step: int) -> dict[int, int]:
    """Number annotated source frames 1, 2, ... keeping time gaps: each gap of ``g`` source frames advances the
    MOT frame by ``max(1, round(g / step))`` (ETH has a few gaps that are not multiples of its step of 6)."""
    uniq = np.unique(frames).tolist()
    out: dict[int, int] = {}
    n = 0
    prev = None
    for f in uniq:
        n = 1 if prev is None else n + max(1, int(round((f - prev) / step)))
        out[int(f)] = n
        prev = f
    return out


def convert_scene(scene_dir: Path, homography: str = 'auto', height_m: float = PERSON_HEIGHT_M,
                  width_m: float = PERSON_WIDTH_M, upright_factor: float = UPRIGHT_FACTOR,
                  keep_outside: bool = False) -> SceneConversion:
    """Convert one ETH/UCY scene folder (``obsmat.txt``, ``groups.txt``, ``H.txt``, ``reference.png``).

    MOT frame numbers come from :func:`mot_frame_numbers` with ``step`` from :func:`frame_step`, so time gaps
    in the annotation stay gaps. Group ids: the i-th merged group of ``groups.txt`` is ``i``
    (1-based); every other person is a singleton with its own id above those. People whose foot point falls
    outside the reference frame are left out unless ``keep_outside``.

    Raises
    ------
    DatasetError
        If a file is missing or malformed, or the projected boxes are degenerate.
    """
    scene_dir = Path(scene_dir)
    if not scene_dir.is_dir():
        raise DatasetError(f'{scene_dir}: scene folder not found')
    ref = scene_dir / 'reference.png'
    if not ref.is_file():
        raise DatasetError(f'{ref}: file not found')
    width, height = _image_size(ref)
    obs = read_obsmat(scene_dir / 'obsmat.txt')
    groups = read_groups(scene_dir / 'groups.txt')
    m, source = scene_homography(scene_dir, obs, width, height, homography)
    boxes = synthesise_boxes(m, obs.xy, height_m, width_m, upright_factor)
    foot = np.c_[boxes[:, 0] + boxes[:, 2] / 2.0, boxes[:, 1] + boxes[:, 3]]
    inside = _inside(foot, width, height)
    if not np.isfinite(boxes).all() or (boxes[:, 2:] <= 0).any():
        raise DatasetError(f'{scene_dir}: projected boxes are degenerate (homography or scale wrong)')

    first = int(obs.frames.min())
    step = frame_step(obs.frames)
    mot_of_src = mot_frame_numbers(obs.frames, step)

    group_of: dict[int, int] = {}
    for gi, members in enumerate(groups, start=1):
        for pid in members:
            group_of[pid] = gi
    next_gid = len(groups) + 1
    for pid in sorted(set(obs.ids.tolist()) - set(group_of)):
        group_of[pid] = next_gid
        next_gid += 1

    frames: dict[int, Frame] = {}
    labels: dict[int, dict[int, int]] = {}
    dropped = 0
    for k in np.lexsort((obs.ids, obs.frames)):
        if not inside[k] and not keep_outside:
            dropped += 1
            continue
        n = mot_of_src[int(obs.frames[k])]
        pid = int(obs.ids[k])
        x, y, w, h = (float(v) for v in boxes[k])
        frame = frames.setdefault(n, Frame(index=n, image_width=width, image_height=height))
        frame.pedestrians.append(Pedestrian(id=pid, box=Box(x, y, w, h), score=1.0, class_name='1',
                                            visibility=1.0))
        labels.setdefault(n, {})[pid] = group_of[pid]
    return SceneConversion(name=scene_dir.name, frames=frames, labels=labels, world_to_image=m,
                           homography_source=source, width=width, height=height, first_source_frame=first,
                           source_step=step, source_frames={n: f for f, n in mot_of_src.items()},
                           dropped_outside=dropped, inside_fraction=float(inside.mean()))


def find_scenes(root: Path, out: Path) -> list[tuple[Path, Path]]:
    """(scene folder, output folder): ``root`` itself when it holds ``obsmat.txt``, else every scene below it
    (output ``out/<scene name>``). DatasetError when there is none."""
    if (root / 'obsmat.txt').is_file():
        return [(root, out)]
    found = sorted(p.parent for p in root.glob('**/obsmat.txt'))
    if not found:
        raise DatasetError(f'{root}: no obsmat.txt in it or below it')
    return [(p, out / p.name) for p in found]


def write_mot_sequence(conv: SceneConversion, out_dir: Path, reference: Path | None = None,
                       frame_rate: float = ANNOTATION_RATE_HZ) -> None:
    """Write ``out_dir/gt/gt.txt``, ``seqinfo.ini``, ``groups.csv`` (``frame,id,group``), ``homography.txt``
    and ``frames.csv`` (``frame,source_frame``: MOT frame number -> frame of the original video).

    ``reference`` (the scene's one real frame) is copied to ``out_dir/reference.png`` and, so that MOT
    sequence readers (which need at least one image) open the folder, to ``img1/000001.png``. That is the only
    image: the videos are not part of the data, and the reference frame is not frame 1 of the video
    (``seqinfo.ini`` says so in ``imgNote``); use it as a background, never as input to a detector. ``seqinfo.ini`` records the source frame mapping
    (``sourceFirstFrame``, ``sourceFrameStep``) and where the homography came from.
    """
    from zone_group_ros.datasets.groups_csv import write_group_labels
    from zone_group_ros.datasets.mot import write_mot_boxes

    out_dir = Path(out_dir)
    (out_dir / 'gt').mkdir(parents=True, exist_ok=True)
    write_mot_boxes(out_dir / 'gt' / 'gt.txt', conv.frames)
    write_group_labels(out_dir / 'groups.csv', conv.labels)
    np.savetxt(out_dir / 'homography.txt', conv.world_to_image,
               header='world (pos_x, pos_y, 1) in metres -> pixel (col, row, w)')
    with (out_dir / 'frames.csv').open('w', encoding='utf-8') as fh:
        fh.write('frame,source_frame\n')
        fh.writelines(f'{n},{f}\n' for n, f in sorted(conv.source_frames.items()))
    length = max(conv.frames, default=0)
    ini = configparser.ConfigParser()
    ini.optionxform = str  # type: ignore[assignment,method-assign]  # keep MOT's camelCase keys
    ini['Sequence'] = {
        'name': conv.name, 'imDir': 'img1', 'frameRate': f'{frame_rate:g}', 'seqLength': str(length),
        'imWidth': str(conv.width), 'imHeight': str(conv.height), 'imExt': '.png',
        'sourceFirstFrame': str(conv.first_source_frame), 'sourceFrameStep': str(conv.source_step),
        'homography': conv.homography_source,
        'imgNote': 'img1 holds only the scene reference frame as 000001.png, not video frames',
    }
    with (out_dir / 'seqinfo.ini').open('w', encoding='utf-8') as fh:
        ini.write(fh)
    if reference is not None:
        shutil.copyfile(reference, out_dir / 'reference.png')
        (out_dir / 'img1').mkdir(exist_ok=True)
        shutil.copyfile(reference, out_dir / 'img1' / '000001.png')


def group_sizes(labels: Mapping[int, Mapping[int, int]]) -> Counter[int]:
    """Count groups by size over all frames (a group seen in 10 frames counts 10 times)."""
    sizes: Counter[int] = Counter()
    for frame_labels in labels.values():
        sizes.update(Counter(Counter(frame_labels.values()).values()))
    return sizes
