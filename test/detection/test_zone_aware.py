"""Tests of zone_group_ros.detection.zone_aware: the zone_hog backend (bands around the far line, merged by NMS)."""

from __future__ import annotations

import math
from functools import cache

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.datasets.synth import iter_frame_images
from zone_group_ros.datasets.synth_scene import SynthConfig, simulate
from zone_group_ros.detection.base import BACKENDS, DEFAULT_BACKEND, DEFAULT_SCORE_THRESHOLDS, LIVE_SETTINGS
from zone_group_ros.detection.factory import make_detector
from zone_group_ros.detection.parameters import DETECTOR_PARAMETERS, detector_arguments
from zone_group_ros.detection.zone_aware import ZoneHOGDetector
from zone_group_ros.errors import ConfigError
from zone_group_ros.evaluation.detection import match_detections
from zone_group_ros.settings.spec import validate
from zone_group_ros.types import Box


@cache
def demo_frame() -> tuple[np.ndarray, tuple[Box, ...]]:
    """Frame 1 of the demo's scene (seed 0, 960x540) and its fully visible people."""
    scene = simulate(SynthConfig(frames=1, width=960, height=540, seed=0))
    _, image = next(iter_frame_images(scene))
    people = tuple(p.box for p in scene.annotations()[1].pedestrians if p.visibility >= 0.9)
    return image.copy(), people


def test_default_backend_is_zone_hog() -> None:
    assert DEFAULT_BACKEND == 'zone_hog' and DEFAULT_BACKEND in BACKENDS
    assert isinstance(make_detector(), ZoneHOGDetector)
    assert DEFAULT_SCORE_THRESHOLDS['zone_hog'] == 0.3
    assert LIVE_SETTINGS['zone_hog'] == ('score_threshold', 'max_detections', 'classes')


def test_finds_the_small_far_people_plain_hog_misses() -> None:
    image, people = demo_frame()
    small = [b for b in people if b.h < 90]  # under the 64x128 window's ~96 px person
    assert len(small) >= 3
    zone = [p.box for p in make_detector('zone_hog').detect(image)]
    plain = [p.box for p in make_detector('hog').detect(image)]
    found_zone = match_detections(zone, small).tp
    found_plain = match_detections(plain, small).tp
    assert found_zone >= found_plain + 2, (found_zone, found_plain, len(small))
    assert found_zone >= 0.6 * len(small)


def test_nothing_above_the_bands_is_looked_at() -> None:
    image, _ = demo_frame()
    assert max(p.above for p in make_detector('zone_hog').passes) == 0.5  # the near pass: from the top by default
    detector = make_detector('zone_hog', near_above=0.08)
    top = max(p.above for p in detector.passes)
    assert top == pytest.approx(0.08)
    # everything above the topmost band blanked: the same detections (the detector never read those rows)
    blanked = image.copy()
    blanked[:round((0.5 - top) * 540) - 1] = 0
    assert [p.box for p in detector.detect(blanked)] == [p.box for p in detector.detect(image)]
    # a far line lower in the image moves the bands: people standing above it are not found
    low = make_detector('zone_hog', far_line=0.8, near_above=0.08).detect(image)
    assert all(p.box.y >= (0.8 - top) * 540 - 1 for p in low)


def test_wide_frames_run_at_work_width_and_boxes_come_back_in_their_pixels() -> None:
    image, _ = demo_frame()
    detector = make_detector('zone_hog')
    small = detector.detect(image)
    big = detector.detect(cv2.resize(image, (1920, 1080), interpolation=cv2.INTER_LINEAR))
    assert small and big
    matched = match_detections([Box(p.box.x / 2, p.box.y / 2, p.box.w / 2, p.box.h / 2) for p in big],
                               [p.box for p in small], iou=0.7)
    assert matched.tp >= 0.8 * len(small)


def test_no_daimler_pass_and_live_threshold() -> None:
    image, _ = demo_frame()
    without = make_detector('zone_hog', small_upscale=0.0)
    assert [p.model for p in without.passes] == ['default', 'default']
    with_all = make_detector('zone_hog')
    assert [p.model for p in with_all.passes] == ['default', 'default', 'daimler']
    with_all.configure(score_threshold=0.0)
    everything = with_all.detect(image)
    with_all.configure(score_threshold=1.0)
    strict = with_all.detect(image)
    assert 0 < len(strict) < len(everything) and all(p.score >= 1.0 for p in strict)
    with pytest.raises(ConfigError, match=r"^detector backend 'zone_hog' cannot change far_line once built"):
        with_all.configure(far_line=0.4)


@pytest.mark.parametrize(('kwargs', 'message'), [
    ({'far_line': 1.0}, r'^far_line must be in \[0, 1\), got 1.0$'),
    ({'work_width': -1}, r'^work_width must be an integer >= 0, got -1$'),
    ({'near_above': math.nan}, r'^near_above must be in \[0, 1\], got nan$'),
    ({'band': (0.1, -0.2)}, r'^band must be \(above, below\) fractions of the image height with -above < below, '
                            r'each in \[-1, 1\], got \[0.1, -0.2\]$'),
    ({'band_upscale': math.inf}, r'^band_upscale must be > 0 and finite, got inf$'),
    ({'small_upscale': -1.0}, r'^small_upscale must be >= 0 and finite \(0: no Daimler pass\), got -1.0$'),
    ({'small_offset': math.nan}, r'^small_offset must be finite, got nan$'),
    ({'scale': 1.0}, r'^scale must be > 1, got 1.0$'),
    ({'nms_iou': 0.0}, r'^nms_iou must be in \(0, 1\], got 0.0$'),
])
def test_bad_settings_are_refused(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        ZoneHOGDetector(**kwargs)  # type: ignore[arg-type]


def test_node_parameters_reach_the_backend() -> None:
    values = validate(DETECTOR_PARAMETERS, {**DETECTOR_PARAMETERS.ros_defaults(), 'backend': 'zone_hog',
                                            'zone_far_line': 0.4, 'zone_band': [0.02, 0.1],
                                            'zone_small_upscale': 0.0, 'hog_scale': 1.1})
    args = detector_arguments('zone_hog', values)
    assert (args['far_line'], args['band'], args['small_upscale'], args['scale']) == (0.4, (0.02, 0.1), 0.0, 1.1)
    detector = make_detector('zone_hog', **args)
    assert isinstance(detector, ZoneHOGDetector)
    assert [(p.above, p.below) for p in detector.passes] == [(0.5, 1.0), (0.02, 0.1)]
    with pytest.raises(ConfigError, match=r'zone_band must span some rows \(above \+ below > 0\), got \[0.1, -0.1\]'):
        validate(DETECTOR_PARAMETERS, {'zone_band': [0.1, -0.1]})


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 200), st.integers(1, 200), st.floats(0.0, 0.99), st.integers(0, 255))
def test_any_image_size_gives_clipped_boxes(width: int, height: int, far_line: float, grey: int) -> None:
    image = np.full((height, width, 3), grey, np.uint8)
    image[::7] = 255 - grey  # some edges for the gradients
    for p in make_detector('zone_hog', far_line=far_line, score_threshold=-10.0).detect(image):
        assert p.box.x >= 0 and p.box.x + p.box.w <= width + 1e-9
        assert p.box.y >= 0 and p.box.y + p.box.h <= height + 1e-9
