"""Input watchdog: is each input of a node arriving as it should? (ROS-free; the nodes report it in /diagnostics.)

A :class:`StreamWatch` follows one input stream (camera images, CameraInfo, keyframe groups): it learns the
stream's period from the header stamps (the median spacing, so that a gap does not teach it a slower rate),
counts the frames missing by stamp spacing (``input_gaps``: a spacing of k learned periods means k - 1 frames
never arrived, whatever dropped them: the camera, the middleware or a stopped process), and, from the arrival
times (monotonic clock), says when the stream has stopped or slowed down. :class:`Watchdog` holds the streams of
one node and folds their problems into one diagnostics level:

* WARN when a stream is silent for ``stall_warn`` seconds (at least ``stall_periods`` learned periods), when
  its stamps come at less than ``min_rate_ratio`` of the learned rate over the last ``rate_window`` seconds,
  or when a required stream has not started ``startup_grace`` seconds after the node did;
* ERROR when a stream is silent (or a required one missing) for ``stall_error`` seconds.

A stream that is not required (keyframe groups before the first image) is only judged once it has started.
"""

from __future__ import annotations

import math
import statistics
from collections import deque
from dataclasses import dataclass

#: diagnostic_msgs/DiagnosticStatus levels (OK, WARN, ERROR), as plain integers
OK, WARN, ERROR = 0, 1, 2
_SPACINGS_KEPT = 300  # stamp spacings the learned period is the median of
_MIN_SPACINGS = 5  # spacings before a period is learned


@dataclass(frozen=True, slots=True)
class WatchdogConfig:
    """When an input counts as stopped, slow or missing (seconds unless said otherwise)."""

    stall_warn: float = 0.5  # silence -> WARN (at least stall_periods learned periods)
    stall_periods: float = 3.0
    stall_error: float = 5.0  # silence -> ERROR
    min_rate_ratio: float = 0.5  # stamps per second over rate_window under this share of the learned rate -> WARN
    rate_window: float = 2.0
    gap_factor: float = 1.5  # a stamp spacing over gap_factor learned periods is a gap
    startup_grace: float = 5.0  # a required stream that has not started after this -> WARN (ERROR after stall_error more)

    def __post_init__(self) -> None:
        for name in ('stall_warn', 'stall_periods', 'stall_error', 'min_rate_ratio', 'rate_window', 'gap_factor',
                     'startup_grace'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f'watchdog {name} must be finite and >= 0, got {value!r}')
        if self.stall_error < self.stall_warn:
            raise ValueError(f'watchdog stall_error ({self.stall_error}) must be >= stall_warn ({self.stall_warn})')


@dataclass(frozen=True, slots=True)
class Problem:
    """One thing wrong with an input: its level (WARN or ERROR) and a one-line text naming the stream."""

    level: int
    text: str


