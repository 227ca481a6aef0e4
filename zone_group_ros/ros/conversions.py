"""The one place where core types and ROS messages are converted into each other.

Validation of what arrives over the wire (NaN, non-positive sizes) is the core's job
(``zone_group_ros.grouping.filtering`` and the other stages); these functions only copy fields.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import CompressedImage, Image
from std_msgs.msg import Header
from zone_group_msgs.msg import Group as GroupMsg
from zone_group_msgs.msg import GroupArray, ImageBox, PedestrianArray
from zone_group_msgs.msg import Pedestrian as PedestrianMsg

from zone_group_ros.sensors.images import check_compressed, check_raw, decode_compressed, decode_raw
from zone_group_ros.types import Box, Frame, Group, Pedestrian


def box_to_msg(box: Box) -> ImageBox:
    """Core box to ImageBox."""
    return ImageBox(x=float(box.x), y=float(box.y), width=float(box.w), height=float(box.h))


def box_from_msg(msg: ImageBox) -> Box:
    """ImageBox to core box."""
    return Box(float(msg.x), float(msg.y), float(msg.width), float(msg.height))


def stamp_to_sec(header: Header) -> float:
    """Header stamp as float seconds."""
    return float(header.stamp.sec) + float(header.stamp.nanosec) * 1e-9


def frame_to_msg(frame: Frame, header: Header) -> PedestrianArray:
    """Core frame to PedestrianArray with the given (source image's) header."""
    msg = PedestrianArray(header=header, image_width=int(frame.image_width), image_height=int(frame.image_height))
    msg.pedestrians = [
        PedestrianMsg(id=int(p.id), box=box_to_msg(p.box), score=float(p.score), class_name=str(p.class_name),
                      visibility=float(p.visibility))
        for p in frame.pedestrians
    ]
    return msg


def tracked_pedestrians_to_msg(frame: Frame, header: Header,
                               tracks: Mapping[int, tuple[int, float, float]]) -> PedestrianArray:
    """A frame's pedestrians with their tracks: ``tracks`` maps the index in ``frame.pedestrians`` to
    (track id, velocity x, velocity y in px/s); the others get track_id -1 and velocity 0."""
    msg = frame_to_msg(frame, header)
    for i, ped in enumerate(msg.pedestrians):
        track_id, vx, vy = tracks.get(i, (-1, 0.0, 0.0))
        ped.track_id, ped.velocity_x, ped.velocity_y = int(track_id), float(vx), float(vy)
    return msg


def frame_from_msg(msg: PedestrianArray, index: int = 0) -> Frame:
    """PedestrianArray to a core frame (no validation)."""
    return Frame(
        index=index,
        pedestrians=[
            Pedestrian(id=int(p.id), box=box_from_msg(p.box), score=float(p.score), class_name=p.class_name,
                       visibility=float(p.visibility))
            for p in msg.pedestrians
        ],
        image_width=int(msg.image_width),
        image_height=int(msg.image_height),
    )


def group_to_msg(group: Group, **extra: Any) -> GroupMsg:
    """Core group to Group message; ``extra`` sets the tracking fields (source, age_frames, velocity_x, ...)."""
    msg = GroupMsg(id=int(group.id), box=box_to_msg(group.box), member_ids=[int(m) for m in group.member_ids],
                   zone=int(group.zone))
    for key, value in extra.items():
        setattr(msg, key, value)
    return msg


def groups_to_msg(groups: Sequence[Group], header: Header, method: str, keyframe: bool,
                  image_width: int = 0, image_height: int = 0, persistent_ids: bool = False) -> GroupArray:
    """Core groups to a GroupArray (all marked SOURCE_DETECTED)."""
    return GroupArray(
        header=header, method=method, keyframe=keyframe, image_width=int(image_width),
        image_height=int(image_height), persistent_ids=bool(persistent_ids),
        groups=[group_to_msg(g, source=GroupMsg.SOURCE_DETECTED) for g in groups],
    )


def groups_from_msg(msg: GroupArray) -> list[Group]:
    """GroupArray to core groups."""
    return [Group(id=int(g.id), box=box_from_msg(g.box), member_ids=tuple(int(m) for m in g.member_ids),
                  zone=int(g.zone)) for g in msg.groups]


def image_from_msg(msg: Image | CompressedImage, scale: float = 1.0) -> NDArray[np.uint8]:
    """sensor_msgs/Image or CompressedImage to an (H, W, 3) uint8 BGR array; a raw image resized by ``scale``
    in the same pass (see ``zone_group_ros.sensors.images.decode_raw``), a compressed one decoded full size.

    Raises
    ------
    zone_group_ros.errors.ImageDecodeError
        When the message cannot be decoded (see ``zone_group_ros.sensors.images``).
    """
    if isinstance(msg, CompressedImage):
        return decode_compressed(msg.data, msg.format)
    return decode_raw(msg.data, msg.encoding, int(msg.width), int(msg.height), int(msg.step),
                      is_bigendian=bool(msg.is_bigendian), scale=scale)


def check_image_msg(msg: Image | CompressedImage) -> tuple[int, int]:
    """Raise what :func:`image_from_msg` would on a bad image, at a fraction of its cost: a raw image's fields are
    checked without converting its pixels, a JPEG by its frame header (``sensors.images.check_compressed``): the
    detector node's frames that are counted but not detected on. Returns the image's (width, height).

    Raises
    ------
    zone_group_ros.errors.ImageDecodeError
        As :func:`image_from_msg`.
    """
    if isinstance(msg, CompressedImage):
        return check_compressed(msg.data, msg.format)
    return check_raw(msg.data, msg.encoding, int(msg.width), int(msg.height), int(msg.step))


def image_to_msg(bgr: NDArray[np.uint8], header: Header) -> Image:
    """(H, W, 3) uint8 BGR array to a bgr8 sensor_msgs/Image with the given header."""
    if bgr.ndim != 3 or bgr.shape[2] != 3 or bgr.dtype != np.uint8:
        raise ValueError(f'expected an (H, W, 3) uint8 BGR array, got shape {bgr.shape} dtype {bgr.dtype}')
    height, width = int(bgr.shape[0]), int(bgr.shape[1])
    msg = Image(header=header, height=height, width=width, encoding='bgr8', is_bigendian=0, step=width * 3)
    msg.data = np.ascontiguousarray(bgr).tobytes()
    return msg


def tracked_frame_to_msg(frame: Any, header: Header) -> GroupArray:
    """A tracker output (``zone_group_ros.tracking.group_tracker.TrackedFrame``) to a GroupArray with the image's header.

    Each group carries its stable id, source (DETECTED on the keyframe, TRACKED otherwise), age and velocity;
    ``lost_group_ids`` lists the groups whose tracker failed on this frame.
    """
    msg = GroupArray(header=header, method=str(frame.method), keyframe=bool(frame.keyframe),
                     image_width=int(frame.image_width), image_height=int(frame.image_height))
    msg.groups = [
        group_to_msg(tg.group, source=int(tg.source), age_frames=int(tg.age_frames), age_sec=float(tg.age_sec),
                     velocity_x=float(tg.velocity[0]), velocity_y=float(tg.velocity[1]))
        for tg in frame.groups
    ]
    msg.lost_group_ids = [int(i) for i in frame.lost_ids]
    return msg


def predicted_pedestrians_to_msg(missed: Any) -> list[PedestrianMsg]:
    """The missed tracks kept by the temporal grouping (``zone_group_ros.grouping.association.Missed``) as
    Pedestrian messages: predicted box, score 0, ``predicted`` set, ``missed_keyframes``, track id and velocity
    (ground unknown)."""
    out = []
    for k, p in enumerate(missed.pedestrians):
        out.append(PedestrianMsg(id=int(p.id), box=box_to_msg(p.box), score=float(p.score),
                                 class_name=p.class_name, visibility=float(p.visibility),
                                 track_id=int(missed.track_ids[k]), velocity_x=float(missed.velocities[k, 0]),
                                 velocity_y=float(missed.velocities[k, 1]), predicted=True,
                                 missed_keyframes=int(missed.missed_keyframes[k])))
    return out


def detections_to_msg(msg: Any, classes: Sequence[str], image_width: int = 0,
                      image_height: int = 0) -> tuple[PedestrianArray, list[str]]:
    """A ``vision_msgs/Detection2DArray`` (any detector's output) to a PedestrianArray with its header, and the
    reasons for every detection left out (one line each, for a counted warning).

    Each detection's hypothesis of a class in ``classes`` (empty: any class) with the highest score gives the
    pedestrian's ``class_name`` (the ``class_id``: a label such as ``person`` or a COCO number as text) and its
    ``score``. The box is ``bbox.center`` (pixels) minus half of ``size_x`` / ``size_y``. A numeric ``id`` is the
    pedestrian's id, else its index. Left out: a detection without a hypothesis, with no class in ``classes``,
    with a non-finite centre, size or score, or with a size that is not positive. The message is duck-typed, so
    this module does not need vision_msgs installed.
    """
    wanted = set(classes)
    out = PedestrianArray(header=msg.header, image_width=int(image_width), image_height=int(image_height))
    problems: list[str] = []
    for index, det in enumerate(msg.detections):
        hypotheses = [(str(r.hypothesis.class_id), float(r.hypothesis.score)) for r in det.results]
        known = [h for h in hypotheses if not wanted or h[0] in wanted]
        if not known:
            named = ', '.join(sorted({c for c, _ in hypotheses})) or 'none'
            problems.append(f'detection {index}: no hypothesis of class {", ".join(sorted(wanted))} (classes: '
                            f'{named})')
            continue
        class_id, score = max(known, key=lambda h: h[1] if np.isfinite(h[1]) else -np.inf)
        cx, cy = float(det.bbox.center.position.x), float(det.bbox.center.position.y)
        w, h = float(det.bbox.size_x), float(det.bbox.size_y)
        if not all(np.isfinite([cx, cy, w, h, score])):
            problems.append(f'detection {index}: non-finite bbox or score (center {cx}, {cy}, size {w} x {h}, '
                            f'score {score})')
            continue
        if w <= 0.0 or h <= 0.0:
            problems.append(f'detection {index}: bbox size must be > 0, got {w} x {h}')
            continue
        ident = str(det.id).strip()
        out.pedestrians.append(PedestrianMsg(
            id=int(ident) if ident.isdigit() and int(ident) < 2**63 else index,
            box=ImageBox(x=cx - w / 2.0, y=cy - h / 2.0, width=w, height=h), score=score, class_name=class_id,
            visibility=1.0, track_id=-1))
    return out, problems


def detection_array_type() -> Any:
    """``vision_msgs.msg.Detection2DArray`` (imported only when asked for: the default input needs no vision_msgs).

    Raises
    ------
    ConfigError
        When vision_msgs is not installed (``make setup`` builds it when no ROS install provides it).
    """
    from zone_group_ros.errors import ConfigError

    try:
        from vision_msgs.msg import Detection2DArray
    except ImportError as exc:
        raise ConfigError(f'input_format vision_msgs needs the vision_msgs package, which is not installed ({exc}); '
                          'install ros-jazzy-vision-msgs or run make setup') from None
    return Detection2DArray
