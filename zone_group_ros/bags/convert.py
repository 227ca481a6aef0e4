"""Dataset sequences (MOT17/16/15, KITTI tracking, synthetic) to rosbag2 MCAP bags.

Every message of one frame shares one header: ``stamp = (frame - first_frame) / frame_rate`` seconds, i.e.
the epoch (t = 0) is the sequence's first frame (MOT frame 1, KITTI frame 0), plus an optional
``stamp_offset``; ``frame_id`` is the camera frame (default ``camera``). The bag time of every message is its
header stamp.

Topics written (``sensor_msgs`` and ``zone_group_msgs``):

=================================  ==================================  ==========================================
topic                              type                                content
=================================  ==================================  ==========================================
``/camera/image_raw/compressed``   ``sensor_msgs/msg/CompressedImage`` the dataset's own JPEG/PNG bytes
``/camera/image_raw``              ``sensor_msgs/msg/Image``           decoded ``bgr8`` (only with ``raw_images``)
``/camera/camera_info``            ``sensor_msgs/msg/CameraInfo``      size; K/P from KITTI calib P2 when given
``/ground_truth/pedestrians``      ``zone_group_msgs/msg/PedestrianArray``  every gt row of the frame, unfiltered
``/ground_truth/groups``           ``zone_group_msgs/msg/GroupArray``  only with labels: union box per group
``/public_detections/pedestrians`` ``zone_group_msgs/msg/PedestrianArray``  only with detections (MOT det.txt):
                                                                       ids 0.. per frame, class ``person``
=================================  ==================================  ==========================================
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from zone_group_ros.bags.typestore import make_typestore
from zone_group_ros.bags.writer import BagWriter
from zone_group_ros.datasets.kitti import read_kitti_calib
from zone_group_ros.datasets.sequence import ImageSequence, frame_ranges
from zone_group_ros.errors import DatasetError
from zone_group_ros.types import Box, Frame

TOPIC_COMPRESSED = '/camera/image_raw/compressed'
TOPIC_RAW = '/camera/image_raw'
TOPIC_CAMERA_INFO = '/camera/camera_info'
TOPIC_GT_PEDESTRIANS = '/ground_truth/pedestrians'
TOPIC_GT_GROUPS = '/ground_truth/groups'
TOPIC_PUBLIC_DETECTIONS = '/public_detections/pedestrians'
#: ``GroupArray.method`` of ground-truth groups.
GT_GROUP_METHOD = 'ground_truth'


@dataclass
class ConvertStats:
    """What a conversion wrote."""

    bag: Path
    frames: int = 0
    messages: dict[str, int] = field(default_factory=dict)
    bytes_written: int = 0
    seconds: float = 0.0
    skipped_missing: tuple[int, ...] = ()
    unmatched_labels: int = 0

    @property
    def fps(self) -> float:
        """Frames converted per second of wall time."""
        return self.frames / self.seconds if self.seconds > 0 else 0.0

    @property
    def mb_per_s(self) -> float:
        """Payload megabytes (1e6) written per second of wall time."""
        return self.bytes_written / 1e6 / self.seconds if self.seconds > 0 else 0.0


def parse_frame_range(text: str | None) -> tuple[int | None, int | None]:
    """Parse ``A:B`` (both inclusive, dataset frame numbers; either side may be empty) or ``N``.

    Raises
    ------
    DatasetError
        If the text is not of that form or A > B.
    """
    if text is None or text.strip() in ('', ':'):
        return None, None
    parts = text.split(':')
    try:
        if len(parts) == 1:
            n = int(parts[0])
            return n, n
        if len(parts) == 2:
            a = int(parts[0]) if parts[0].strip() else None
            b = int(parts[1]) if parts[1].strip() else None
            if a is not None and b is not None and a > b:
                raise DatasetError(f'frame range {text!r}: start {a} is after end {b}')
            return a, b
    except ValueError:
        pass
    raise DatasetError(f'frame range {text!r} must look like A:B, A:, :B or N (frame numbers, inclusive)')


def _stamp(seconds: float) -> tuple[int, int]:
    ns = int(round(seconds * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def convert_sequence(seq: ImageSequence, out: Path, *, labels: Mapping[int, Mapping[int, int]] | None = None,
                     frames: str | None = None, raw_images: bool = False, frame_id: str = 'camera',
                     stamp_offset: float = 0.0, include_frames_without_images: bool = False,
                     progress: bool = True, detections: Mapping[int, Frame] | None = None) -> ConvertStats:
    """Write a dataset sequence to a new MCAP bag at ``out`` (atomically: nothing is left on failure).

    Parameters
    ----------
    seq:
        From :func:`~zone_group_ros.datasets.mot.open_mot_sequence` or
        :func:`~zone_group_ros.datasets.kitti.open_kitti_sequence`.
    out:
        Bag folder to create (must not exist).
    labels:
        Ground-truth groups ``{frame: {pedestrian id: group id}}``; adds ``/ground_truth/groups``.
    frames:
        ``A:B`` range of frame numbers (inclusive). Inside an explicit range a missing image is an error;
        without one, frames without an image are skipped and reported in the stats.
    raw_images:
        Also write decoded ``sensor_msgs/Image`` (bgr8) on ``/camera/image_raw``.
    frame_id, stamp_offset:
        Header frame_id, and seconds added to every stamp.
    include_frames_without_images:
        Also write camera info, ground truth and groups for frames whose image is missing (e.g. MOT17-02
        with its 4 real frames and 600 frames of gt).
    progress:
        Show a tqdm progress bar on stderr.
    detections:
        Public detections by frame (``read_mot_boxes`` of a MOTChallenge ``det/det.txt``); adds
        ``/public_detections/pedestrians``, one array per frame (empty where the file has no row). det.txt has no
        ids: the pedestrians are numbered 0.. in file order, class ``person``, score = the file's confidence.

    Raises
    ------
    DatasetError
        On a bad frame range, a missing frame inside an explicit range, or an unreadable image.
    BagError
        If ``out`` exists or cannot be written.
    """
    numbers, missing = _frames_to_convert(seq, frames, include_frames_without_images, progress)
    store = make_typestore()
    T = store.types
    calib = read_kitti_calib(seq.calib_path) if seq.calib_path is not None else None
    stats = ConvertStats(bag=Path(out), skipped_missing=tuple(missing) if not include_frames_without_images else ())
    t0 = time.perf_counter()
    with BagWriter(Path(out), atomic=True, typestore=store) as bag:
        _add_topics(bag, raw_images, labels is not None, detections is not None)
        iterator: Iterable[int] = numbers
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(numbers, desc=f'convert {seq.name}', unit='frame', file=sys.stderr,
                       disable=len(numbers) < 50)
            iterator = bar
        for n in iterator:
            sec, nsec = _stamp(seq.stamp(n) + stamp_offset)
            header = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec),
                                              frame_id=frame_id)
            stats.unmatched_labels += _write_frame(bag, T, seq, n, header, sec * 1_000_000_000 + nsec, calib=calib,
                                                   raw_images=raw_images, labels=labels, detections=detections)
            stats.frames += 1
        if bar is not None:
            bar.close()
        stats.messages = dict(bag.counts)
        stats.bytes_written = bag.bytes_written
    stats.seconds = time.perf_counter() - t0
    return stats


def _frames_to_convert(seq: ImageSequence, frames: str | None, include_frames_without_images: bool,
                       progress: bool) -> tuple[list[int], list[int]]:
    """The frame numbers to write and those of the range that have no image (see :func:`convert_sequence`)."""
    first, last = parse_frame_range(frames)
    numbers = [n for n in seq.frame_numbers if (first is None or n >= first) and (last is None or n <= last)]
    if (first is not None and first < seq.first_frame) or (last is not None and last > seq.first_frame + seq.length - 1):
        raise DatasetError(f'frame range {frames!r} is outside the sequence '
                           f'({seq.first_frame}:{seq.first_frame + seq.length - 1})')
    missing = [n for n in numbers if n not in seq.images]
    if missing and frames is not None and not include_frames_without_images:
        n = missing[0]
        raise DatasetError(f'{seq.name}: frame {n} has no image (missing frames in {frames}: '
                           f'{frame_ranges(missing)})')
    if not include_frames_without_images:
        numbers = [n for n in numbers if n in seq.images]
    if not numbers:
        raise DatasetError(f'{seq.name}: no frames to convert')
    if missing and progress:
        print(f'warning: {seq.name}: {len(missing)} frames have no image: {frame_ranges(missing)}'
              + ('' if include_frames_without_images else ' (skipped)'), file=sys.stderr)
    return numbers, missing


def _add_topics(bag: BagWriter, raw_images: bool, labels: bool, detections: bool) -> None:
    """The bag's topics, in the order the module docstring lists them."""
    bag.add_topic(TOPIC_COMPRESSED, 'sensor_msgs/msg/CompressedImage')
    if raw_images:
        bag.add_topic(TOPIC_RAW, 'sensor_msgs/msg/Image')
    bag.add_topic(TOPIC_CAMERA_INFO, 'sensor_msgs/msg/CameraInfo')
    bag.add_topic(TOPIC_GT_PEDESTRIANS, 'zone_group_msgs/msg/PedestrianArray')
    if labels:
        bag.add_topic(TOPIC_GT_GROUPS, 'zone_group_msgs/msg/GroupArray')
    if detections:
        bag.add_topic(TOPIC_PUBLIC_DETECTIONS, 'zone_group_msgs/msg/PedestrianArray')