class StreamWatch:
    """One input stream: learned period, gaps by stamp spacing, silence and slow-down by arrival time."""

    def __init__(self, name: str, config: WatchdogConfig, started: float, required: bool = True) -> None:
        self.name = name
        self.config = config
        self.required = required
        self.received = 0
        self.input_gaps = 0  # frames missing by stamp spacing
        self.gap_events = 0  # spacings that were gaps
        self.time_resets = 0  # stamps that went back (learning starts again)
        self._started = started
        self._last_stamp: float | None = None
        self._last_arrival: float | None = None
        self._spacings: deque[float] = deque(maxlen=_SPACINGS_KEPT)
        self._recent: deque[tuple[float, float]] = deque()  # (arrival, stamp) within rate_window

    @property
    def period(self) -> float | None:
        """The learned stamp spacing (seconds), or None before enough messages."""
        if len(self._spacings) < _MIN_SPACINGS:
            return None
        return statistics.median(self._spacings)

    def on_message(self, stamp: float, now: float) -> int:
        """Take one message (header stamp, monotonic arrival time); return the frames missing before it."""
        self.received += 1
        missing = 0
        last, self._last_stamp, self._last_arrival = self._last_stamp, stamp, now
        if not math.isfinite(stamp):
            return 0
        if last is not None and stamp < last:  # a clock reset or a looped bag: learn again
            self.time_resets += 1
            self._spacings.clear()
            self._recent.clear()
        elif last is not None and stamp > last:
            spacing = stamp - last
            period = self.period
            if period is not None and period > 0 and spacing > self.config.gap_factor * period:
                missing = max(0, round(spacing / period) - 1)
                self.input_gaps += missing
                self.gap_events += 1
            self._spacings.append(spacing)
        self._recent.append((now, stamp))
        while self._recent and now - self._recent[0][0] > self.config.rate_window:
            self._recent.popleft()
        return missing

    def silence(self, now: float) -> float:
        """Seconds since the last message (since the start before the first one)."""
        return now - (self._last_arrival if self._last_arrival is not None else self._started)

    def stamp_rate(self, now: float) -> float | None:
        """Messages per second of stamps over the last rate_window of arrivals, or None when unknown."""
        recent = [(a, s) for a, s in self._recent if now - a <= self.config.rate_window]
        if len(recent) < 2:
            return None
        span = recent[-1][1] - recent[0][1]
        return (len(recent) - 1) / span if span > 0 else None

    def stall_after(self) -> float:
        """Seconds of silence that make this stream stalled (stall_warn, or stall_periods learned periods)."""
        period = self.period
        return max(self.config.stall_warn, self.config.stall_periods * period if period else 0.0)

    def problems(self, now: float) -> list[Problem]:
        """What is wrong with the stream now (empty when nothing)."""
        cfg = self.config
        quiet = self.silence(now)
        if self._last_arrival is None:
            if not self.required or quiet < cfg.startup_grace:
                return []
            level = ERROR if quiet >= cfg.startup_grace + cfg.stall_error else WARN
            return [Problem(level, f'no {self.name} received in {quiet:.1f} s')]
        if quiet >= self.stall_after():
            return [Problem(ERROR if quiet >= cfg.stall_error else WARN, f'{self.name} stopped {quiet:.1f} s ago')]
        period, rate = self.period, self.stamp_rate(now)
        if period and rate is not None and rate < cfg.min_rate_ratio / period:
            return [Problem(WARN, f'{self.name} at {rate:.1f} Hz, under {cfg.min_rate_ratio:g} of the learned '
                                  f'{1.0 / period:.1f} Hz')]
        return []

    def values(self, now: float) -> dict[str, str]:
        """Diagnostics values of the stream, keys prefixed with its name."""
        period, rate = self.period, self.stamp_rate(now)
        return {f'{self.name}.received': str(self.received), f'{self.name}.input_gaps': str(self.input_gaps),
                f'{self.name}.learned_rate_hz': f'{1.0 / period:.2f}' if period else '',
                f'{self.name}.rate_hz': f'{rate:.2f}' if rate is not None else '',
                f'{self.name}.silence_s': f'{self.silence(now):.2f}'}


class Watchdog:
    """The input streams of one node; :meth:`check` folds their problems into one level."""

    def __init__(self, started: float, config: WatchdogConfig | None = None) -> None:
        self.config = config if config is not None else WatchdogConfig()
        self.started = started
        self.streams: dict[str, StreamWatch] = {}

    def watch(self, name: str, required: bool = True) -> StreamWatch:
        """Add (or get) the stream ``name``."""
        if name not in self.streams:
            self.streams[name] = StreamWatch(name, self.config, self.started, required)
        return self.streams[name]

    def check(self, now: float, only: tuple[str, ...] | None = None) -> tuple[int, list[Problem]]:
        """(level, problems) of every stream, or of the ``only`` ones."""
        problems = [p for name, s in self.streams.items() if only is None or name in only for p in s.problems(now)]
        return max((p.level for p in problems), default=OK), problems

    def values(self, now: float) -> dict[str, str]:
        """Diagnostics values of every stream, plus ``input_gaps``: the missing frames of all of them."""
        out = {'input_gaps': str(sum(s.input_gaps for s in self.streams.values()))}
        for s in self.streams.values():
            out.update(s.values(now))
        return out
