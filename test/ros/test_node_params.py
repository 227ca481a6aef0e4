"""Node parameters and --params-file (issue 13 items 8 and 10): integers for doubles, NaN/inf refused by name,
bad parameter files and mistyped values end a node with one ``node: error: ...`` line and exit status 1.

Most cases build the real nodes in this process (rclpy on ROS_DOMAIN_ID 226; this file owns 226-227) or run
``run_node`` itself with the arguments a user would type; two run the node commands as processes to see what a
user sees on the terminal (exit status, no traceback).
"""

from __future__ import annotations

import re
import signal
import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import VENV_BIN, ros_env

rclpy = pytest.importorskip('rclpy')

from rclpy.parameter import Parameter  # noqa: E402

from zone_group_ros.errors import ConfigError  # noqa: E402
from zone_group_ros.geometry.parameters import GROUND_PARAMETERS  # noqa: E402
from zone_group_ros.ros import detector_node, grouping_node, tracker_node  # noqa: E402
from zone_group_ros.ros.params_file import params_files, read_sections  # noqa: E402
from zone_group_ros.ros.tools import bag_player_node, recorder  # noqa: E402
from zone_group_ros.settings.spec import ParamSpec, ParamTable, seconds  # noqa: E402

DOMAIN = 226


@pytest.fixture(autouse=True)
def keep_signal_handlers() -> Iterator[None]:
    """run_node installs its own SIGINT/SIGTERM handlers; give pytest its own back."""
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def build(factory: Callable[[], Any], *params: str, files: tuple[Path, ...] = ()) -> Any:
    """Build a node with ``-p`` values and parameter files; returns what ``inspect(node)`` needs (the node's
    values), the node destroyed and rclpy shut down again."""
    args = ['test', '--ros-args', *[a for p in params for a in ('-p', p)],
            *[a for f in files for a in ('--params-file', str(f))]]
    rclpy.init(args=args, domain_id=DOMAIN)
    try:
        node = factory()
        try:
            return node
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()


def _recorder() -> Any:
    return recorder._make_node_class()()


def _doubles(table: ParamTable) -> dict[str, Any]:
    return {n: spec.default for n, spec in table.items() if spec.kind == 'double'}


FACTORIES: dict[str, tuple[Callable[[], Any], dict[str, Any], tuple[str, ...]]] = {
    # node -> (factory, its float parameters with defaults, -p values it needs to get as far as validation)
    'detector_node': (detector_node.DetectorNode, _doubles(detector_node.PARAMETERS), ()),
    'grouping_node': (grouping_node.GroupingNode, _doubles(grouping_node.PARAMETERS), ()),
    'tracker_node': (tracker_node.TrackerNode, _doubles(tracker_node.PARAMETERS), ()),
    'bag_player': (bag_player_node.BagPlayerNode, _doubles(bag_player_node.PARAMETERS), ('bag:=/nonexistent.mcap',)),
    'bag_recorder': (_recorder, _doubles(recorder.PARAMETERS), ('out:=/nonexistent/bag', 'all_topics:=true')),
}
CASES = [(node, name, bad) for node, (_, floats, _) in FACTORIES.items() for name in floats
         for bad in ('nan', 'inf', '-inf')]


def test_every_node_has_float_parameters_in_the_sweep() -> None:
    assert all(floats for _, floats, _ in FACTORIES.values())
    assert len(CASES) >= 3 * 25


@pytest.mark.parametrize(('node', 'name', 'bad'), CASES)
def test_every_float_parameter_refuses_nan_and_inf(node: str, name: str, bad: str) -> None:
    """Issue 13 item 10: keyframe_wait_timeout=NaN was accepted because ``NaN < 0`` is false."""
    factory, _, needs = FACTORIES[node]
    with pytest.raises(ConfigError, match=rf'^{name} must be finite, got {bad.replace("+", "")}$'):
        build(factory, *needs, f'{name}:={bad}')


SECONDS = [('detector_node', 'ground_truth_wait'), ('detector_node', 'no_publisher_warning_after'),
           ('detector_node', 'diagnostics_period'), ('grouping_node', 'diagnostics_period'),
           ('bag_player', 'start'), ('bag_player', 'delay'), ('bag_player', 'wait_timeout'),
           ('bag_recorder', 'duration'), ('bag_recorder', 'discovery_period'), ('bag_recorder', 'flush_period')]


