"""The cameras' messages gathered into time steps, one fused output per step (ROS-free).

Messages whose stamps lie within ``tolerance`` seconds of a step's first stamp join that step (one per camera). A
step is ready, oldest first, once every expected camera has either joined it or already sent a message for a
later step (cameras send in stamp order, so that camera skipped this one), or after ``wait`` seconds of the
caller's clock. A message no newer than the last step handed out (within ``tolerance``) is late: it is dropped and counted.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Generic, TypeVar

from zone_group_ros.errors import ConfigError

T = TypeVar('T')


@dataclass
class Step(Generic[T]):
    """The messages of one time step: camera -> payload, the step's stamp (seconds) and when it was opened."""

    stamp: float
    opened: float
    items: dict[str, T] = field(default_factory=dict)


@dataclass
class StepCollector(Generic[T]):
    """Gathers (camera, stamp, payload) into :class:`Step` s."""

    tolerance: float = 0.02
    wait: float = 0.5
    late: int = 0
    _steps: list[Step[T]] = field(default_factory=list)
    _latest: dict[str, float] = field(default_factory=dict)
    _emitted: float = -math.inf

    def __post_init__(self) -> None:
        """Raise ConfigError on a bad tolerance or wait."""
        if not (math.isfinite(self.tolerance) and self.tolerance >= 0.0):
            raise ConfigError(f'sync_tolerance must be a finite number of seconds >= 0, got {self.tolerance}')
        if not (math.isfinite(self.wait) and self.wait > 0.0):
            raise ConfigError(f'max_wait must be a finite number of seconds > 0, got {self.wait}')

    def add(self, camera: str, stamp: float, payload: T, now: float) -> bool:
        """Add one camera's message; False when it was late (dropped, counted in :attr:`late`)."""
        if stamp <= self._emitted + self.tolerance:
            self.late += 1
            return False
        self._latest[camera] = max(stamp, self._latest.get(camera, -math.inf))
        for step in self._steps:
            if abs(stamp - step.stamp) <= self.tolerance and camera not in step.items:
                step.items[camera] = payload
                return True
        self._steps.append(Step(stamp, now, {camera: payload}))
        self._steps.sort(key=lambda s: s.stamp)
        return True

    def pending(self) -> int:
        """Steps not handed out yet."""
        return len(self._steps)

    def ready(self, expected: Iterable[str], now: float) -> list[Step[T]]:
        """The steps complete (or waited for long enough), oldest first, removed from the collector."""
        wanted = set(expected)
        out: list[Step[T]] = []
        while self._steps:
            step = self._steps[0]
            done = all(c in step.items or self._latest.get(c, -math.inf) > step.stamp + self.tolerance
                       for c in wanted)
            if not (done or now - step.opened >= self.wait):
                break
            out.append(self._steps.pop(0))
            self._emitted = max(self._emitted, step.stamp)
        return out
