"""Readers and writers for the datasets the package replays: MOTChallenge, KITTI tracking and group labels.

ROS-free. Readers return the shared core types (:class:`~zone_group_ros.types.Frame` keyed by the
dataset's own frame number) and do **no filtering**: choosing classes, visibility or the 'consider' flag is
the grouping core's job. Malformed input raises :class:`~zone_group_ros.errors.DatasetError` naming the file
and the line number.

Formats
-------
MOTChallenge (MOT15/16/17/20), one row per box, comma separated::

    frame, id, x, y, w, h, conf, class, visibility      # MOT16/17 gt.txt (9 columns)
    frame, id, x, y, w, h, conf, wx, wy, wz             # MOT15 gt/det and MOT16/17 det.txt (10 columns)
    frame, id, x, y, w, h, conf                         # short det files (7 columns)

Frames are 1-based and boxes are (left, top, width, height) in pixels. In gt.txt ``conf`` is the 'consider'
flag (0/1). Columns 8-10 of a 10-column row are world coordinates, not class/visibility, so class and
visibility are -1 there.

KITTI tracking ``label_02/<seq>.txt``, space separated, 17 columns::

    frame track_id type truncated occluded alpha x1 y1 x2 y2 h w l X Y Z rotation_y

Frames are 0-based. KITTI tracking names sitting people ``Person`` (the object benchmark says
``Person_sitting``); :data:`KITTI_PEDESTRIAN_TYPES` and :data:`KITTI_SITTING_TYPES` name them for the filter.
"""

from __future__ import annotations

import configparser
import csv
import io
import math
import re
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from zone_group_ros.errors import DatasetError
from zone_group_ros.grouping.filtering import box_problem
from zone_group_ros.types import Box, Frame, Pedestrian

#: MOTChallenge class ids (MOT16/17 gt): 1 pedestrian ... 12 occluder full; -1 when the file has no class.
MOT_CLASSES: dict[int, str] = {
    1: 'pedestrian', 2: 'person_on_vehicle', 3: 'car', 4: 'bicycle', 5: 'motorbike', 6: 'non_motorized_vehicle',
    7: 'static_person', 8: 'distractor', 9: 'occluder', 10: 'occluder_on_ground', 11: 'occluder_full',
    12: 'reflection', 13: 'crowd',
}
#: KITTI tracking object types (``Person`` is the tracking benchmark's name for a sitting person).
KITTI_TYPES: frozenset[str] = frozenset({
    'Car', 'Van', 'Truck', 'Pedestrian', 'Person_sitting', 'Person', 'Cyclist', 'Tram', 'Misc', 'DontCare',
})
KITTI_PEDESTRIAN_TYPES: frozenset[str] = frozenset({'Pedestrian'})
KITTI_SITTING_TYPES: frozenset[str] = frozenset({'Person', 'Person_sitting'})


