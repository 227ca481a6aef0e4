"""zone_group_ros.settings.spec: the one place parameter values are checked, and the specs of every node (ROS-free)."""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from zone_group_ros.detection.parameters import DETECTOR_PARAMETERS, detector_arguments
from zone_group_ros.errors import ConfigError
from zone_group_ros.geometry.parameters import GROUND_PARAMETERS
from zone_group_ros.grouping.groups import GroupingParams
from zone_group_ros.grouping.parameters import GROUPING_PARAMETERS
from zone_group_ros.settings.spec import (
    MAX_SECONDS,
    READ_AT_STARTUP,
    UNBOUNDED,
    Check,
    ParamSpec,
    ParamTable,
    at_most,
    seconds,
    validate,
)
from zone_group_ros.tracking.config import TRACKING_PARAMETERS, TrackingConfig

SCALE = ParamSpec('scale', 0.5, 'resize factor, in (0, 1]', minimum=0.0, exclusive_minimum=True, maximum=1.0)
TRACKER = ParamSpec('tracker', 'flow', 'visual tracker', choices=('csrt', 'kcf', 'flow'))
DEPTH = ParamSpec('qos_depth', 10, 'queue depth, >= 1; read at start-up', minimum=1, read_only=True)
TABLE = ParamTable((SCALE, TRACKER, DEPTH, ParamSpec('k_min', 1, 'least k, >= 1', minimum=1),
                    ParamSpec('k_max', 4, 'most k, >= 1', minimum=1)), (at_most('k_min', 'k_max'),))
ALL_SPECS = [GROUPING_PARAMETERS, TRACKING_PARAMETERS, GROUND_PARAMETERS, DETECTOR_PARAMETERS]


@pytest.mark.parametrize(('values', 'message'), [
    ({'tracker': 'csrtt'}, "^tracker must be one of csrt, kcf, flow, got 'csrtt'$"),
    ({'scale': 1.5}, r'^scale must be in \(0, 1\], got 1.5$'),
    ({'scale': 0}, r'^scale must be in \(0, 1\], got 0.0$'),
    ({'scale': float('nan')}, '^scale must be finite, got nan$'),
    ({'scale': float('-inf')}, '^scale must be finite, got -inf$'),
    ({'scale': '0.5'}, "^scale must be a number, got '0.5'$"),
    ({'scale': True}, '^scale must be a number, got True$'),
    ({'qos_depth': 0}, '^qos_depth must be >= 1, got 0$'),
    ({'qos_depth': 2.0}, '^qos_depth must be an integer, got 2.0$'),
    ({'tracker': 3}, '^tracker must be a string, got 3$'),
    ({'k_min': 5, 'k_max': 4}, r'^k_max \(4\) must not be below k_min \(5\)$'),
])
def test_validate_names_the_parameter_in_one_style(values: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        validate(TABLE, values)


def test_validate_converts_and_passes_other_names_through() -> None:
    out = validate(TABLE, {'scale': 1, 'qos_depth': 3, 'use_sim_time': True})
    assert out == {'scale': 1.0, 'qos_depth': 3, 'use_sim_time': True} and type(out['scale']) is float
    assert validate(TABLE, {'k_max': 0 + 1}) == {'k_max': 1}  # a check runs only with every name it reads


@given(st.floats(allow_nan=True, allow_infinity=True) | st.integers(-10, 10))
def test_a_double_is_accepted_exactly_when_finite_and_in_its_range(value: float) -> None:
    inside = math.isfinite(value) and 0.0 < value <= 1.0
    try:
        out = SCALE.check(value)
    except ConfigError as exc:
        assert not inside and str(exc).startswith('scale must be ')
    else:
        assert inside and out == float(value)


@given(st.one_of(st.none(), st.booleans(), st.text(max_size=5), st.lists(st.integers(), max_size=3),
                 st.floats(), st.integers()))
def test_wrong_types_raise_config_error_only(value: Any) -> None:
    for spec in (SCALE, TRACKER, DEPTH, ParamSpec('dividers', [0.5], 'fractions, each in (0, 1)',
                                                   minimum=0.0, maximum=1.0, exclusive_minimum=True,
                                                   exclusive_maximum=True)):
        try:
            spec.check(value)
        except ConfigError as exc:
            assert str(exc).startswith(spec.name)


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4))
def test_array_elements_are_checked_one_by_one(values: list[float]) -> None:
    spec = ParamSpec('dividers', [0.5], 'fractions, each in (0, 1)', minimum=0.0, maximum=1.0,
                     exclusive_minimum=True, exclusive_maximum=True)
    ok = all(math.isfinite(v) and 0.0 < v < 1.0 for v in values)
    try:
        assert spec.check(values) == values and ok
    except ConfigError as exc:
        assert not ok and str(exc).startswith('dividers[')