def _write_frame(bag: BagWriter, T: dict[str, Any], seq: ImageSequence, n: int, header: object, stamp_ns: int, *,
                 calib: object, raw_images: bool, labels: Mapping[int, Mapping[int, int]] | None,
                 detections: Mapping[int, Frame] | None) -> int:
    """Write every message of frame ``n``; returns the number of group labels that matched no pedestrian."""
    unmatched = 0
    path = seq.images.get(n)
    if path is not None:
        data = path.read_bytes()
        fmt = 'png' if path.suffix.lower() == '.png' else 'jpeg'
        check_image(data, path, fmt)
        bag.write_message(TOPIC_COMPRESSED, stamp_ns, T['sensor_msgs/msg/CompressedImage'](
            header=header, format=fmt, data=np.frombuffer(data, dtype=np.uint8)))
        if raw_images:
            bag.write_message(TOPIC_RAW, stamp_ns, _raw_image(T, header, data, path))
    bag.write_message(TOPIC_CAMERA_INFO, stamp_ns, _camera_info(T, header, seq.width, seq.height, calib))
    frame = seq.boxes.get(n) or Frame(index=n, image_width=seq.width, image_height=seq.height)
    bag.write_message(TOPIC_GT_PEDESTRIANS, stamp_ns, _pedestrians(T, header, frame, seq))
    if labels is not None:
        msg, unmatched = _groups(T, header, frame, labels.get(n, {}), seq)
        bag.write_message(TOPIC_GT_GROUPS, stamp_ns, msg)
    if detections is not None:
        bag.write_message(TOPIC_PUBLIC_DETECTIONS, stamp_ns,
                          _pedestrians(T, header, _as_detections(n, detections.get(n), seq), seq))
    return unmatched