def read_text(path: Path) -> str:
    """A dataset text file as UTF-8 (a leading byte-order mark is dropped), with its lines split as ``\\n``.

    Raises
    ------
    DatasetError
        ``<path>: file not found`` / ``cannot read``, or ``<path>:<line>: not UTF-8 text (byte 0xff in column
        7)`` naming the first byte that is not UTF-8, instead of a UnicodeDecodeError traceback.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f'{path}: file not found')
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DatasetError(f'{path}: cannot read: {exc.strerror or exc}') from None
    try:
        return raw.decode('utf-8-sig')
    except UnicodeDecodeError as exc:
        line = raw.count(b'\n', 0, exc.start) + 1
        column = exc.start - (raw.rfind(b'\n', 0, exc.start) + 1) + 1
        raise DatasetError(f'{path}:{line}: not UTF-8 text (byte 0x{raw[exc.start]:02x} in column {column})') from None


def text_lines(path: Path) -> Iterator[tuple[int, str]]:
    """(line number, line) of a UTF-8 text file (see :func:`read_text`). Lines end at ``\\n`` only, as editors
    and ``grep -n`` count them (``str.splitlines`` would also split at form feeds and other separators)."""
    for line_no, line in enumerate(read_text(path).split('\n'), start=1):
        yield line_no, line.rstrip('\r')


def kitti_pedestrian_types(include_sitting: bool = False) -> frozenset[str]:
    """The KITTI types that count as pedestrians: ``Pedestrian``, plus sitting people when asked for."""
    return KITTI_PEDESTRIAN_TYPES | KITTI_SITTING_TYPES if include_sitting else KITTI_PEDESTRIAN_TYPES


#: KITTI tracking frame rate (Hz).
KITTI_FRAME_RATE = 10.0


@dataclass(frozen=True)
class SeqInfo:
    """The ``[Sequence]`` section of a MOTChallenge ``seqinfo.ini``."""

    name: str
    frame_rate: float
    width: int
    height: int
    length: int
    im_dir: str = 'img1'
    im_ext: str = '.jpg'


@dataclass(frozen=True)
class ImageSequence:
    """The images of one dataset sequence, as found on disk.

    Attributes
    ----------
    name:
        Sequence name (MOT ``name``, or the KITTI image folder's name).
    frame_rate:
        Frames per second.
    width, height:
        Image size in pixels (from seqinfo.ini, or from the first image for KITTI).
    first_frame:
        Number of the first frame (MOT 1, KITTI 0).
    length:
        Number of frames the sequence should have (MOT ``seqLength``; KITTI: last labelled or imaged frame + 1).
    images:
        Frame number -> image path, only for images that exist.
    missing_frames:
        Frame numbers in ``first_frame .. first_frame + length - 1`` without an image, ascending.
    boxes:
        Ground truth: frame number -> Frame (empty frames are not listed).
    calib_path:
        KITTI calibration file, if given.
    """

    name: str
    frame_rate: float
    width: int
    height: int
    first_frame: int
    length: int
    images: dict[int, Path]
    missing_frames: tuple[int, ...]
    boxes: dict[int, Frame] = field(default_factory=dict)
    calib_path: Path | None = None

    @property
    def frame_numbers(self) -> list[int]:
        """Every frame number of the sequence, ascending, whether or not its image exists."""
        return list(range(self.first_frame, self.first_frame + self.length))

    def stamp(self, frame: int) -> float:
        """Header stamp of a frame in seconds: ``(frame - first_frame) / frame_rate`` (epoch: the first frame)."""
        return (frame - self.first_frame) / self.frame_rate


def frame_ranges(frames: Iterable[int]) -> str:
    """Describe frame numbers compactly, e.g. ``'5-600'`` or ``'3, 7-9'`` (for missing-frame reports)."""
    nums = sorted(set(frames))
    parts: list[str] = []
    i = 0
    while i < len(nums):
        j = i
        while j + 1 < len(nums) and nums[j + 1] == nums[j] + 1:
            j += 1
        parts.append(str(nums[i]) if i == j else f'{nums[i]}-{nums[j]}')
        i = j + 1
    return ', '.join(parts)


# --- MOTChallenge -----------------------------------------------------------------------------------------------

def read_seqinfo(path: Path) -> SeqInfo:
    """Read a MOTChallenge ``seqinfo.ini``.

    Parameters
    ----------
    path:
        The ``seqinfo.ini`` file, or the sequence folder that holds it.

    Raises
    ------
    DatasetError
        If the file is missing, has no ``[Sequence]`` section, or a required key is missing or not a number.
    """
    path = Path(path)
    if path.is_dir():
        path = path / 'seqinfo.ini'
    if not path.is_file():
        raise DatasetError(f'{path}: seqinfo.ini not found')
    # No interpolation: a '%' in a value (a name, a path) is text, not a configparser error at first access.
    parser = configparser.ConfigParser(interpolation=None)
    try:
        parser.read_string(read_text(path), source=str(path))
    except configparser.Error as exc:
        reason = ' '.join(str(exc).split())
        raise DatasetError(f'{path}: not a valid ini file: {reason}') from None
    if not parser.has_section('Sequence'):
        raise DatasetError(f'{path}: no [Sequence] section')
    sec = parser['Sequence']

    def number(key: str, kind: type) -> float | int:
        if key not in sec:
            raise DatasetError(f'{path}: [Sequence] has no {key}')
        try:
            number = float(sec[key])
            value = int(number) if kind is int else number
        except (ValueError, OverflowError) as exc:  # OverflowError: int(inf)
            raise DatasetError(f'{path}: {key}={sec[key]!r} is not a number') from exc
        if not (value > 0 and math.isfinite(number)):
            raise DatasetError(f'{path}: {key}={sec[key]!r} must be positive')
        return value

    ext = sec.get('imExt', '.jpg')
    return SeqInfo(
        name=sec.get('name', path.parent.name),
        frame_rate=float(number('frameRate', float)),
        width=int(number('imWidth', int)),
        height=int(number('imHeight', int)),
        length=int(number('seqLength', int)),
        im_dir=sec.get('imDir', 'img1'),
        im_ext=ext if ext.startswith('.') else f'.{ext}',
    )


def _float(value: str, path: Path, line_no: int, column: str) -> float:
    try:
        out = float(value)
    except ValueError:
        raise DatasetError(f'{path}:{line_no}: {column} {value.strip()!r} is not a number') from None
    if not math.isfinite(out):
        raise DatasetError(f'{path}:{line_no}: {column} {value.strip()!r} is not finite')
    return out


def _int(value: str, path: Path, line_no: int, column: str) -> int:
    out = _float(value, path, line_no, column)
    if out != int(out):
        raise DatasetError(f'{path}:{line_no}: {column} {value.strip()!r} is not an integer')
    return int(out)


def _rows(path: Path, split: Callable[[str], list[str]]) -> Iterator[tuple[int, list[str]]]:
    """(line number, columns) of every non-blank line of a box file; DatasetError if the file is missing."""
    for line_no, line in text_lines(path):
        text = line.strip()
        if text:
            yield line_no, split(text)


def _check_box(box: Box, path: Path, line_no: int) -> None:
    """The grouping core's box check (:func:`~zone_group_ros.grouping.filtering.box_problem`: finite, and
    edges and foot point within +-2**52 px) at read time, so that the error names the file and line."""
    problem = box_problem(Pedestrian(0, box))
    if problem is not None:
        raise DatasetError(f'{path}:{line_no}: box {problem}')


def _add(frames: dict[int, Frame], frame_no: int, pedestrian: Pedestrian, width: int, height: int) -> None:
    """Append a pedestrian to its frame, creating the frame on first use."""
    frame = frames.get(frame_no)
    if frame is None:
        frame = frames[frame_no] = Frame(index=frame_no, image_width=width, image_height=height)
    frame.pedestrians.append(pedestrian)


def read_mot_boxes(path: Path, image_width: int = 0, image_height: int = 0) -> dict[int, Frame]:
    """Read a MOTChallenge ``gt.txt`` or ``det.txt``.

    Parameters
    ----------
    path:
        The text file.
    image_width, image_height:
        Stored in every returned Frame (0: unknown).

    Returns
    -------
    dict[int, Frame]
        One Frame per frame number present in the file (1-based, as in the file), ascending; pedestrians in
        file order. ``score`` is column 7 (the 'consider' flag in gt.txt), ``class_name`` is ``str(class)``
        (``'-1'`` when the file has no class column), ``visibility`` is column 9 (-1 when absent).

    Raises
    ------
    DatasetError
        If the file is missing, or a line has the wrong number of columns, a non-number, a frame below 1, a
        non-positive box size or an unknown class; the message names the file and the line number.
    """
    path = Path(path)
    frames: dict[int, Frame] = {}
    for line_no, cols in _rows(path, lambda text: [c for c in re.split(r'[,\s]+', text) if c]):
        if len(cols) not in (7, 8, 9, 10):
            raise DatasetError(
                f'{path}:{line_no}: expected 7 to 10 comma-separated columns '
                f'(frame,id,x,y,w,h,conf[,class,visibility]), got {len(cols)}')
        frame_no = _int(cols[0], path, line_no, 'frame')
        if frame_no < 1:
            raise DatasetError(f'{path}:{line_no}: frame {frame_no} is below 1 (MOT frames are 1-based)')
        track_id = _int(cols[1], path, line_no, 'id')
        x, y, w, h = (_float(cols[i], path, line_no, name) for i, name in zip(range(2, 6), 'xywh'))
        if w <= 0 or h <= 0:
            raise DatasetError(f'{path}:{line_no}: box size {w:g}x{h:g} is not positive')
        _check_box(Box(x, y, w, h), path, line_no)
        conf = _float(cols[6], path, line_no, 'conf')
        cls = -1
        vis = -1.0
        if len(cols) in (8, 9):  # MOT16/17 gt; a 10-column row carries world coordinates instead
            cls = _int(cols[7], path, line_no, 'class')
            if cls != -1 and cls not in MOT_CLASSES:
                raise DatasetError(f'{path}:{line_no}: unknown MOT class {cls} (known: -1, 1-13)')
            if len(cols) == 9:
                vis = _float(cols[8], path, line_no, 'visibility')
        _add(frames, frame_no, Pedestrian(id=track_id, box=Box(x, y, w, h), score=conf, class_name=str(cls),
                                          visibility=vis), image_width, image_height)
    return dict(sorted(frames.items()))


def _fmt(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else repr(float(value))


def write_mot_boxes(path: Path, frames: Mapping[int, Frame]) -> None:
    """Write frames as a MOTChallenge gt file: ``frame,id,x,y,w,h,1,1,visibility`` (class 1, conf 1).

    Frames are written in ascending order, pedestrians in list order; a visibility of -1 is written as 1.
    Integral values are written without a decimal point, others with full precision (``repr``), so that
    :func:`read_mot_boxes` gives back the same boxes.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open('w', encoding='utf-8') as fh:
        for frame_no in sorted(frames):
            for p in frames[frame_no].pedestrians:
                vis = p.visibility if p.visibility >= 0 else 1.0
                fh.write(f'{int(frame_no)},{int(p.id)},{_fmt(p.box.x)},{_fmt(p.box.y)},{_fmt(p.box.w)},'
                         f'{_fmt(p.box.h)},1,1,{_fmt(vis)}\n')


