"""The group tracker and the image decoder on bad input (issue 13) and under overload (issue 10), ROS-free.

Real OpenCV trackers where the bug was OpenCV's (cv2.error on tiny boxes and images), fakes elsewhere.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from zone_group_ros.errors import ConfigError, ImageDecodeError, TrackingError
from zone_group_ros.sensors.images import (
    decode_compressed,
    decode_compressed_reduced,
    encode_compressed,
    jpeg_size,
    reduction_for_scale,
)
from zone_group_ros.tracking.group_tracker import GroupSource, GroupTracker, TrackingConfig
from zone_group_ros.types import Box, Group, Pedestrian


def paper_config(**changes: object) -> TrackingConfig:
    """The paper's tracker settings (csrt at full scale, serial, 30 buffered frames) with ``changes``: what these
    tests were written against; TrackingConfig's own defaults are the tracker node's (flow, 0.5, ...)."""
    return TrackingConfig(**{'backend': 'csrt', 'scale': 1.0, 'threads': 1, 'buffer_size': 30,  # type: ignore[arg-type]
                             **changes})

W, H = 320, 240


def textured(w: int = W, h: int = H, shift: int = 0) -> np.ndarray:
    img = np.random.default_rng(0).integers(0, 255, (h, w, 3)).astype(np.uint8)
    return np.ascontiguousarray(np.roll(cv2.GaussianBlur(img, (5, 5), 1.5), shift, axis=1))


class Mover:
    """A fake visual tracker that moves its box 2 work pixels right per update."""

    def __init__(self) -> None:
        self.box = Box(0, 0, 1, 1)

    def init(self, image: np.ndarray, box: Box) -> None:
        self.box = box

    def update(self, image: np.ndarray) -> Box | None:
        self.box = Box(self.box.x + 2, self.box.y, self.box.w, self.box.h)
        return self.box


def movers(backend: str, scale: float) -> Mover:
    return Mover()


@pytest.mark.parametrize('backend', ['csrt', 'kcf'])
@pytest.mark.parametrize('box', [Box(319.5, 10, 40, 40), Box(400, 10, 40, 40), Box(-50, -50, 49.5, 30),
                                 Box(10, 239.2, 30, 30)])
def test_a_keyframe_group_with_under_a_pixel_inside_is_skipped_not_a_cv2_error(backend: str, box: Box) -> None:
    with GroupTracker(paper_config(backend=backend, keyframe_interval=0, scale=0.5)) as tracker:
        tracker.on_frame(1.0, textured())
        tracker.on_keyframe_groups(1.0, [Group(0, box, (0,), 0), Group(1, Box(50, 50, 60, 80), (1,), 0)])
        assert tracker.stats.groups_skipped == 1
        nxt = tracker.on_frame(1.1, textured(shift=2))
        assert len(nxt) == 1 and len(nxt[0].groups) == 1
        assert nxt[0].groups[0].group.box.iou(Box(52, 50, 60, 80)) > 0.7


@pytest.mark.parametrize('backend', ['csrt', 'kcf'])
def test_a_1x1_image_while_tracked_loses_the_group_and_goes_on(backend: str) -> None:
    with GroupTracker(paper_config(backend=backend, keyframe_interval=0, scale=0.5)) as tracker:
        tracker.on_frame(1.0, textured())
        tracker.on_keyframe_groups(1.0, [Group(0, Box(50, 50, 60, 80), (0,), 0)])
        out = tracker.on_frame(1.1, np.zeros((1, 1, 3), np.uint8))
        assert len(out) == 1 and out[0].image_width == 1
        assert all(tg.group.box.x2 <= 1 and tg.group.box.y2 <= 1 for tg in out[0].groups)
        assert len(tracker.on_frame(1.2, textured())) == 1


def test_a_nan_member_box_in_track_individuals_falls_back_to_the_group_box() -> None:
    with GroupTracker(paper_config(backend='kcf', keyframe_interval=0, track_individuals=True), movers) as tracker:
        tracker.on_frame(1.0, textured())
        peds = [Pedestrian(0, Box(math.nan, 50, 20, 60)), Pedestrian(1, Box(80, 50, math.inf, 60))]
        tracker.on_keyframe_groups(1.0, [Group(0, Box(50, 50, 60, 80), (0, 1), 0)], pedestrians=peds)
        out = tracker.on_frame(1.1, textured())
        assert [tg.group.box for tg in out[0].groups] == [Box(52, 50, 60, 80)]


def test_nan_and_inf_settings_are_refused() -> None:
    for field in ('scale', 'min_match_score', 'member_weight', 'velocity_smoothing'):
        for bad in (math.nan, math.inf, -math.inf):
            with pytest.raises(ConfigError, match=field):
                paper_config(**{field: bad}).validate()
    with pytest.raises(ConfigError, match='catchup_frames'):
        paper_config(catchup_frames=-1).validate()


def test_a_jump_back_in_time_is_refused_until_reset_then_tracking_starts_afresh() -> None:
    with GroupTracker(paper_config(keyframe_interval=0), movers) as tracker:
        tracker.on_frame(2147483647.0, textured())
        with pytest.raises(TrackingError, match='not after'):
            tracker.on_frame(5.0, textured())
        tracker.on_keyframe_groups(2147483647.0, [Group(0, Box(50, 50, 60, 80), (0,), 0)])
        assert tracker.reset() == []
        assert tracker.track_ids == [] and tracker.stats.time_resets == 1
        out = tracker.on_frame(5.0, textured())
        assert len(out) == 1 and out[0].groups == ()
        tracker.on_keyframe_groups(5.0, [Group(0, Box(50, 50, 60, 80), (0,), 0)])
        assert [tg.group.id for tg in tracker.on_frame(5.1, textured())[0].groups] == [1]  # ids are not reused


def test_reset_releases_the_frames_held_for_a_keyframe() -> None:
    with GroupTracker(paper_config(keyframe_interval=5), movers) as tracker:
        for i in range(3):
            assert tracker.on_frame(10.0 + i, textured()) == []  # held for keyframe 0's groups
        assert [f.stamp for f in tracker.reset()] == [10.0, 11.0, 12.0]


def test_coasted_frames_carry_the_last_boxes_without_an_image_and_count() -> None:
    with GroupTracker(paper_config(keyframe_interval=10), movers) as tracker:
        tracker.on_frame(0.0, textured())
        out = tracker.on_keyframe_groups(0.0, [Group(0, Box(50, 50, 60, 80), (0,), 0)])
        assert out[0].groups[0].source == GroupSource.DETECTED
        tracked = tracker.on_frame(0.1, textured())[0]
        coasted = tracker.on_frame(0.2, None, size=(W, H), coast=True)[0]
        assert tracked.groups[0].source == GroupSource.TRACKED
        assert coasted.groups[0].source == GroupSource.COASTED
        assert coasted.groups[0].group.box == tracked.groups[0].group.box
        assert (coasted.image_width, coasted.image_height) == (W, H)
        assert tracker.stats.coasted_frames == 1
        with pytest.raises(TrackingError):
            tracker.on_frame(0.3, None, coast=False, size=(W, H))  # no image: must be coasted


def test_a_keyframe_is_never_coasted_without_its_image() -> None:
    with GroupTracker(paper_config(keyframe_interval=2), movers) as tracker:
        assert tracker.next_is_keyframe
        with pytest.raises(TrackingError):
            tracker.on_frame(0.0, None, size=(W, H), coast=True)


def test_late_groups_re_track_at_most_catchup_frames_of_the_published_ones() -> None:
    updates: list[int] = []

    class Counting(Mover):
        def update(self, image: np.ndarray) -> Box | None:
            updates.append(1)
            return super().update(image)

    cfg = paper_config(keyframe_interval=0, catchup_frames=3, buffer_size=60)
    with GroupTracker(cfg, lambda b, s: Counting()) as tracker:
        for i in range(41):
            assert len(tracker.on_frame(float(i), textured())) == 1  # published at once (no tracks yet)
        out = tracker.on_keyframe_groups(0.0, [Group(0, Box(50, 50, 60, 80), (0,), 0)])
        assert out == [] and len(updates) == 3  # 40 frames after the keyframe, 3 re-tracked
        nxt = tracker.on_frame(41.0, textured())[0]
        assert nxt.groups[0].group.box.x == 50 + 2 * 4


def test_images_decoded_at_the_tracking_scale_keep_box_coordinates() -> None:
    with GroupTracker(paper_config(keyframe_interval=0, scale=0.5), movers) as tracker:
        tracker.on_frame(0.0, textured(W // 2, H // 2), size=(W, H))
        tracker.on_keyframe_groups(0.0, [Group(0, Box(50, 50, 60, 80), (0,), 0)])
        out = tracker.on_frame(0.1, textured(W // 2, H // 2), size=(W, H))[0]
        assert (out.image_width, out.image_height) == (W, H)
        assert out.groups[0].group.box == Box(54, 50, 60, 80)  # 2 work pixels at scale 0.5 = 4 image pixels


def _patch_jpeg_size(data: bytes, width: int, height: int) -> bytes:
    buf = bytearray(data)
    i = 2
    while not (0xC0 <= buf[i + 1] <= 0xCF and buf[i + 1] not in (0xC4, 0xC8, 0xCC)):
        i += 2 + ((buf[i + 2] << 8) | buf[i + 3])
    buf[i + 5:i + 9] = bytes([height >> 8, height & 255, width >> 8, width & 255])
    return bytes(buf)


def test_a_jpeg_declaring_65000x65000_is_an_image_decode_error() -> None:
    jpeg = encode_compressed(textured(), 'jpeg')
    huge = _patch_jpeg_size(jpeg, 65000, 65000)
    assert jpeg_size(huge) == (65000, 65000)
    for decode in (lambda d: decode_compressed(d, 'jpeg'), lambda d: decode_compressed_reduced(d, 'jpeg', 2)):
        with pytest.raises(ImageDecodeError, match='65000x65000'):
            decode(huge)
    with pytest.raises(ImageDecodeError):
        decode_compressed(_patch_jpeg_size(jpeg, 0, 10), 'jpeg')


def test_reduced_jpeg_decode_gives_the_scaled_image_and_the_full_size() -> None:
    img = textured()
    jpeg = encode_compressed(img, 'jpeg', quality=95)
    assert jpeg_size(jpeg) == (W, H) and jpeg_size(encode_compressed(img, 'png')) is None
    assert [reduction_for_scale(s) for s in (1.0, 0.6, 0.5, 0.3, 0.25, 0.1)] == [1, 1, 2, 2, 4, 8]
    small, size = decode_compressed_reduced(jpeg, 'jpeg', 2)
    assert small.shape == (H // 2, W // 2, 3) and size == (W, H)
    ref = cv2.resize(img, (W // 2, H // 2), interpolation=cv2.INTER_AREA).astype(float)
    assert np.abs(small.astype(float) - ref).mean() < 8
    full, size = decode_compressed_reduced(encode_compressed(img, 'png'), 'png', 2)  # PNG: full size
    assert full.shape == (H, W, 3) and size == (W, H)