@pytest.mark.parametrize(('node', 'name'), SECONDS)
def test_seconds_beyond_what_timers_hold_are_refused(node: str, name: str) -> None:
    """A finite 1e300 s made rclpy's timer int(1e309 ns) overflow: bounded at MAX_SECONDS (1e6)."""
    factory, _, needs = FACTORIES[node]
    with pytest.raises(ConfigError, match=rf'^{name} must be in [\[(]0, 1e6\], got 1e\+300$'):
        build(factory, *needs, f'{name}:=1e300')


def test_other_finite_bounds() -> None:
    with pytest.raises(ConfigError, match=r'^hog_upscale must be in \(0, 4\], got 1e\+300$'):
        build(detector_node.DetectorNode, 'hog_upscale:=1e300')
    with pytest.raises(ConfigError, match=r'^eps_ratio must be in \(0, 1e6\], got 1e\+300$'):
        build(grouping_node.GroupingNode, 'eps_ratio:=1e300')
    with pytest.raises(ConfigError, match=r'^image_width must be in \[0, 4294967295\], got 4294967296$'):
        build(grouping_node.GroupingNode, 'image_width:=4294967296')
    with pytest.raises(ConfigError, match=r'^clock_hz must be in \[0.001, 1e6\], got 1e-300$'):
        build(bag_player_node.BagPlayerNode, 'bag:=/x.mcap', 'clock_hz:=1e-300')


def test_integers_are_accepted_for_doubles(tmp_path: Path) -> None:
    """Issue 13 item 8: 'eps_ratio: 2' in a YAML file and '-p name:=2' used to raise
    InvalidParameterTypeException; they are doubles now, at start-up and at run time."""
    params = tmp_path / 'ints.yaml'
    params.write_text('/grouping_node:\n  ros__parameters:\n    eps_ratio: 2\n    min_visibility: 0\n'
                      '/detector_node:\n  ros__parameters:\n    ground_truth_wait: 2\n', encoding='utf-8')
    node = build(grouping_node.GroupingNode, 'horizon_ratio:=0', files=(params,))
    assert (node._params.eps_ratio, node._params.min_visibility, node._params.horizon_ratio) == (2.0, 0.0, 0.0)
    assert all(type(v) is float for v in (node._params.eps_ratio, node._params.min_visibility))
    det = build(detector_node.DetectorNode, 'backend:=ground_truth', 'tile_overlap:=0', files=(params,))
    assert det._values['ground_truth_wait'] == 2.0 and type(det._values['ground_truth_wait']) is float
    assert det._values['tile_overlap'] == 0.0 and type(det._values['tile_overlap']) is float


def test_run_time_changes_take_integers_and_refuse_other_types() -> None:
    rclpy.init(args=['test', '--ros-args', '-p', 'backend:=ground_truth'], domain_id=DOMAIN)
    try:
        det = detector_node.DetectorNode()
        grp = grouping_node.GroupingNode()
        try:
            assert det.set_parameters([Parameter('ground_truth_wait', value=3)])[0].successful
            assert det._values['ground_truth_wait'] == 3.0 and type(det._values['ground_truth_wait']) is float
            assert det._matcher.window == 3.0
            bad = det.set_parameters([Parameter('ground_truth_wait', value='soon')])[0]
            assert not bad.successful and bad.reason == "ground_truth_wait must be a number, got 'soon'"
            nan = det.set_parameters([Parameter('score_threshold', value=float('nan'))])[0]
            assert not nan.successful and nan.reason == 'score_threshold must be finite, got nan'
            assert grp.set_parameters([Parameter('eps_ratio', value=3)])[0].successful
            assert grp._params.eps_ratio == 3.0
            bad = grp.set_parameters([Parameter('eps_ratio', value='abc')])[0]
            assert not bad.successful and bad.reason == "eps_ratio must be a number, got 'abc'"
        finally:
            det.destroy_node()
            grp.destroy_node()
    finally:
        rclpy.try_shutdown()


# --- bad parameter files and values: run_node's one line ----------------------------------------------------------