def open_mot_sequence(seq_dir: Path, gt_file: str | None = 'gt/gt.txt') -> ImageSequence:
    """Open a MOTChallenge sequence folder (``seqinfo.ini``, ``img1/``, ``gt/gt.txt``, optional ``calib.txt``).

    Parameters
    ----------
    seq_dir:
        The sequence folder.
    gt_file:
        Ground-truth file relative to ``seq_dir``; None to read no boxes. A missing gt file is an error only
        if it is named explicitly (anything but the default); the default is optional.

    Raises
    ------
    DatasetError
        If the folder, seqinfo.ini or the image folder is missing, no image exists at all, or the boxes are bad.
    """
    seq_dir = Path(seq_dir)
    if not seq_dir.is_dir():
        raise DatasetError(f'{seq_dir}: sequence folder not found')
    info = read_seqinfo(seq_dir / 'seqinfo.ini')
    im_dir = seq_dir / info.im_dir
    if not im_dir.is_dir():
        raise DatasetError(f'{im_dir}: image folder not found (imDir={info.im_dir} in seqinfo.ini)')
    images: dict[int, Path] = {}
    missing: list[int] = []
    for n in range(1, info.length + 1):
        p = im_dir / f'{n:06d}{info.im_ext}'
        if p.is_file():
            images[n] = p
        else:
            missing.append(n)
    if not images:
        raise DatasetError(f'{im_dir}: no images 000001{info.im_ext}..{info.length:06d}{info.im_ext}')
    boxes: dict[int, Frame] = {}
    if gt_file is not None:
        gt_path = seq_dir / gt_file
        if gt_path.is_file() or gt_file != 'gt/gt.txt':
            boxes = read_mot_boxes(gt_path, info.width, info.height)
            beyond = [n for n in boxes if n > info.length]
            if beyond:
                raise DatasetError(f'{gt_path}: frames {frame_ranges(beyond)} are beyond seqLength={info.length}')
    calib = seq_dir / 'calib.txt'  # optional camera (KITTI calib format), written by ``zone-group synth``
    return ImageSequence(name=info.name, frame_rate=info.frame_rate, width=info.width, height=info.height,
                         first_frame=1, length=info.length, images=images, missing_frames=tuple(missing),
                         boxes=boxes, calib_path=calib if calib.is_file() else None)