def check_image(data: bytes, path: Path, fmt: str) -> None:
    """Refuse an image file that does not decode, so that no undecodable image is copied into a bag.

    The image is decoded at 1/8 scale in grey (``cv2.IMREAD_REDUCED_GRAYSCALE_8``: libjpeg still reads the
    whole file, about 5 times faster than a full colour decode: 5 ms against 28 ms per 1920x1080 MOT17
    frame on the shared project machine), and a JPEG or PNG must end with its end marker (libjpeg decodes a
    truncated file with a warning only, filling the missing part grey).

    Raises
    ------
    DatasetError
        If the image is empty, truncated or not decodable.
    """
    import cv2

    if not data:
        raise DatasetError(f'{path}: empty image file')
    try:
        img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_REDUCED_GRAYSCALE_8)
    except cv2.error as exc:
        raise DatasetError(f'{path}: not a readable image: {str(exc).strip().splitlines()[-1]}') from exc
    if img is None or img.size == 0:
        raise DatasetError(f'{path}: not a readable image')
    end = data.rstrip(b'\0')
    if (fmt == 'jpeg' and not end.endswith(b'\xff\xd9')) or (fmt == 'png' and not end.endswith(b'IEND\xaeB`\x82')):
        raise DatasetError(f'{path}: truncated {fmt.upper()} (no end marker): the file is incomplete')


def _raw_image(T: dict[str, Any], header: object, data: bytes, path: Path) -> object:
    import cv2

    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise DatasetError(f'{path}: not a readable image')
    h, w = img.shape[:2]
    return T['sensor_msgs/msg/Image'](header=header, height=h, width=w, encoding='bgr8', is_bigendian=0,
                                      step=w * 3, data=np.ascontiguousarray(img).reshape(-1))


