"""Groups of several cameras merged on the vehicle's ground, fused ids kept, steps gathered."""

from __future__ import annotations

import numpy as np
import pytest

from zone_group_ros.errors import ConfigError
from zone_group_ros.fusion.fuse import CameraGroup, FusionParams, GroupFuser, merge
from zone_group_ros.fusion.steps import StepCollector


def _g(camera: str, gid: int, x: float, y: float, members: int = 2, weight: float = 1.0) -> CameraGroup:
    return CameraGroup(camera, gid, np.array([x, y, 0.0]), members=members, weight=weight)


def test_the_same_group_of_two_cameras_merges_and_others_do_not() -> None:
    groups = [_g('/cam1', 0, 10.0, 0.0), _g('/cam1', 1, 10.0, 3.0), _g('/cam2', 7, 10.4, 0.2),
              _g('/cam2', 8, 20.0, -5.0)]
    clusters = merge(groups, ['/cam1', '/cam2'], FusionParams(merge_distance=1.5))
    keys = sorted(sorted(s.key for s in c) for c in clusters)
    assert keys == [[('/cam1', 0), ('/cam2', 7)], [('/cam1', 1)], [('/cam2', 8)]]


def test_uncertain_far_groups_merge_further_apart() -> None:
    far = [CameraGroup('/cam1', 0, np.array([20.0, 0.0, 0.0]), sigma=1.2),
           CameraGroup('/cam2', 1, np.array([22.2, 0.0, 0.0]), sigma=1.2)]
    assert len(merge(far, ['/cam1', '/cam2'], FusionParams(merge_sigmas=1.0))) == 1
    assert len(merge(far, ['/cam1', '/cam2'], FusionParams(merge_sigmas=0.0))) == 2


def test_one_camera_never_merges_its_own_groups() -> None:
    clusters = merge([_g('/cam1', 0, 10.0, 0.0), _g('/cam1', 1, 10.3, 0.0)], ['/cam1'], FusionParams())
    assert len(clusters) == 2


def test_membership_decides_between_two_near_candidates() -> None:
    groups = [_g('/cam1', 0, 10.0, 0.0, members=4), _g('/cam1', 1, 10.0, 1.2, members=1),
              _g('/cam2', 5, 10.0, 0.6, members=1), _g('/cam2', 6, 10.0, 0.6, members=4)]
    clusters = merge(groups, ['/cam1', '/cam2'], FusionParams(merge_distance=1.5, size_weight=1.0))
    pairs = sorted(tuple(sorted(s.key for s in c)) for c in clusters)
    assert pairs == [(('/cam1', 0), ('/cam2', 6)), (('/cam1', 1), ('/cam2', 5))]


def test_fused_position_weights_and_ids_stay() -> None:
    fuser = GroupFuser(['/cam1', '/cam2'])
    first = fuser.fuse([_g('/cam1', 0, 10.0, 0.0), _g('/cam2', 3, 11.0, 0.0, weight=0.25)], 0.0)
    assert len(first) == 1 and first[0].cameras == ['/cam1', '/cam2']
    assert first[0].position[0] == pytest.approx(10.2)  # weight 1 : 0.25
    fid = first[0].id
    # cam2 loses the group, then cam1 does: the id follows the sources, then the ground position
    second = fuser.fuse([_g('/cam1', 0, 10.1, 0.0)], 0.1)
    third = fuser.fuse([_g('/cam2', 9, 10.3, 0.1)], 0.2)
    assert second[0].id == fid and third[0].id == fid and third[0].age_steps == 2
    new = fuser.fuse([_g('/cam1', 4, 30.0, 0.0)], 0.3)
    assert new[0].id != fid


def test_forgotten_after_max_missed_steps() -> None:
    fuser = GroupFuser(['/cam1'], FusionParams(max_missed_steps=1))
    fid = fuser.fuse([_g('/cam1', 0, 10.0, 0.0)], 0.0)[0].id
    fuser.fuse([], 0.1)
    fuser.fuse([], 0.2)
    assert fuser.fuse([_g('/cam1', 0, 10.0, 0.0)], 0.3)[0].id != fid


@pytest.mark.parametrize(('kwargs', 'match'), [({'merge_distance': float('nan')}, 'merge_distance'),
                                               ({'id_distance': 0.0}, 'id_distance'),
                                               ({'size_weight': -1.0}, 'size_weight'),
                                               ({'merge_sigmas': float('inf')}, 'merge_sigmas'),
                                               ({'max_missed_steps': -1}, 'max_missed_steps')])
def test_bad_params(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        FusionParams(**kwargs)  # type: ignore[arg-type]


def test_steps_complete_when_every_camera_sent_or_moved_on() -> None:
    steps: StepCollector[int] = StepCollector(tolerance=0.02, wait=1.0)
    steps.add('/cam1', 1.0, 1, now=0.0)
    assert steps.ready(['/cam1', '/cam2'], now=0.1) == []
    steps.add('/cam2', 1.01, 2, now=0.1)
    (step,) = steps.ready(['/cam1', '/cam2'], now=0.1)
    assert step.items == {'/cam1': 1, '/cam2': 2}
    steps.add('/cam1', 1.1, 3, now=0.2)  # cam2 skips 1.1 ...
    steps.add('/cam2', 1.2, 4, now=0.3)  # ... and is on to 1.2: 1.1 is ready without it
    assert [s.stamp for s in steps.ready(['/cam1', '/cam2'], now=0.3)] == [1.1]
    assert steps.ready(['/cam1', '/cam2'], now=1.4)[0].items == {'/cam2': 4}  # waited long enough
    assert not steps.add('/cam1', 1.0, 5, now=1.5) and steps.late == 1


def test_step_parameters_are_checked() -> None:
    with pytest.raises(ConfigError, match='max_wait'):
        StepCollector(wait=0.0)