# --- KITTI tracking ---------------------------------------------------------------------------------------------

def read_kitti_boxes(path: Path, image_width: int = 0, image_height: int = 0) -> dict[int, Frame]:
    """Read a KITTI tracking ``label_02/<seq>.txt``.

    Returns
    -------
    dict[int, Frame]
        One Frame per frame number present (0-based, as in the file), ascending. ``class_name`` is the KITTI
        type (``'Pedestrian'``, ``'Car'``, ``'DontCare'``...), the box comes from ``x1 y1 x2 y2``, ``score``
        is 1.0, ``visibility`` -1. Nothing is filtered (DontCare rows, with id -1, included).

    Raises
    ------
    DatasetError
        If the file is missing or a line is malformed (column count, non-number, unknown type, x2 <= x1).
    """
    path = Path(path)
    frames: dict[int, Frame] = {}
    for line_no, cols in _rows(path, str.split):
        if len(cols) not in (17, 18):  # 18: result files with a score column
            raise DatasetError(f'{path}:{line_no}: expected 17 space-separated columns '
                               f'(frame track_id type ... rotation_y), got {len(cols)}')
        frame_no = _int(cols[0], path, line_no, 'frame')
        if frame_no < 0:
            raise DatasetError(f'{path}:{line_no}: frame {frame_no} is negative')
        track_id = _int(cols[1], path, line_no, 'track_id')
        kind = cols[2]
        if kind not in KITTI_TYPES:
            raise DatasetError(f'{path}:{line_no}: unknown KITTI type {kind!r} '
                               f'(known: {", ".join(sorted(KITTI_TYPES))})')
        x1, y1, x2, y2 = (_float(cols[i], path, line_no, name)
                          for i, name in zip(range(6, 10), ('x1', 'y1', 'x2', 'y2')))
        if x2 <= x1 or y2 <= y1:
            raise DatasetError(f'{path}:{line_no}: box ({x1:g}, {y1:g}, {x2:g}, {y2:g}) has x2 <= x1 or y2 <= y1')
        _check_box(Box(x1, y1, x2 - x1, y2 - y1), path, line_no)
        _add(frames, frame_no, Pedestrian(id=track_id, box=Box(x1, y1, x2 - x1, y2 - y1), score=1.0,
                                          class_name=kind, visibility=-1.0), image_width, image_height)
    return dict(sorted(frames.items()))


