"""Shared test fixtures: paths, the shared real data, and real ROS processes on a private DDS domain."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent
SHARED_DATA = (REPO / '..' / 'shared' / 'data').resolve()


def shared_data(*parts: str) -> Path:
    """Path under ../shared/data; skips the test with a reason when it is absent (users do not have it)."""
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f'real data not available: {path} (the shared dataset folder is only on the project machines)')
    return path


def ros_env(domain_id: int) -> dict[str, str]:
    """Environment for a child ROS process on its own DDS domain, with the venv's commands first on PATH."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['PATH'] = f'{VENV_BIN}{os.pathsep}{env.get("PATH", "")}'
    env['PYTHONUNBUFFERED'] = '1'
    env.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')
    return env


class Processes:
    """Child processes that are always stopped (SIGINT, then SIGKILL) when the test ends."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen[str]] = []

    def start(self, cmd: list[str], env: dict[str, str], **kwargs: object) -> subprocess.Popen[str]:
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                **kwargs)  # type: ignore[call-overload]
        self.procs.append(proc)
        return proc

    def stop_all(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                proc.send_signal(2)
        for proc in self.procs:
            try:
                proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()


@pytest.fixture
def processes() -> Iterator[Processes]:
    """Start child processes that are cleaned up after the test."""
    procs = Processes()
    try:
        yield procs
    finally:
        procs.stop_all()


@contextmanager
def own_node(domain: int, name: str) -> Iterator[tuple[Any, Any]]:
    """The test's own rclpy node and executor, on a private context on ``domain`` (shut down on exit)."""
    import rclpy
    import rclpy.executors

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node(name, context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def spin_until(executor: Any, cond: Callable[[], bool], timeout: float = 60.0) -> bool:
    """Spin ``executor`` until ``cond()`` holds or ``timeout`` seconds pass; the last ``cond()``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        if cond():
            return True
    return cond()
