"""The shutdown request of every node (zone_group_ros.ros.node_base): signals in this very process."""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator

import pytest

pytest.importorskip('rclpy')

from zone_group_ros.ros.node_base import ShutdownRequest  # noqa: E402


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
