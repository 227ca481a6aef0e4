"""MOTChallenge (MOT15/16/17/20): ``seqinfo.ini``, ``gt.txt`` / ``det.txt`` boxes and sequence folders.

ROS-free. Readers return the shared core types (:class:`~zone_group_ros.types.Frame` keyed by the
dataset's own frame number) and do **no filtering**: choosing classes, visibility or the 'consider' flag is
the grouping core's job. Malformed input raises :class:`~zone_group_ros.errors.DatasetError` naming the file
and the line number.

One row per box, comma separated::

    frame, id, x, y, w, h, conf, class, visibility      # MOT16/17 gt.txt (9 columns)
    frame, id, x, y, w, h, conf, wx, wy, wz             # MOT15 gt/det and MOT16/17 det.txt (10 columns)
    frame, id, x, y, w, h, conf                         # short det files (7 columns)

Frames are 1-based and boxes are (left, top, width, height) in pixels. In gt.txt ``conf`` is the 'consider'
flag (0/1). Columns 8-10 of a 10-column row are world coordinates, not class/visibility, so class and
visibility are -1 there.
"""

from __future__ import annotations

import configparser
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from zone_group_ros.datasets.sequence import ImageSequence, frame_ranges
from zone_group_ros.datasets.text import add_pedestrian, box_rows, check_box, parse_float, parse_int, read_text
from zone_group_ros.errors import DatasetError
from zone_group_ros.types import Box, Frame, Pedestrian

#: MOTChallenge class ids (MOT16/17 gt): 1 pedestrian ... 12 occluder full; -1 when the file has no class.
MOT_CLASSES: dict[int, str] = {
    1: 'pedestrian', 2: 'person_on_vehicle', 3: 'car', 4: 'bicycle', 5: 'motorbike', 6: 'non_motorized_vehicle',
    7: 'static_person', 8: 'distractor', 9: 'occluder', 10: 'occluder_on_ground', 11: 'occluder_full',
    12: 'reflection', 13: 'crowd',
}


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
    fast = _read_mot_fast(path, image_width, image_height)
    if fast is not None:
        return fast
    frames: dict[int, Frame] = {}
    for line_no, cols in box_rows(path, lambda text: [c for c in re.split(r'[,\s]+', text) if c]):
        if len(cols) not in (7, 8, 9, 10):
            raise DatasetError(
                f'{path}:{line_no}: expected 7 to 10 comma-separated columns '
                f'(frame,id,x,y,w,h,conf[,class,visibility]), got {len(cols)}')
        frame_no = parse_int(cols[0], path, line_no, 'frame')
        if frame_no < 1:
            raise DatasetError(f'{path}:{line_no}: frame {frame_no} is below 1 (MOT frames are 1-based)')
        track_id = parse_int(cols[1], path, line_no, 'id')
        x, y, w, h = (parse_float(cols[i], path, line_no, name) for i, name in zip(range(2, 6), 'xywh'))
        if w <= 0 or h <= 0:
            raise DatasetError(f'{path}:{line_no}: box size {w:g}x{h:g} is not positive')
        check_box(Box(x, y, w, h), path, line_no)
        conf = parse_float(cols[6], path, line_no, 'conf')
        cls = -1
        vis = -1.0
        if len(cols) in (8, 9):  # MOT16/17 gt; a 10-column row carries world coordinates instead
            cls = parse_int(cols[7], path, line_no, 'class')
            if cls != -1 and cls not in MOT_CLASSES:
                raise DatasetError(f'{path}:{line_no}: unknown MOT class {cls} (known: -1, 1-13)')
            if len(cols) == 9:
                vis = parse_float(cols[8], path, line_no, 'visibility')
        add_pedestrian(frames, frame_no, Pedestrian(id=track_id, box=Box(x, y, w, h), score=conf, class_name=str(cls),
                                          visibility=vis), image_width, image_height)
    return dict(sorted(frames.items()))


#: The fast reader takes only values below this magnitude (far inside Box.problem's +-2**52 px).
_FAST_LIMIT = 1e15


def _read_mot_fast(path: Path, image_width: int, image_height: int) -> dict[int, Frame] | None:
    """``read_mot_boxes`` for a well-formed file, parsed by ``numpy.loadtxt`` in one call (issue #21.5: a crowd
    file of 1000 people a frame cost ~20 ms a frame row by row); None when anything is unusual (another
    separator, a bad value, a check that fails), and the row-by-row reader then reads it or names the line."""
    import io

    import numpy as np

    text = read_text(path)
    if not text.strip():
        return {}
    try:
        data = np.loadtxt(io.StringIO(text), delimiter=',', comments=None, ndmin=2, dtype=np.float64)
    except ValueError:
        return None
    if data.shape[0] == 0 or data.shape[1] not in (7, 8, 9, 10):
        return None if data.shape[0] else {}
    frame_col, id_col = data[:, 0], data[:, 1]
    ok = (np.isfinite(data).all() and bool((np.abs(data) < _FAST_LIMIT).all()) and bool((frame_col >= 1).all())
          and bool((frame_col == np.round(frame_col)).all()) and bool((id_col == np.round(id_col)).all())
          and bool((data[:, 4] > 0).all()) and bool((data[:, 5] > 0).all()))
    classes: list[str] = ['-1'] * data.shape[0]
    visibility: list[float] = [-1.0] * data.shape[0]
    if ok and data.shape[1] in (8, 9):
        cls = data[:, 7]
        ok = bool((cls == np.round(cls)).all()) and all(c == -1 or int(c) in MOT_CLASSES for c in np.unique(cls))
        classes = [str(c) for c in cls.astype(np.int64).tolist()]
        if data.shape[1] == 9:
            visibility = data[:, 8].tolist()
    if not ok:
        return None
    frames: dict[int, Frame] = {}
    rows = zip(frame_col.astype(np.int64).tolist(), id_col.astype(np.int64).tolist(), data[:, 2].tolist(),
               data[:, 3].tolist(), data[:, 4].tolist(), data[:, 5].tolist(), data[:, 6].tolist(), classes,
               visibility, strict=True)
    for frame_no, track_id, x, y, w, h, conf, cls_name, vis in rows:
        add_pedestrian(frames, frame_no, Pedestrian(id=track_id, box=Box(x, y, w, h), score=conf,
                                                    class_name=cls_name, visibility=vis), image_width, image_height)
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
