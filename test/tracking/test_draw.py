"""Tests of zone_group_ros.tracking.draw: pixels land where the boxes and the foot line are."""

from __future__ import annotations

import numpy as np
import pytest

from zone_group_ros.errors import ConfigError
from zone_group_ros.tracking.draw import (
    FOOT_LINE_COLOR,
    PEDESTRIAN_COLOR,
    color_for,
    draw_groups,
    foot_line_y,
    group_label,
)
from zone_group_ros.tracking.group_tracker import GroupSource, TrackedGroup
from zone_group_ros.types import Box, Group, Pedestrian


def test_group_label_and_color() -> None:
    grp = Group(12, Box(0, 0, 5, 5), (1, 2, 3), zone=1)
    assert group_label(grp) == '#12 z1 n3'
    assert group_label(grp, GroupSource.DETECTED) == '#12 z1 n3 D'
    assert group_label(grp, GroupSource.TRACKED) == '#12 z1 n3 T'
    assert color_for(12) == color_for(2)


def test_foot_line_y() -> None:
    assert foot_line_y(540, 0.4) == 216
    with pytest.raises(ConfigError, match=r'horizon_ratio must be in \[0, 1\], got 1.5'):
        foot_line_y(540, 1.5)


def test_draw_groups_marks_boxes_and_foot_line_and_leaves_input_alone() -> None:
    image = np.zeros((200, 300, 3), np.uint8)
    tracked = TrackedGroup(Group(3, Box(100, 80, 50, 100), (1, 2), 0), GroupSource.TRACKED, 4, 0.4, (1.0, 0.0))
    out = draw_groups(image, [tracked, Group(4, Box(10, 150, 20, 30), (5,), 1)], horizon_ratio=0.25,
                      pedestrians=[Pedestrian(9, Box(200, 100, 20, 40))], lost_ids=[7], caption='z-dbscan')
    assert image.max() == 0
    assert out.shape == image.shape
    # bottom edge of group 3's box (y = 180), at a column away from the label
    assert tuple(int(v) for v in out[180, 130]) == color_for(3)
    assert tuple(int(v) for v in out[150 + 30, 20]) == color_for(4)
    assert tuple(int(v) for v in out[50, 290]) == FOOT_LINE_COLOR  # y = 0.25 * 200
    assert tuple(int(v) for v in out[120, 200]) == PEDESTRIAN_COLOR
    assert out[5:25, 0:120].any()  # caption and lost ids


def test_draw_groups_rejects_a_grey_image() -> None:
    with pytest.raises(ConfigError, match=r'expected an \(H, W, 3\) uint8 image, got shape \(4, 4\)'):
        draw_groups(np.zeros((4, 4), np.uint8), [])
