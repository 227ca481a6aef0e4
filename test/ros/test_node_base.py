"""zone_group_ros.ros.node_base in this process: the shutdown request (real signals) and the camera parameters."""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator

import pytest

pytest.importorskip('rclpy')

from zone_group_ros.ros.node_base import ShutdownRequest


@pytest.fixture
def request_() -> Iterator[ShutdownRequest]:
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield ShutdownRequest()
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def test_first_signal_asks_and_a_prompt_repeat_is_the_same_request(request_: ShutdownRequest) -> None:
    assert not request_.requested
    os.kill(os.getpid(), signal.SIGTERM)
    assert request_.requested
    os.kill(os.getpid(), signal.SIGINT)  # e.g. ros2 launch and the terminal both forwarding one Ctrl-C
    assert request_.requested


def test_a_later_repeat_stops_at_once(request_: ShutdownRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(ShutdownRequest, 'REPEAT_GRACE', -1.0)  # every repeat is late
    os.kill(os.getpid(), signal.SIGINT)
    assert request_.requested
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)  # Python runs the handler before the next statement


@pytest.mark.parametrize(('change', 'reason'), [
    ({'input_type': 'h264'}, "^input_type must be one of raw, compressed, got 'h264'$"),
    ({'qos_reliability': 'maybe'}, "^qos_reliability must be one of best_effort, reliable, got 'maybe'$"),
    ({'qos_depth': 0}, '^qos_depth must be >= 1, got 0$'),
])
def test_camera_parameters_are_validated(change: dict[str, object], reason: str) -> None:
    from zone_group_ros.errors import ConfigError
    from zone_group_ros.ros.node_base import image_input_parameters
    from zone_group_ros.settings.spec import validate

    table = image_input_parameters(5, 'queue depth, >= 1; read at start-up')
    good = {'input_type': 'compressed', 'qos_reliability': 'reliable', 'qos_depth': 5}
    assert validate(table, good) == good
    with pytest.raises(ConfigError, match=reason):
        validate(table, good | change)


class _Logger:
    """Stands in for an rclpy logger: records what reaches it."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.lines: list[tuple[str, str]] = []

    def warning(self, message: str) -> None:
        self.lines.append(('warning', message))

    def error(self, message: str) -> None:
        self.lines.append(('error', message))


def test_throttled_lines_go_out_once_a_period_per_calling_line(monkeypatch: pytest.MonkeyPatch) -> None:
    import zone_group_ros.ros.node_base as node_base

    now = [1000.0]
    monkeypatch.setattr(node_base.time, 'monotonic', lambda: now[0])
    log, other = node_base.ThrottledLog(_Logger('a')), node_base.ThrottledLog(_Logger('b'))
    for i in range(5):  # one calling line, every 0.3 s: out at 0, 1.2 (>= 1 s after the last one out)
        log.warning(f'w{i}', throttle_duration_sec=1.0)
        now[0] += 0.3
    log.error('e', throttle_duration_sec=1.0)  # another line: out at once
    log.error('e', throttle_duration_sec=1.0)  # yet another line (its own key), also out
    for _ in range(2):
        other.warning('x', throttle_duration_sec=1.0)  # the same line for another logger: its own period
    assert log._logger.lines == [('warning', 'w0'), ('warning', 'w4'), ('error', 'e'), ('error', 'e')]
    assert other._logger.lines == [('warning', 'x')]


def test_throttled_lines_of_several_severities_from_one_node(capfd: pytest.CaptureFixture[str]) -> None:
    """rclpy refuses a logging call site whose severity changes between calls: each severity has its own, and
    every line that is due reaches rclpy's output."""
    import rclpy

    from zone_group_ros.ros.node_base import throttled

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('throttle_test', context=context)
        for _ in range(2):
            throttled(node).warning('w', throttle_duration_sec=0.0)
            throttled(node).info('i', throttle_duration_sec=0.0)
            throttled(node).error('e', throttle_duration_sec=0.0)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    err = capfd.readouterr().err
    lines = [line.split(': ', 1)[1] for line in err.splitlines() if '[throttle_test]' in line]
    assert lines == ['w', 'i', 'e'] * 2, err
