"""Unknown parameter names are refused at start-up (issue 19 item 5): a misspelled ``-p`` name, or one in a
``/**:`` section that no node of the package declares, ends the node with one line that names it (rclpy itself
keeps such an override silently and the node runs with its default). A wildcard section may hold another
node's parameters (it serves several nodes). In-process nodes over rclpy on ROS_DOMAIN_ID 50 (this file's).
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')

from zone_group_ros.errors import ConfigError  # noqa: E402
from zone_group_ros.ros import grouping_node, markers_node, tracker_node  # noqa: E402
from zone_group_ros.ros.params_file import check_parameter_overrides, package_parameter_names  # noqa: E402
from zone_group_ros.settings.spec import unknown_parameter_message  # noqa: E402

DOMAIN = 50


@pytest.fixture(autouse=True)
def keep_signal_handlers() -> Iterator[None]:
    """run_node installs its own SIGINT/SIGTERM handlers; give pytest its own back."""
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def run_main(main: object, name: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
             *args: str) -> str:
    """Run a node's main with ROS arguments; the one error line it ends with (it must end with one)."""
    monkeypatch.setenv('ROS_DOMAIN_ID', str(DOMAIN))
    with pytest.raises(SystemExit) as stop:
        main([name, '--ros-args', *args])  # type: ignore[operator]
    assert stop.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err and err[-1].startswith(f'{name}: error: '), err
    assert not any('Traceback' in line for line in err)
    return err[-1]


def test_a_misspelled_p_name_is_refused_with_its_name(capsys: pytest.CaptureFixture[str],
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    line = run_main(grouping_node.main, 'grouping_node', capsys, monkeypatch, '-p', 'eps_ratoi:=2.0')
    assert '/grouping_node has no parameter eps_ratoi (did you mean eps_ratio?)' in line


def test_another_nodes_parameter_by_p_is_refused(capsys: pytest.CaptureFixture[str],
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """``-p`` applies to this node only: the tracker's ``tracker`` on the markers node is a mistake."""
    line = run_main(markers_node.main, 'markers_node', capsys, monkeypatch, '-p', 'tracker:=kcf')
    assert '/markers_node has no parameter tracker' in line


def test_an_unknown_name_in_a_wildcard_section_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / 'all.yaml'
    path.write_text('/**:\n  ros__parameters:\n    eps_ratio: 2.0\n    keyframe_intervall: 5\n', encoding='utf-8')
    line = run_main(grouping_node.main, 'grouping_node', capsys, monkeypatch, '--params-file', str(path))
    assert f'parameter file {path}, line 2: /** sets keyframe_intervall, which no node declares (did you mean ' \
           f'keyframe_interval?)' in line


def test_a_wildcard_section_may_hold_other_nodes_parameters(tmp_path: Path) -> None:
    """``/**: keyframe_interval`` serves the detector and the tracker; the grouping node has none and must
    still start (and take what is its own from the same section)."""
    path = tmp_path / 'all.yaml'
    path.write_text('/**:\n  ros__parameters:\n    keyframe_interval: 5\n    eps_ratio: 2\n'
                    '    qos_overrides./other.publisher.depth: 3\n', encoding='utf-8')
    rclpy.init(args=['test', '--ros-args', '--params-file', str(path)], domain_id=DOMAIN)
    try:
        node = grouping_node.GroupingNode()
        try:
            check_parameter_overrides(node, [path])  # no error
            assert node._params.eps_ratio == 2.0
            assert 'keyframe_interval' in node._parameter_overrides  # rclpy kept it: the check had work to do
            with pytest.raises(ConfigError, match=r'/\*\* sets keyframe_interval, which no node declares'):
                check_parameter_overrides(node, [path], known=lambda: {'eps_ratio'})
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_declared_parameters_and_use_sim_time_pass() -> None:
    rclpy.init(args=['test', '--ros-args', '-p', 'keyframe_interval:=5', '-p', 'use_sim_time:=true'],
               domain_id=DOMAIN)
    try:
        node = tracker_node.TrackerNode()
        try:
            check_parameter_overrides(node, [])
            assert node.get_parameter('keyframe_interval').value == 5
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_message_wording() -> None:
    assert unknown_parameter_message('/n', ['keyframe_intervall'], ['keyframe_interval', 'scale']) == \
        '/n has no parameter keyframe_intervall (did you mean keyframe_interval?)'
    assert unknown_parameter_message('/n', ['zzz', 'yyy'], ['scale']) == '/n has no parameter zzz, yyy'
    assert unknown_parameter_message('', ['sclae'], ['scale']) == 'sclae, which no node declares (did you mean ' \
        'scale?)'
    names = package_parameter_names()
    assert {'tracker', 'eps_ratio', 'backend', 'cylinder_height', 'use_sim_time'} <= names
    assert 'keyframe_intervall' not in names
