"""group_frame, the group boxes and GroupingParams (validation and YAML loading)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from zone_group_ros.errors import ConfigError, InvalidBoxError, MissingImageSizeError
from zone_group_ros.grouping.groups import (
    METHODS,
    GroupingParams,
    build_groups,
    group_frame,
)
from zone_group_ros.types import Box, Frame, Group, Pedestrian

REPO = Path(__file__).resolve().parents[2]


def ped(pid: int, foot_x: float, foot_y: float, w: float, **kw: object) -> Pedestrian:
    """A pedestrian whose foot point is (foot_x, foot_y), box w x 2.5w."""
    return Pedestrian(pid, Box(foot_x - w / 2, foot_y - 2.5 * w, w, 2.5 * w), **kw)  # type: ignore[arg-type]


# Fig. 7 situation (see test_clustering): ids 10..16.
FIG7 = Frame(1, [ped(10, 400, 1000, 100), ped(11, 520, 1000, 100), ped(12, 460, 900, 40), ped(13, 1400, 900, 40),
                 ped(14, 1440, 900, 40), ped(15, 1000, 700, 20), ped(16, 1020, 700, 20)], 1920, 1080)


def members(groups: tuple[Group, ...]) -> list[tuple[int, ...]]:
    return [g.member_ids for g in groups]


def test_z_dbscan_separates_what_dbscan_merges() -> None:
    z = group_frame(FIG7, GroupingParams(method='z-dbscan'))
    assert members(z.groups) == [(10, 11), (12,), (13, 14), (15, 16)]
    assert z.zones.tolist() == [0, 0, 1, 1, 1, 2, 2]
    assert z.dividers.tolist() == [800.0, 950.0]
    assert [g.zone for g in z.groups] == [0, 1, 1, 2]
    d = group_frame(FIG7, GroupingParams(method='dbscan'))
    assert members(d.groups) == [(10, 11, 12), (13, 14), (15, 16)]
    assert [g.zone for g in d.groups] == [-1, -1, -1]


def test_group_box_is_the_union_of_members() -> None:
    result = group_frame(FIG7, method='z-dbscan')
    # Members 10 and 11: boxes x 350..450 and 470..570, y 750..1000.
    assert result.groups[0].box == Box(350.0, 750.0, 220.0, 250.0)
    assert result.groups[0].id == 0
    assert result.label_map() == {10: 0, 11: 0, 12: 1, 13: 2, 14: 2, 15: 3, 16: 3}


def test_build_groups_directly() -> None:
    peds = [Pedestrian(1, Box(0, 0, 10, 10)), Pedestrian(2, Box(100, 50, 10, 10)), Pedestrian(3, Box(5, 5, 10, 20))]
    groups = build_groups(peds, np.array([0, 1, 0]), np.array([2, 0, 2]))
    assert groups == (Group(0, Box(0, 0, 15, 25), (1, 3), 2), Group(1, Box(100, 50, 10, 10), (2,), 0))
    assert build_groups([], np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)) == ()


@pytest.mark.parametrize('method', METHODS)
def test_empty_frame_gives_no_groups(method: str) -> None:
    result = group_frame(Frame(1, [], 1920, 1080), method=method)
    assert result.groups == () and result.labels.tolist() == [] and result.pedestrians == ()


@pytest.mark.parametrize('method', METHODS)
def test_one_pedestrian_gives_one_group(method: str) -> None:
    result = group_frame(Frame(1, [ped(5, 300, 900, 50)], 1920, 1080), method=method)
    assert members(result.groups) == [(5,)]
    assert result.groups[0].box == Box(275.0, 775.0, 50.0, 125.0)


@pytest.mark.parametrize('method', METHODS)
def test_duplicate_points_do_not_break_any_method(method: str) -> None:
    frame = Frame(1, [ped(i, 500, 900, 40) for i in range(6)] + [ped(9, 1500, 1000, 60)], 1920, 1080)
    result = group_frame(frame, method=method)
    assert sorted(len(g.member_ids) for g in result.groups)[-1] >= 6 or method in ('kmeans',)
    assert sum(len(g.member_ids) for g in result.groups) == 7
    # The six identical pedestrians always share a group.
    assert len({int(result.labels[i]) for i in range(6)}) == 1


@pytest.mark.parametrize('method', METHODS)
def test_invalid_box_raises_naming_the_row(method: str) -> None:
    frame = Frame(4, [ped(1, 500, 900, 40), Pedestrian(8, Box(1, 2, 3, math.nan))], 1920, 1080)
    with pytest.raises(InvalidBoxError, match=r'^frame 4, row 1 \(id 8\): height is nan$'):
        group_frame(frame, method=method)


def test_filtering_applies_and_can_be_skipped() -> None:
    far = ped(20, 900, 400, 10)  # foot line 400 < 540: far away
    car = ped(21, 1200, 1000, 80, class_name='car')
    frame = Frame(1, [*FIG7.pedestrians, far, car], 1920, 1080)
    assert [p.id for p in group_frame(frame).pedestrians] == list(range(10, 17))
    unfiltered = group_frame(frame, apply_filter=False)
    assert [p.id for p in unfiltered.pedestrians] == [*range(10, 17), 20, 21]


def test_image_size_from_params_when_the_frame_has_none() -> None:
    frame = Frame(1, FIG7.pedestrians, 0, 0)
    with pytest.raises(MissingImageSizeError):
        group_frame(frame)
    assert group_frame(frame, GroupingParams(horizon_ratio=0.0)).labels.tolist() == [0, 0, 1, 2, 2, 3, 3]
    with pytest.raises(MissingImageSizeError, match='grid method needs the image size'):
        group_frame(frame, GroupingParams(method='grid', horizon_ratio=0.0))
    sized = GroupingParams(method='grid', image_width=1920, image_height=1080)
    assert len(group_frame(frame, sized).groups) == 6


def test_unknown_method() -> None:
    with pytest.raises(ConfigError, match=r"method 'optics' is not one of kmeans, dbscan, grid, z-kmeans, z-dbscan"):
        group_frame(FIG7, method='optics')


@pytest.mark.parametrize('changes,message', [
    ({'method': 'zdbscan'}, "^method must be one of kmeans, dbscan, .*, got 'zdbscan'$"),
    ({'eps_ratio': 0.0}, r'^eps_ratio must be in \(0, 1e6\], got 0.0$'),
    ({'eps_ratio': math.nan}, '^eps_ratio must be finite, got nan$'),
    ({'horizon_ratio': 1.0}, r'^horizon_ratio must be in \[0, 1\), got 1.0$'),
    ({'min_visibility': 1.5}, r'^min_visibility must be in \[0, 1\], got 1.5$'),
    ({'kmeans_k_min': 0}, '^kmeans_k_min must be >= 1, got 0$'),
    ({'kmeans_k_min': 6, 'kmeans_k_max': 5}, r'^kmeans_k_max \(5\) must not be below kmeans_k_min \(6\)$'),
    ({'zone_kmeans_k_max': 0}, '^zone_kmeans_k_max must be >= 1, got 0$'),
    ({'zone_kmeans_k_max': 1, 'zone_kmeans_k_min': 2},
     r'^zone_kmeans_k_max \(1\) must not be below zone_kmeans_k_min \(2\)$'),
    ({'grid_rows': 0}, '^grid_rows must be >= 1, got 0$'),
    ({'fixed_zone_dividers': (0.5, 1.2)}, r'^fixed_zone_dividers\[1\] must be in \(0, 1\), got 1.2$'),
    ({'fixed_zone_dividers': ()}, '^fixed_zone_dividers must not be empty while min_zone_dividers > 0$'),
    ({'fixed_zone_dividers': ('a',)}, r"^fixed_zone_dividers\[0\] must be a number, got 'a'$"),
    ({'image_height': -1}, r'^image_height must be in \[0, 4294967295\], got -1$'),
    ({'zone_gap_ratio': -0.1}, r'^zone_gap_ratio must be in \[0, 1e6\], got -0.1$'),
    ({'track_ids': 'guess'}, "^track_ids must be one of associate, given, got 'guess'$"),
    ({'assoc_gate': 0.0}, r'^assoc_gate must be > 0, got 0.0$'),
])
def test_params_validation(changes: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        GroupingParams(**changes)  # type: ignore[arg-type]


def test_params_from_mapping_types_and_unknown_names() -> None:
    params = GroupingParams.from_mapping({'method': 'grid', 'eps_ratio': 2, 'pedestrian_classes': ['Pedestrian'],
                                          'fixed_zone_dividers': [0.5, 0.75]})
    assert params.eps_ratio == 2.0 and isinstance(params.eps_ratio, float)
    assert params.pedestrian_classes == ('Pedestrian',)
    assert params.fixed_zone_dividers == (0.5, 0.75)
    with pytest.raises(ConfigError, match=r'unknown grouping parameter\(s\): eps, k_max'):
        GroupingParams.from_mapping({'eps': 1.0, 'k_max': 3})
    with pytest.raises(ConfigError, match=r"grid_rows must be an integer, got 2.5"):
        GroupingParams.from_mapping({'grid_rows': 2.5})
    with pytest.raises(ConfigError, match="require_consider must be a boolean, got 'yes'"):
        GroupingParams.from_mapping({'require_consider': 'yes'})
    with pytest.raises(ConfigError, match="eps_ratio must be a number, got True"):
        GroupingParams.from_mapping({'eps_ratio': True})
    with pytest.raises(ConfigError, match="pedestrian_classes must be a list, got 'person'"):
        GroupingParams.from_mapping({'pedestrian_classes': 'person'})


def test_to_dict_round_trips() -> None:
    params = GroupingParams(method='grid', grid_columns=6, grid_rows=4)
    assert GroupingParams.from_mapping(params.to_dict()) == params
    assert params.to_dict()['fixed_zone_dividers'] == [0.6, 0.7, 0.85]


def test_from_yaml(tmp_path: Path) -> None:
    path = tmp_path / 'p.yaml'
    path.write_text('/grouping_node:\n  ros__parameters:\n    method: kmeans\n    kmeans_k_max: 6\n'
                    '/tracker_node:\n  ros__parameters:\n    anything: 1\n', encoding='utf-8')
    params = GroupingParams.from_yaml(path)
    assert (params.method, params.kmeans_k_max, params.kmeans_k_min) == ('kmeans', 6, 4)
    other = tmp_path / 'other.yaml'
    other.write_text('/tracker_node:\n  ros__parameters:\n    a: 1\n', encoding='utf-8')
    assert GroupingParams.from_yaml(other) == GroupingParams()
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/grouping_node:\n  ros__parameters:\n    eps_ratio: -1.0\n', encoding='utf-8')
    with pytest.raises(ConfigError, match=r'bad.yaml: eps_ratio must be in \(0, 1e6\], got -1.0'):
        GroupingParams.from_yaml(bad)
    with pytest.raises(ConfigError, match='cannot read parameter file'):
        GroupingParams.from_yaml(tmp_path / 'missing.yaml')


@pytest.mark.parametrize('name,method,columns,rows,classes', [
    ('mot17.yaml', 'z-dbscan', 4, 7, ('1', '-1', 'person')),
    ('kitti.yaml', 'z-dbscan', 6, 4, ('Pedestrian', 'person')),
    ('synthetic.yaml', 'temporal', 4, 7, ('person', '1')),
])
def test_shipped_configs(name: str, method: str, columns: int, rows: int, classes: tuple[str, ...]) -> None:
    params = GroupingParams.from_yaml(REPO / 'config' / name)
    assert (params.method, params.grid_columns, params.grid_rows) == (method, columns, rows)
    assert params.pedestrian_classes == classes
    assert params.horizon_ratio == 0.5


def test_mot17_02_first_frame_kmeans_elbow_is_six_as_in_the_paper() -> None:
    from conftest import shared_data

    from zone_group_ros.datasets.mot import read_mot_boxes
    from zone_group_ros.grouping.clustering import elbow_index, kmeans_sse_curve
    from zone_group_ros.grouping.groups import foot_points

    gt = shared_data('mot17', 'MOT17-02-FRCNN', 'gt', 'gt.txt')
    params = GroupingParams.from_yaml(REPO / 'config' / 'mot17.yaml')
    frame = read_mot_boxes(gt, 1920, 1080)[1]
    result = group_frame(frame, params, method='kmeans')
    assert len(result.pedestrians) == 17
    # Paper, Section V.F and Fig. 10: window k = 4..8 on the first MOT17-02 frame, elbow at k = 6.
    ks, sse, _ = kmeans_sse_curve(foot_points(result.pedestrians), 4, 8)
    assert ks[elbow_index(sse)] == 6
    assert len(result.groups) == 6