def test_a_spec_keeps_its_description_honest() -> None:
    with pytest.raises(ConfigError, match='read_only=False but the description says'):
        ParamSpec('topic', '/a', f'a topic; {READ_AT_STARTUP}')
    with pytest.raises(ConfigError, match='read_only=True but the description does not say'):
        ParamSpec('topic', '/a', 'a topic', read_only=True)
    with pytest.raises(ConfigError, match=f"without bounds must say '{UNBOUNDED}'"):
        ParamSpec('gain', 1.0, 'a gain')
    with pytest.raises(ConfigError, match='must be in'):
        ParamSpec('gain', 2.0, 'a gain', minimum=0.0, maximum=1.0)  # the default itself must be valid
    with pytest.raises(ConfigError, match='specified twice'):
        ParamTable((SCALE, SCALE))
    with pytest.raises(ConfigError, match='give kind'):
        ParamSpec('names', [], 'names')


@pytest.mark.parametrize('table', ALL_SPECS)
def test_every_component_spec_is_honest(table: ParamTable) -> None:
    for spec in table.values():
        assert (READ_AT_STARTUP in spec.description) == spec.read_only, spec.name
        if spec.kind in ('int', 'double'):
            assert spec.interval() or UNBOUNDED in spec.description, spec.name
    assert validate(table, table.ros_defaults()) == {n: s.ros_default for n, s in table.items()}


def test_seconds_are_bounded() -> None:
    spec = seconds('period', 1.0, 'seconds, in (0, 1e6]')
    assert spec.interval() == '(0, 1e6]' and spec.maximum == MAX_SECONDS
    with pytest.raises(ConfigError, match=r'^period must be in \(0, 1e6\], got 1e\+300$'):
        spec.check(1e300)


def test_components_take_their_defaults_from_their_spec() -> None:
    """One source of defaults: TrackingConfig() is the tracker node's default (flow, 0.5, 90 frames, 1 thread)."""
    config = TrackingConfig()
    assert (config.backend, config.scale, config.buffer_size, config.threads) == ('flow', 0.5, 90, 1)
    assert config.to_params() == TRACKING_PARAMETERS.defaults()
    assert TrackingConfig.from_params({'tracker': 'csrt', 'scale': 1}).scale == 1.0
    with pytest.raises(ConfigError, match=r"^tracker must be one of csrt, kcf, flow, flow-box, got 'csrtt'$"):
        TrackingConfig(backend='csrtt').validate()
    assert GroupingParams().to_dict() == GROUPING_PARAMETERS.ros_defaults()


def test_cross_field_checks_are_named_beside_the_spec() -> None:
    names = {c.name for c in GROUPING_PARAMETERS.checks}
    assert {'kmeans_k_min <= kmeans_k_max', 'zone_kmeans_k_min <= zone_kmeans_k_max'} <= names
    with pytest.raises(ConfigError, match='fixed_zone_dividers must not be empty while min_zone_dividers > 0'):
        GroupingParams(fixed_zone_dividers=())
    table = TABLE.with_checks(Check('no flow at full scale', ('tracker', 'scale'),
                                    lambda v: 'flow needs scale < 1' if v['tracker'] == 'flow' and v['scale'] == 1
                                    else None))
    with pytest.raises(ConfigError, match=r'^flow needs scale < 1$'):
        validate(table, {'tracker': 'flow', 'scale': 1.0})
    assert 'k_min' not in table.without('k_min') and not table.without('k_min').checks[:-1]


def test_detector_arguments_come_from_the_spec() -> None:
    values = DETECTOR_PARAMETERS.ros_defaults()
    assert detector_arguments('hog', values) == {'score_threshold': None, 'classes': ('person',),
                                                 'max_detections': 1000, 'scale': 1.05, 'upscale': 1.0}
    assert detector_arguments('fasterrcnn', values)['max_size'] == 1333
    assert detector_arguments('ssdlite', values, live=True) == {'score_threshold': None, 'classes': ('person',),
                                                                'max_detections': 1000, 'tiling': False}
    with pytest.raises(ConfigError, match=r"^device must be"):
        validate(DETECTOR_PARAMETERS, {'device': 'gpu'})
