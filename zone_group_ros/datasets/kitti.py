"""KITTI tracking: ``label_02/<seq>.txt`` boxes, calibration files and sequences (``image_02/<seq>/``).

ROS-free. Readers return the shared core types and do **no filtering**; malformed input raises
:class:`~zone_group_ros.errors.DatasetError` naming the file and the line number.

``label_02/<seq>.txt``, space separated, 17 columns::

    frame track_id type truncated occluded alpha x1 y1 x2 y2 h w l X Y Z rotation_y

Frames are 0-based. KITTI tracking names sitting people ``Person`` (the object benchmark says
``Person_sitting``); :data:`KITTI_PEDESTRIAN_TYPES` and :data:`KITTI_SITTING_TYPES` name them for the filter.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from zone_group_ros.datasets.sequence import ImageSequence
from zone_group_ros.datasets.text import add_pedestrian, box_rows, check_box, parse_float, parse_int, text_lines
from zone_group_ros.errors import DatasetError
from zone_group_ros.types import Box, Frame, Pedestrian

#: KITTI tracking object types (``Person`` is the tracking benchmark's name for a sitting person).
KITTI_TYPES: frozenset[str] = frozenset({
    'Car', 'Van', 'Truck', 'Pedestrian', 'Person_sitting', 'Person', 'Cyclist', 'Tram', 'Misc', 'DontCare',
})
KITTI_PEDESTRIAN_TYPES: frozenset[str] = frozenset({'Pedestrian'})
KITTI_SITTING_TYPES: frozenset[str] = frozenset({'Person', 'Person_sitting'})


def kitti_pedestrian_types(include_sitting: bool = False) -> frozenset[str]:
    """The KITTI types that count as pedestrians: ``Pedestrian``, plus sitting people when asked for."""
    return KITTI_PEDESTRIAN_TYPES | KITTI_SITTING_TYPES if include_sitting else KITTI_PEDESTRIAN_TYPES


#: KITTI tracking frame rate (Hz).
KITTI_FRAME_RATE = 10.0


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
    for line_no, cols in box_rows(path, str.split):
        if len(cols) not in (17, 18):  # 18: result files with a score column
            raise DatasetError(f'{path}:{line_no}: expected 17 space-separated columns '
                               f'(frame track_id type ... rotation_y), got {len(cols)}')
        frame_no = parse_int(cols[0], path, line_no, 'frame')
        if frame_no < 0:
            raise DatasetError(f'{path}:{line_no}: frame {frame_no} is negative')
        track_id = parse_int(cols[1], path, line_no, 'track_id')
        kind = cols[2]
        if kind not in KITTI_TYPES:
            raise DatasetError(f'{path}:{line_no}: unknown KITTI type {kind!r} '
                               f'(known: {", ".join(sorted(KITTI_TYPES))})')
        x1, y1, x2, y2 = (parse_float(cols[i], path, line_no, name)
                          for i, name in zip(range(6, 10), ('x1', 'y1', 'x2', 'y2')))
        if x2 <= x1 or y2 <= y1:
            raise DatasetError(f'{path}:{line_no}: box ({x1:g}, {y1:g}, {x2:g}, {y2:g}) has x2 <= x1 or y2 <= y1')
        check_box(Box(x1, y1, x2 - x1, y2 - y1), path, line_no)
        add_pedestrian(frames, frame_no, Pedestrian(id=track_id, box=Box(x1, y1, x2 - x1, y2 - y1), score=1.0,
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
        import cv2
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