@dataclass(frozen=True)
class KittiCalib:
    """Camera matrices of a KITTI calibration file: ``P0..P3`` (3x4), ``R_rect`` (3x3), ``Tr_velo_cam`` ..."""

    matrices: dict[str, NDArray[np.float64]]

    @property
    def p2(self) -> NDArray[np.float64]:
        """Projection matrix of the left colour camera (``image_02``), 3x4."""
        return self.matrices['P2']

    @property
    def k2(self) -> NDArray[np.float64]:
        """Intrinsic matrix of ``image_02`` (the left 3x3 block of P2)."""
        return self.matrices['P2'][:, :3].copy()


def read_kitti_calib(path: Path) -> KittiCalib:
    """Read a KITTI tracking calibration file (``P0:`` ... ``Tr_imu_velo`` lines).

    Raises
    ------
    DatasetError
        If the file is missing, has no P2, or a line has a non-number or the wrong number of values.
    """
    path = Path(path)
    shapes = {'R_rect': (3, 3), 'R0_rect': (3, 3)}
    mats: dict[str, NDArray[np.float64]] = {}
    for line_no, line in text_lines(path):
        parts = line.split()
        if not parts:
            continue
        name, values = parts[0].rstrip(':'), parts[1:]
        try:
            arr = np.array([float(v) for v in values], dtype=np.float64)
        except ValueError:
            raise DatasetError(f'{path}:{line_no}: {name} has a value that is not a number') from None
        if not np.isfinite(arr).all():
            raise DatasetError(f'{path}:{line_no}: {name} has a value that is not finite')
        shape = shapes.get(name, (3, 4))
        if arr.size != shape[0] * shape[1]:
            raise DatasetError(f'{path}:{line_no}: {name} has {arr.size} values, expected {shape[0] * shape[1]}')
        mats[name] = arr.reshape(shape)
    if 'P2' not in mats:
        raise DatasetError(f'{path}: no P2 line')
    return KittiCalib(mats)


_IMAGE_EXTS = ('.png', '.jpg', '.jpeg')


