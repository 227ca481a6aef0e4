"""The fused block of the two-camera demo: reports, duplicates, coverage, ground error against the truth."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from zone_group_ros.bags.typestore import make_typestore
from zone_group_ros.bags.writer import BagWriter
from zone_group_ros.evaluation.fusion import fused_summary, true_groups

_P = SimpleNamespace


def _views() -> dict[str, object]:
    # world X right, Z forward: group 1 at (0, 10) +-0.5, group 2 at (4, 8); group 3 only on frame 2
    f1 = [_P(id=1, group_id=1, x=-0.5, z=10.0), _P(id=2, group_id=1, x=0.5, z=10.0), _P(id=3, group_id=2, x=4.0, z=8.0)]
    f2 = [*f1, _P(id=4, group_id=3, x=-6.0, z=20.0)]
    return {'/cam1': _P(frames={1: f1, 2: f2}), '/cam2': _P(frames={1: f1[2:], 2: f1[2:]})}


def _default(store: Any, name: str) -> Any:
    """A rosbags message of type ``name`` with every field at its default (rosbags' classes take all fields)."""
    from rosbags.interfaces import Nodetype

    values = {}
    for field, (kind, spec) in store.fielddefs[name][1]:
        if kind == Nodetype.NAME:
            values[field] = _default(store, spec)
        elif kind == Nodetype.BASE:
            values[field] = {'string': '', 'bool': False}.get(spec[0], 0.0 if spec[0].startswith('float') else 0)
        else:  # sequences: empty; of numbers a numpy array (the messages used here have no fixed-size arrays)
            inner_kind, inner = spec[0]
            numeric = inner_kind == Nodetype.BASE and inner[0] != 'string'
            values[field] = np.array([], dtype=np.dtype(inner[0])) if numeric else []
    return store.types[name](**values)


def _write(path: Path, topics: dict[str, dict[int, list[tuple[float, float]]]]) -> None:
    store = make_typestore()
    with BagWriter(path, typestore=store) as bag:
        for topic, frames in topics.items():
            bag.add_topic(topic, 'zone_group_msgs/msg/GroupArray')
            for frame, points in frames.items():
                msg = _default(store, 'zone_group_msgs/msg/GroupArray')
                msg.ground_frame_id = msg.header.frame_id = 'base_link'
                msg.header.stamp.nanosec = (frame - 1) * 100_000_000
                for i, (x, y) in enumerate(points):
                    g = _default(store, 'zone_group_msgs/msg/Group')
                    g.id, g.ground.valid = i, True
                    g.ground.position.x, g.ground.position.y = x, y
                    msg.groups.append(g)
                bag.write_message(topic, (frame - 1) * 100_000_000, msg)


def test_true_groups_in_base_link() -> None:
    truth = true_groups(_views(), 1)
    np.testing.assert_allclose(truth[1], [10.0, 0.0])
    np.testing.assert_allclose(truth[2], [8.0, -4.0])


def test_fused_scores(tmp_path: Path) -> None:
    _write(tmp_path / 'bag', {
        # frame 1: group 1 off by 0.3 m, group 2 twice (a duplicate); frame 2: group 1 exact, group 2 missed,
        # one report far from every group
        '/pedestrian_groups_fused': {1: [(10.3, 0.0), (8.0, -4.0), (8.2, -4.0)], 2: [(10.0, 0.0), (30.0, 9.0)]},
        '/cam1/pedestrian_groups': {1: [(10.0, 0.0)], 2: [(10.0, 0.0), (20.0, 6.0)]},
        '/cam2/pedestrian_groups': {1: [(8.0, -4.0)], 2: [(8.0, -4.0)]},
    })
    out = fused_summary(tmp_path / 'bag', _views(), {'/cam1': _P(child='c1'), '/cam2': _P(child='c2')}, 10.0)
    # seen by the cameras: frame 1 groups 1, 2; frame 2 groups 1, 2, 3 -> 5; fused reports 1, 2 | 1 -> 3
    assert out['true_groups_seen'] == 5 and out['coverage'] == pytest.approx(3 / 5)
    assert out['duplicate_rate'] == pytest.approx(1 / 5)
    assert out['coverage_in_view'] == pytest.approx(3 / 5)
    assert out['ground_error_median_m'] == pytest.approx(0.0)  # errors 0.3, 0, 0
    assert out['unmatched_rate'] == pytest.approx(1 / 5) and out['groups_per_step'] == pytest.approx(2.5)
    assert out['frame_id'] == 'base_link' and out['steps'] == 2