BAD_FILES: dict[str, tuple[bytes, str]] = {
    'syntax': (b'/grouping_node:\n  ros__parameters:\n    eps_ratio: [1.0\n', r'line 4: not valid YAML'),
    'binary': (b'\x00\xff\xfe\x89PNG\r\n', r'line 1: not UTF-8 text \(byte 0xff at offset 1\)'),
    'list': (b'- /grouping_node\n- ros__parameters\n', r'line 1: the top level must be a mapping .* got a list'),
    'misspelled': (b'/grouping_node:\n  ros_parameters:\n    eps_ratio: 2.0\n',
                   r"line 3: /grouping_node/ros_parameters/eps_ratio holds a value .*misspelled 'ros__parameters'"),
    'no_node': (b'ros__parameters:\n  eps_ratio: 2.0\n', r"line 1: 'ros__parameters:' needs a node name above it"),
    'wrong_node': (b'/groupin_node:\n  ros__parameters:\n    eps_ratio: 2.0\n',
                   r'has no section for /grouping_node \(its sections: /groupin_node\)'),
    'unknown_parameter': (b'/grouping_node:\n  ros__parameters:\n    eps_ratoi: 2.0\n',
                          r'line 2: /grouping_node has no parameter eps_ratoi'),
    'mixed_list': (b'/grouping_node:\n  ros__parameters:\n    fixed_zone_dividers: [0.5, 1]\n',
                   r"bad ROS arguments: Couldn't parse params file: .*Sequence should be of same type"),
    'nan': (b'/grouping_node:\n  ros__parameters:\n    eps_ratio: .nan\n', r'eps_ratio must be finite, got nan'),
    'string_for_int': (b'/grouping_node:\n  ros__parameters:\n    qos_depth: deep\n',
                       r"Trying to set parameter 'qos_depth' to 'deep' of type 'STRING', expecting type 'INTEGER'"),
}


