"""A bag written by ``zone-group convert`` as a batch input: its boxes, images and group labels.

Every message of one frame shares one stamp (the converter's convention), so the frames are the distinct stamps
of the image and ground-truth topics, numbered 1, 2, ... in time order, and the frame rate is the reciprocal of
the median stamp step. Boxes are ``/ground_truth/pedestrians`` (``gt``), ``/public_detections/pedestrians``
(``det``) or a detector's run on ``/camera/image_raw/compressed`` (or ``/camera/image_raw``); detections are
matched to the ground truth as in :func:`zone_group_ros.evaluation.sequence.load_boxes`. Group labels are the
member ids of ``/ground_truth/groups``; a bag without that topic has no labels (its groups are counted, not
scored).

Decoding uses the package's own :class:`~zone_group_ros.bags.reader.BagReader` (rosbags typestore, no rclpy).
"""

from __future__ import annotations

import itertools
import statistics
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from zone_group_ros.bags.convert import (
    TOPIC_COMPRESSED,
    TOPIC_GT_GROUPS,
    TOPIC_GT_PEDESTRIANS,
    TOPIC_PUBLIC_DETECTIONS,
    TOPIC_RAW,
)
from zone_group_ros.bags.reader import BagReader
from zone_group_ros.errors import BagError, DatasetError, ImageDecodeError
from zone_group_ros.evaluation.sequence import SequenceBoxes, match_to_truth
from zone_group_ros.types import Box, Frame, Pedestrian


@dataclass(frozen=True)
class BagInput:
    """A converted bag's boxes, group labels (``None`` without ``/ground_truth/groups``), where the labels came
    from, and its frame numbers by stamp (ns; what a recording of its replay is matched by)."""

    boxes: SequenceBoxes
    labels: dict[int, dict[int, int]] | None
    labels_source: str
    numbers: dict[int, int]


def load_bag(path: Path, boxes: str, detector_params: Mapping[str, Any]) -> tuple[
        SequenceBoxes, dict[int, dict[int, int]] | None, str]:
    """The boxes, the labels (``None`` without ``/ground_truth/groups``) and where the labels came from
    (:func:`read_bag`)."""
    data = read_bag(path, boxes, detector_params)
    return data.boxes, data.labels, data.labels_source