def _camera_info(T: dict[str, Any], header: object, width: int, height: int, calib: object) -> object:
    k = np.zeros(9, dtype=np.float64)
    p = np.zeros(12, dtype=np.float64)
    r = np.eye(3, dtype=np.float64).reshape(-1)
    d = np.zeros(0, dtype=np.float64)
    model = ''
    if calib is not None:
        p2 = calib.p2  # type: ignore[attr-defined]
        k = p2[:, :3].reshape(-1).astype(np.float64)
        p = p2.reshape(-1).astype(np.float64)
        d = np.zeros(5, dtype=np.float64)  # KITTI images are rectified
        model = 'plumb_bob'
    roi = T['sensor_msgs/msg/RegionOfInterest'](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return T['sensor_msgs/msg/CameraInfo'](header=header, height=int(height), width=int(width),
                                           distortion_model=model, d=d, k=k, r=r, p=p, binning_x=0,
                                           binning_y=0, roi=roi)


def _image_box(T: dict[str, Any], box: Box) -> object:
    return T['zone_group_msgs/msg/ImageBox'](x=float(box.x), y=float(box.y), width=float(box.w),
                                             height=float(box.h))


def _no_ground(T: dict[str, Any]) -> object:
    """An invalid GroundPoint: the converter writes image boxes only (positions come from the nodes)."""
    zero = T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0)
    return T['zone_group_msgs/msg/GroundPoint'](valid=False, position=zero, sigma_range=0.0, sigma_lateral=0.0,
                                                velocity_valid=False,
                                                velocity=T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0))


def _pedestrians(T: dict[str, Any], header: object, frame: Frame, seq: ImageSequence) -> object:
    peds = [T['zone_group_msgs/msg/Pedestrian'](id=int(p.id), box=_image_box(T, p.box), score=float(p.score),
                                                class_name=str(p.class_name), visibility=float(p.visibility),
                                                track_id=-1, velocity_x=0.0, velocity_y=0.0, ground=_no_ground(T),
                                                predicted=False, missed_keyframes=0)
            for p in frame.pedestrians]
    return T['zone_group_msgs/msg/PedestrianArray'](header=header, image_width=int(seq.width),
                                                    image_height=int(seq.height), pedestrians=peds,
                                                    ground_frame_id='')


def _as_detections(n: int, frame: Frame | None, seq: ImageSequence) -> Frame:
    """A det.txt frame as detector output: ids 0.. in file order, class ``person``, visibility unknown."""
    rows = frame.pedestrians if frame is not None else []
    return Frame(index=n, image_width=seq.width, image_height=seq.height,
                 pedestrians=[replace(p, id=k, class_name='person', visibility=-1.0) for k, p in enumerate(rows)])


def _groups(T: dict[str, Any], header: object, frame: Frame, frame_labels: Mapping[int, int],
            seq: ImageSequence) -> tuple[object, int]:
    """GroupArray of one frame: one group per label value, box = union of its members' gt boxes."""
    boxes: dict[int, Box] = {}
    for p in frame.pedestrians:
        boxes.setdefault(p.id, p.box)
    members: dict[int, list[int]] = {}
    unmatched = 0
    for ped, group in sorted(frame_labels.items()):
        if ped in boxes:
            members.setdefault(group, []).append(ped)
        else:
            unmatched += 1
    groups = []
    for gid in sorted(members):
        if gid < 0:
            raise DatasetError(f'frame {frame.index}: group id {gid} is negative (GroupArray ids are uint64)')
        ids = members[gid]
        groups.append(T['zone_group_msgs/msg/Group'](
            id=int(gid), box=_image_box(T, Box.union([boxes[i] for i in ids])),
            member_ids=np.array(ids, dtype=np.int64), predicted_member_ids=np.zeros(0, dtype=np.int64), zone=-1,
            source=0, age_frames=0, coasted_frames=0, age_sec=0.0, velocity_x=0.0, velocity_y=0.0,
            ground=_no_ground(T), extent_radius=0.0, source_cameras=[],
            source_group_ids=np.zeros(0, dtype=np.uint64)))
    msg = T['zone_group_msgs/msg/GroupArray'](header=header, method=GT_GROUP_METHOD, keyframe=True, state=0,
                                              keyframe_age_sec=0.0,
                                              image_width=int(seq.width), image_height=int(seq.height),
                                              groups=groups, lost_group_ids=np.zeros(0, dtype=np.uint64),
                                              persistent_ids=True, ground_frame_id='')
    return msg, unmatched