def run_grouping_node(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    with pytest.raises(SystemExit) as stop:
        grouping_node.main(['grouping_node', '--ros-args', *args])
    assert stop.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err and err[-1].startswith('grouping_node: error: ')
    assert not any('Traceback' in line for line in err)
    return err[-1]


@pytest.mark.parametrize('case', sorted(BAD_FILES))
def test_a_bad_params_file_is_one_line(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                       monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('ROS_DOMAIN_ID', str(DOMAIN))
    data, reason = BAD_FILES[case]
    path = tmp_path / f'{case}.yaml'
    path.write_bytes(data)
    line = run_grouping_node(capsys, '--params-file', str(path))
    if case not in ('nan', 'string_for_int'):  # values are the node's to check: it names the parameter
        assert str(path) in line
    assert re.search(reason, line), line


def test_a_missing_params_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('ROS_DOMAIN_ID', str(DOMAIN))
    line = run_grouping_node(capsys, '--params-file', str(tmp_path / 'nope.yaml'))
    assert line == f'grouping_node: error: cannot read parameter file {tmp_path / "nope.yaml"}: No such file or directory'


@pytest.mark.parametrize(('value', 'reason'), [
    ('eps_ratio:=abc', "eps_ratio must be a number, got 'abc'"),
    ('qos_depth:=abc', "Trying to set parameter 'qos_depth' to 'abc' of type 'STRING', expecting type 'INTEGER'"),
    ('diagnostics_period:=nan', 'diagnostics_period must be finite, got nan'),
])
def test_a_mistyped_value_is_one_line(value: str, reason: str, capsys: pytest.CaptureFixture[str],
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('ROS_DOMAIN_ID', str(DOMAIN))
    assert reason in run_grouping_node(capsys, '-p', value)


def test_shipped_configs_pass_the_params_file_checks() -> None:
    """config/*.yaml serve every node at once: each node finds its section and knows every parameter in it."""
    configs = sorted((Path(__file__).resolve().parents[2] / 'config').glob('*.yaml'))
    assert configs
    camera = set(GROUND_PARAMETERS)  # ros/ground.py declares them on the grouping and tracker nodes
    # '/**/<node>:' serves the node in any namespace (-r __ns:=/cam1, zone-group launch --namespace)
    tables = {'/**/detector_node': set(detector_node.PARAMETERS),
              '/**/tracker_node': set(tracker_node.PARAMETERS) | camera,
              '/**/grouping_node': set(grouping_node.PARAMETERS) | camera}
    for config in configs:
        sections = read_sections(config)
        assert '/**/grouping_node' in {s.path for s in sections}, config
        for section in sections:
            assert section.path in tables, f'{config}: section {section.path} serves no namespaced node'
            unknown = set(section.parameters) - tables[section.path] - {'use_sim_time'}
            assert not unknown, f'{config}: {section.path} has unknown {unknown}'
            topics = {n: v for n, v in yaml.safe_load(config.read_text())[section.path]['ros__parameters'].items()
                      if n.endswith('_topic')}
            assert not [t for t in topics.values() if str(t).startswith('/')], f'{config}: absolute {topics}'


def test_params_files_and_values_helpers() -> None:
    argv = ['node', 'x', '--ros-args', '-p', 'a:=1', '--params-file', 'one.yaml', '--', '--params-file', 'no',
            '--ros-args', '--params-file', 'two.yaml']
    assert params_files(argv) == [Path('one.yaml'), Path('two.yaml')]
    r = ParamSpec('r', 1.0, 'a rate, unbounded')
    assert r.check(2) == 2.0 and type(r.check(2)) is float
    assert ParamSpec('d', [0.6, 0.7], 'fractions, unbounded').check([1, 0.5]) == [1.0, 0.5]
    assert ParamSpec('n', 1, 'a count, unbounded').check(3) == 3  # integers stay integers
    for value, reason in ((True, "r must be a number, got True"), ('x', "r must be a number, got 'x'"),
                          (float('inf'), 'r must be finite, got inf')):
        with pytest.raises(ConfigError, match=f'^{reason}$'):
            r.check(value)
    with pytest.raises(ConfigError, match=r'^d\[1\] must be finite, got nan$'):
        ParamSpec('d', [0.6], 'fractions').check([0.5, float('nan')])
    assert seconds('t', 1.0, 'a wait', zero_ok=True).check(0.0) == 0.0
    for value in (0.0, float('nan'), 2e6):
        with pytest.raises(ConfigError, match=r'^t must be (in \(0, 1e6\]|finite), got'):
            seconds('t', 1.0, 'a wait').check(value)


def test_wildcard_sections_match_as_rcl_does(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    from zone_group_ros.ros.params_file import _pattern

    assert _pattern('/**').match('/grouping_node') and _pattern('/**').match('/ns/a/grouping_node')
    assert _pattern('/*_node').match('/grouping_node') and not _pattern('/*_node').match('/ns/grouping_node')
    assert _pattern('/ns/**/grouping_node').match('/ns/x/grouping_node')
    assert not _pattern('/grouping').match('/grouping_node')
    # a wildcard section applies (and its names are not checked: it serves every node)
    path = tmp_path / 'all.yaml'
    path.write_text('/**:\n  ros__parameters:\n    not_mine: 1\n    eps_ratio: 2\n', encoding='utf-8')
    from zone_group_ros.ros.params_file import check_params_file_sections

    rclpy.init(args=['test', '--ros-args', '--params-file', str(path)], domain_id=DOMAIN)
    try:
        node = grouping_node.GroupingNode()
        check_params_file_sections(node, [path])
        assert node._params.eps_ratio == 2.0
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


# --- what a user sees: the node commands as processes ------------------------------------------------------------

@pytest.mark.parametrize(('command', 'args', 'reason'), [
    ('grouping_node', ['--params-file', 'PATH'], "line 3: /grouping_node/ros_parameters/eps_ratio holds a value"),
    ('detector_node', ['-p', 'hog_upscale:=inf'], 'hog_upscale must be finite, got inf'),
    ('tracker_node', ['-p', 'keyframe_wait_timeout:=nan'], 'keyframe_wait_timeout must be finite, got nan'),
])
def test_node_commands_exit_1_with_one_line(command: str, args: list[str], reason: str, tmp_path: Path) -> None:
    path = tmp_path / 'misspelled.yaml'
    path.write_text('/grouping_node:\n  ros_parameters:\n    eps_ratio: 2.0\n', encoding='utf-8')
    args = [str(path) if a == 'PATH' else a for a in args]
    proc = subprocess.run([str(VENV_BIN / command), '--ros-args', *args], env=ros_env(DOMAIN + 1),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert 'Traceback' not in proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith(f'{command}: error: ') and reason in last, last