def open_kitti_sequence(images_dir: Path | None, labels_file: Path | None,
                        calib: Path | None = None, frame_rate: float = KITTI_FRAME_RATE) -> ImageSequence:
    """Open a KITTI tracking sequence: ``image_02/<seq>/NNNNNN.png``, ``label_02/<seq>.txt``, calib.

    The sequence spans frame 0 to the last frame that has a label or an image. The image size comes from
    the first image (read with OpenCV); without images it is 0x0.

    Raises
    ------
    DatasetError
        If neither images nor labels are given, the image folder is missing, or the labels are bad.
    """
    if images_dir is None and labels_file is None:
        raise DatasetError('a KITTI sequence needs an image folder, a label file or both')
    images: dict[int, Path] = {}
    name = ''
    if images_dir is not None:
        images_dir = Path(images_dir)
        if not images_dir.is_dir():
            raise DatasetError(f'{images_dir}: image folder not found')
        name = images_dir.name
        for p in sorted(images_dir.iterdir()):
            if p.suffix.lower() in _IMAGE_EXTS and p.stem.isdigit():
                images[int(p.stem)] = p
    width = height = 0
    if images:
        import cv2  # noqa: PLC0415  (only needed for the image size)
        first = images[min(images)]
        img = cv2.imread(str(first), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise DatasetError(f'{first}: not a readable image')
        height, width = int(img.shape[0]), int(img.shape[1])
    boxes: dict[int, Frame] = {}
    if labels_file is not None:
        labels_file = Path(labels_file)
        boxes = read_kitti_boxes(labels_file, width, height)
        name = name or labels_file.stem
    if calib is not None:
        read_kitti_calib(calib)  # fail early on a bad file
    last = max([*images, *boxes], default=-1)
    length = last + 1
    missing = tuple(n for n in range(length) if n not in images)
    return ImageSequence(name=name, frame_rate=frame_rate, width=width, height=height, first_frame=0,
                         length=length, images=images, missing_frames=missing, boxes=boxes,
                         calib_path=Path(calib) if calib is not None else None)


# --- group labels -----------------------------------------------------------------------------------------------

def read_group_labels(path: Path) -> dict[int, dict[int, int]]:
    """Read a group-label CSV with header ``frame,id,group`` into ``{frame: {pedestrian id: group id}}``.

    Raises
    ------
    DatasetError
        If the file is missing, the header is not ``frame,id,group``, a row has a non-integer or the wrong
        number of fields, or a pedestrian appears twice in one frame.
    """
    path = Path(path)
    labels: dict[int, dict[int, int]] = {}
    reader = csv.reader(io.StringIO(read_text(path), newline=''))
    try:
        header = next(reader, None)
        if header is None or [h.strip() for h in header] != ['frame', 'id', 'group']:
            raise DatasetError(f'{path}:1: header must be frame,id,group, got {",".join(header or [])!r}')
        for row in reader:
            line_no = reader.line_num
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != 3:
                raise DatasetError(f'{path}:{line_no}: expected 3 fields frame,id,group, got {len(row)}')
            frame_no = _int(row[0], path, line_no, 'frame')
            ped = _int(row[1], path, line_no, 'id')
            group = _int(row[2], path, line_no, 'group')
            frame = labels.setdefault(frame_no, {})
            if ped in frame:
                raise DatasetError(f'{path}:{line_no}: pedestrian {ped} appears twice in frame {frame_no}')
            frame[ped] = group
    except csv.Error as exc:  # e.g. a field over csv's size limit, an unterminated quote
        raise DatasetError(f'{path}:{reader.line_num}: not a valid CSV row: {exc}') from None
    return dict(sorted(labels.items()))


def write_group_labels(path: Path, labels: Mapping[int, Mapping[int, int]]) -> None:
    """Write ``{frame: {id: group}}`` as a ``frame,id,group`` CSV (frames and ids ascending)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open('w', encoding='utf-8', newline='') as fh:
        writer = csv.writer(fh, lineterminator='\n')
        writer.writerow(['frame', 'id', 'group'])
        for frame_no in sorted(labels):
            for ped in sorted(labels[frame_no]):
                writer.writerow([int(frame_no), int(ped), int(labels[frame_no][ped])])