def read_bag(path: Path, boxes: str, detector_params: Mapping[str, Any]) -> BagInput:
    """Read a converted bag's boxes and group labels.

    Raises
    ------
    BagError
        If the bag cannot be read (corrupt, truncated without an intact message) or lacks the topic the
        chosen boxes need.
    """
    with BagReader(Path(path)) as reader:
        image_topic = next((t for t in (TOPIC_COMPRESSED, TOPIC_RAW) if t in reader.topics), None)
        frame_topics = [t for t in (image_topic, TOPIC_GT_PEDESTRIANS) if t is not None and t in reader.topics]
        if not frame_topics:
            raise BagError(f'{path}: no {TOPIC_COMPRESSED}, {TOPIC_RAW} or {TOPIC_GT_PEDESTRIANS} topic: not a '
                           'bag written by zone-group convert')
        small = [t for t in (TOPIC_GT_PEDESTRIANS, TOPIC_GT_GROUPS, TOPIC_PUBLIC_DETECTIONS) if t in reader.topics]
        stamps: set[int] = set()
        decoded: dict[str, dict[int, Any]] = {t: {} for t in small}
        for message in reader.messages(sorted(set(small) | set(frame_topics))):
            if message.topic in frame_topics:
                stamps.add(message.timestamp)
            if message.topic in decoded:
                decoded[message.topic][message.timestamp] = reader.deserialize(message)
        number = {stamp: n for n, stamp in enumerate(sorted(stamps), start=1)}
        width, height = _image_size(decoded.get(TOPIC_GT_PEDESTRIANS, {}).values())
        truth = {number[s]: _frame(number[s], m) for s, m in decoded.get(TOPIC_GT_PEDESTRIANS, {}).items()
                 if s in number}
        name = Path(path).resolve().name
        rate = _frame_rate(sorted(stamps))
        if boxes == 'gt':
            if TOPIC_GT_PEDESTRIANS not in reader.topics:
                raise BagError(f'{path}: --boxes gt needs {TOPIC_GT_PEDESTRIANS}, which the bag lacks')
            frames, source = truth, 'ground truth (bag)'
        elif boxes == 'det':
            if TOPIC_PUBLIC_DETECTIONS not in reader.topics:
                raise BagError(f'{path}: --boxes det needs {TOPIC_PUBLIC_DETECTIONS}, which the bag lacks '
                               '(zone-group convert mot17 --detections writes it)')
            frames = {number[s]: match_to_truth(_frame(number[s], m), truth.get(number[s]))
                      for s, m in decoded[TOPIC_PUBLIC_DETECTIONS].items() if s in number}
            source = 'public detections (bag)'
        else:
            if image_topic is None:
                raise BagError(f'{path}: --boxes {boxes} needs images, and the bag has no image topic')
            frames = _detect(reader, image_topic, number, truth, boxes, detector_params)
            source = f'detector {boxes} on {len(frames)} image(s) (bag)'
            if frames and not width:
                first = frames[min(frames)]
                width, height = first.image_width, first.image_height
        labels = None
        labels_source = ''
        if TOPIC_GT_GROUPS in decoded:
            labels = {number[s]: _labels(m) for s, m in decoded[TOPIC_GT_GROUPS].items() if s in number}
            labels_source = f'{path} {TOPIC_GT_GROUPS}'
    sized = {n: Frame(f.index, f.pedestrians, f.image_width or width, f.image_height or height)
             for n, f in frames.items()}
    return BagInput(SequenceBoxes(name, sized, width, height, source, rate), labels, labels_source, number)


def _frame(number: int, msg: Any) -> Frame:
    peds = [Pedestrian(id=int(p.id), box=Box(float(p.box.x), float(p.box.y), float(p.box.width),
                                             float(p.box.height)),
                       score=float(p.score), class_name=str(p.class_name), visibility=float(p.visibility))
            for p in msg.pedestrians]
    return Frame(number, peds, int(msg.image_width), int(msg.image_height))


def _labels(msg: Any) -> dict[int, int]:
    out: dict[int, int] = {}
    for group in msg.groups:
        for member in group.member_ids:
            out[int(member)] = int(group.id)
    return out


def _image_size(messages: Any) -> tuple[int, int]:
    for msg in messages:
        if msg.image_width and msg.image_height:
            return int(msg.image_width), int(msg.image_height)
    return 0, 0


def _frame_rate(stamps: list[int]) -> float:
    steps = [b - a for a, b in itertools.pairwise(stamps) if b > a]
    return 1e9 / statistics.median(steps) if steps else 0.0


def _detect(reader: BagReader, topic: str, number: Mapping[int, int], truth: Mapping[int, Frame], backend: str,
            params: Mapping[str, Any]) -> dict[int, Frame]:
    """Run a detector on every image of the bag, matching the detections to the ground truth."""
    from zone_group_ros.detection.factory import make_detector
    from zone_group_ros.sensors.images import decode_compressed, decode_raw

    detector = make_detector(backend, **dict(params))
    frames: dict[int, Frame] = {}
    for message in reader.messages([topic]):
        msg: Any = reader.deserialize(message)
        n = number[message.timestamp]
        try:
            if topic == TOPIC_COMPRESSED:
                image = decode_compressed(msg.data, msg.format)
            else:
                image = decode_raw(msg.data, msg.encoding, int(msg.width), int(msg.height), int(msg.step),
                                   bool(msg.is_bigendian))
        except ImageDecodeError as exc:
            raise DatasetError(f'{reader.path}: frame {n}: {exc}') from None
        detected = Frame(n, list(detector.detect(image)), int(image.shape[1]), int(image.shape[0]))
        frames[n] = match_to_truth(detected, truth.get(n))
    return frames
