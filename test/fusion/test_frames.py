"""The transform buffer: chain lookups through the tree, jumps held back, unknown frames named."""

from __future__ import annotations

import math

import numpy as np
import pytest

from zone_group_ros.fusion.frames import TransformBuffer, TransformLookupError
from zone_group_ros.geometry.transform import RigidTransform, optical_transform


def _odom(x: float, yaw: float = 0.0) -> RigidTransform:
    return RigidTransform.from_quaternion('odom', 'base_link', [x, 0.0, 0.0], [0, 0, math.sin(yaw / 2), math.cos(yaw / 2)])


def test_lookup_between_siblings_and_through_the_root() -> None:
    buf = TransformBuffer()
    cam1 = optical_transform('base_link', 'cam1', 1.0, 0.0, 1.5, 0.3)
    cam2 = optical_transform('base_link', 'cam2', 1.0, -0.5, 1.4, -0.7)
    buf.add(cam1, static=True)
    buf.add(cam2, static=True)
    buf.add(_odom(5.0, 0.4))
    p = np.array([[0.3, 1.5, 10.0]])
    np.testing.assert_allclose(buf.lookup('base_link', 'cam1').apply(p), cam1.apply(p))
    np.testing.assert_allclose(buf.lookup('cam2', 'cam1').apply(p), cam2.inverse().apply(cam1.apply(p)), atol=1e-12)
    np.testing.assert_allclose(buf.lookup('odom', 'cam1').apply(p), _odom(5.0, 0.4).apply(cam1.apply(p)), atol=1e-9)
    np.testing.assert_allclose(buf.lookup('cam1', 'odom').apply(buf.lookup('odom', 'cam1').apply(p)), p, atol=1e-9)
    assert buf.lookup('cam1', 'cam1').apply(p) == pytest.approx(p)


def test_unknown_frame_is_named() -> None:
    buf = TransformBuffer()
    buf.add(optical_transform('base_link', 'cam1', 1.0, 0.0, 1.5, 0.3), static=True)
    with pytest.raises(TransformLookupError, match=r"no transform from 'cam9' to 'base_link' .*base_link, cam1"):
        buf.lookup('base_link', 'cam9')


def test_a_jump_is_held_back_until_confirmed() -> None:
    buf = TransformBuffer(max_jump_m=0.5)
    assert buf.add(_odom(0.0)) is None
    assert buf.add(_odom(0.2)) is None
    warning = buf.add(_odom(9.0))
    assert warning is not None and 'jumped by 8.80 m' in warning and buf.jumps == 1
    assert buf.lookup('odom', 'base_link').translation[0] == pytest.approx(0.2)  # the jump is not used
    assert buf.add(_odom(9.1)) is None  # confirmed by the next one
    assert buf.lookup('odom', 'base_link').translation[0] == pytest.approx(9.1)
    assert buf.jumps == 1


def test_a_rotation_jump_counts_and_static_replaces() -> None:
    buf = TransformBuffer(max_jump_deg=10.0)
    buf.add(_odom(0.0, 0.0))
    assert buf.add(_odom(0.0, math.radians(30))) is not None
    buf.add(optical_transform('base_link', 'cam1', 1.0, 0.0, 1.5, 0.0), static=True)
    assert buf.add(optical_transform('base_link', 'cam1', 3.0, 0.0, 1.5, 1.0), static=True) is None
    assert buf.lookup('base_link', 'cam1').translation[0] == pytest.approx(3.0)
