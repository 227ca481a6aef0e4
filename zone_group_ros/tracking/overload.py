"""The tracker's latency budget: what a frame gets when the tracker cannot keep up (docs/tracker.md, "Overload").

ROS-free and clock-free: every decision takes the times it needs (arrival, now, in seconds of one monotonic
clock) as plain inputs, so that the policy is tested without DDS and without sleeping. The tracker node
(``zone_group_ros.ros.tracker_node``) only asks and acts:

* :class:`ArrivalQueue` holds what the ROS callbacks received, in arrival order, for the node's worker thread;
  at most ``max_queue`` images: when more come, the oldest image is dropped and counted (the newest matter
  more). It is thread-safe (one condition variable), the only part here that is.
* :class:`LatencyBudget` decides, for the frame the worker takes next, :attr:`Action.TRACK` (decode and track),
  :attr:`Action.COAST` (publish at once with the last known boxes) or :attr:`Action.DROP` (no message,
  counted), with the reason; it keeps the expected cost of a tracked frame (exponentially smoothed,
  :data:`COST_SMOOTHING`; it decays by :data:`COST_DECAY` per late frame so that a tracker slower than the
  budget still gets a frame tracked now and then); it says how many published frames late keyframe groups may
  re-track (:meth:`LatencyBudget.catchup_allowed`) and when frames held back for a keyframe's groups are
  released (:meth:`LatencyBudget.check_hold`: after half the budget, or ``keyframe_wait_timeout``).

With ``max_latency`` 0 there is no budget: nothing is shed, held frames wait for their groups (the paper's
hold-back, for offline replays). Keyframes are never dropped: later groups start on their image.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable, Sized
from dataclasses import dataclass
from enum import Enum
from typing import Any, Generic, Literal, Protocol, TypeVar

from zone_group_ros.errors import ConfigError

T = TypeVar('T')

#: weight of the newest sample in the expected cost of a tracked frame
COST_SMOOTHING = 0.3
#: the expected cost shrinks by this per late frame: a slow tracker is retried every ~10-30 frames
COST_DECAY = 0.93
#: the least expected cost (seconds) that :meth:`LatencyBudget.catchup_allowed` divides by
_MIN_COST = 1e-3
#: catch-up frames when ``catchup_frames`` is 0 (all of them)
_ALL_FRAMES = 1_000_000

OverloadPolicy = Literal['coast', 'drop']


@dataclass(frozen=True)
class OverloadConfig:
    """The budget's settings (the tracker node builds it from its parameters of the same names).

    Attributes
    ----------
    max_latency
        Latency budget in seconds (arrival -> published), >= 0 and finite; 0: no budget.
    overload_policy
        What a late frame gets: ``coast`` or ``drop`` (keyframes are never dropped).
    max_queue
        Images queued at most, >= 1 (:class:`ArrivalQueue`).
    keyframe_wait_timeout
        Seconds to wait for a keyframe's groups before releasing the held frames, >= 0 and finite; 0: no limit
        but the budget.
    catchup_frames
        Published frames late keyframe groups re-track at most, >= 0; 0: all.

    Raises
    ------
    ConfigError
        On a value out of its range (NaN and inf included).
    """

    max_latency: float = 0.1
    overload_policy: OverloadPolicy = 'coast'
    max_queue: int = 60
    keyframe_wait_timeout: float = 2.0
    catchup_frames: int = 4

    def __post_init__(self) -> None:
        for name in ('max_latency', 'keyframe_wait_timeout'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ConfigError(f'{name} must be finite and >= 0, got {value}')
        if self.overload_policy not in ('coast', 'drop'):
            raise ConfigError(f'overload_policy must be coast or drop, got {self.overload_policy!r}')
        if self.max_queue < 1:
            raise ConfigError(f'max_queue must be at least 1, got {self.max_queue}')
        if self.catchup_frames < 0:
            raise ConfigError(f'catchup_frames must be >= 0, got {self.catchup_frames}')


class Action(Enum):
    """What a frame gets."""

    TRACK = 'track'  # decoded and tracked (or held for its keyframe's groups)
    COAST = 'coast'  # published at once with the last known boxes (source COASTED)
    DROP = 'drop'  # no message; counted as skipped


@dataclass(frozen=True)
class Decision:
    """The answer for one frame: the action, whether its image is decoded, and why."""

    action: Action
    decode: bool
    reason: str


@dataclass(frozen=True)
class Release:
    """Frames held back for a keyframe's groups go out now with the previous groups; ``coast``: without
    tracking them (the budget would be over otherwise); ``reason``: ``budget`` or ``timeout``."""

    coast: bool
    reason: Literal['budget', 'timeout']


@dataclass(frozen=True)
class Queued(Generic[T]):
    """One thing a callback received: the payload, its arrival time (s) and whether it is an image."""

    payload: T
    arrived: float
    image: bool


class ArrivalQueue(Generic[T]):
    """What the callbacks received, in arrival order, for one worker thread; at most ``max_queue`` images.

    The callbacks :meth:`put`; the worker :meth:`take` s, handles the item, then calls :meth:`done`.
    :attr:`dropped` counts the images dropped because the queue was full.
    """

    def __init__(self) -> None:
        self._items: deque[Queued[T]] = deque()
        self._cv = threading.Condition()
        self._busy = False
        self._stopped = False
        self.dropped = 0

    def put(self, payload: T, now: float, image: bool = False, max_queue: int | None = None) -> T | None:
        """Queue ``payload`` (arrived at ``now``). With ``image`` and more than ``max_queue`` images queued
        then, the oldest image is taken out, counted in :attr:`dropped` and returned; else None."""
        with self._cv:
            self._items.append(Queued(payload, now, image))
            dropped: T | None = None
            if image and max_queue is not None and sum(1 for q in self._items if q.image) > max_queue:
                for i, q in enumerate(self._items):
                    if q.image:
                        del self._items[i]
                        self.dropped += 1
                        dropped = q.payload
                        break
            self._cv.notify()
            return dropped

    def take(self, timeout: float) -> Queued[T] | None:
        """The oldest item (the worker is busy with it until :meth:`done`), waiting at most ``timeout`` s for
        one; None when there is none (or the queue is stopped and empty)."""
        with self._cv:
            if not self._items and not self._stopped:
                self._cv.wait(timeout=timeout)
            item = self._items.popleft() if self._items else None
            self._busy = item is not None
            return item

    def done(self) -> None:
        """The worker finished the item it took."""
        with self._cv:
            self._busy = False
            self._cv.notify_all()

    def stop(self) -> None:
        """Ask the worker to end once the queue is empty (:attr:`stopped`)."""
        with self._cv:
            self._stopped = True
            self._cv.notify_all()

    @property
    def stopped(self) -> bool:
        """Stopped and nothing left to take: the worker returns."""
        with self._cv:
            return self._stopped and not self._items

    def images(self) -> tuple[int, float | None]:
        """(images queued, arrival time of the oldest of them or None)."""
        with self._cv:
            arrivals = [q.arrived for q in self._items if q.image]
        return len(arrivals), (arrivals[0] if arrivals else None)

    def wait_idle(self, timeout: float, clock: Callable[[], float] = time.monotonic) -> bool:
        """Wait until everything queued was handled; False after ``timeout`` s of ``clock()``."""
        end = clock() + timeout
        with self._cv:
            while self._items or self._busy:
                left = end - clock()
                if left <= 0:
                    return False
                self._cv.wait(timeout=min(left, 0.05))
        return True


class LatencyBudget:
    """The overload decisions of one tracker (see the module docstring); :attr:`config` may be replaced at any
    time (a parameter change). Not thread-safe: the worker thread alone asks it."""

    def __init__(self, config: OverloadConfig | None = None) -> None:
        self.config = config if config is not None else OverloadConfig()
        self.cost = 0.0  # seconds a decoded + tracked frame takes, exponentially smoothed
        self._pending_since: tuple[int, float] | None = None

    @property
    def enabled(self) -> bool:
        """Whether there is a budget (``max_latency`` > 0)."""
        return self.config.max_latency > 0

    def decide(self, lag: float, keyframe: bool) -> Decision:
        """What the frame the worker takes now gets, after ``lag`` seconds in the queue.

        Late: it waited over half the budget, or would end over it (lag + the expected cost). A late frame
        lowers the expected cost (:data:`COST_DECAY`). A late keyframe is still decoded (later groups start on
        its image): coasted with ``coast``, tracked with ``drop``; a late other frame is coasted without
        decoding, or dropped.
        """
        budget = self.config.max_latency
        if budget <= 0:
            return Decision(Action.TRACK, True, 'no budget')
        if not (lag > 0.5 * budget or lag + self.cost > budget):
            return Decision(Action.TRACK, True, 'within the budget')
        self.cost *= COST_DECAY
        why = 'waited over half the budget' if lag > 0.5 * budget else 'would end over the budget'
        coast = self.config.overload_policy == 'coast'
        if keyframe:
            if coast:
                return Decision(Action.COAST, True, f'{why} (a keyframe: decoded)')
            return Decision(Action.TRACK, True, f'{why} (a keyframe: never dropped)')
        return Decision(Action.COAST, False, why) if coast else Decision(Action.DROP, False, why)

    @staticmethod
    def without_size(decision: Decision) -> Decision:
        """A coasted frame needs its image size; when the message does not say it, it is decoded and tracked."""
        if decision.action is Action.COAST and not decision.decode:
            return Decision(Action.TRACK, True, f'{decision.reason}; no size without decoding: tracked')
        return decision

    def tracked(self, seconds: float) -> None:
        """A frame was decoded and tracked (not coasted) in ``seconds``: update the expected cost."""
        self.cost = (1 - COST_SMOOTHING) * self.cost + COST_SMOOTHING * seconds

    def catchup_allowed(self, oldest_wait: float) -> int | None:
        """How many published frames late keyframe groups may re-track within the budget: what half of it, less
        ``oldest_wait`` (seconds the oldest queued image has waited, 0 when none), pays for at the expected
        cost (at least 1, the newest: the trackers then jump there from the keyframe; at most
        ``catchup_frames``); None without a budget (the tracker's own ``catchup_frames`` then)."""
        budget = self.config.max_latency
        if budget <= 0:
            return None
        spare = 0.5 * budget - oldest_wait
        limit = self.config.catchup_frames or _ALL_FRAMES
        return max(1, min(limit, int(spare / max(self.cost, _MIN_COST))))

    def check_hold(self, pending: int | None, pending_arrived: float | None, held: int, now: float) -> Release | None:
        """Whether the frames held for keyframe ``pending``'s groups (None: none held; the keyframe image
        arrived at ``pending_arrived``; ``held`` frames in all) go out now.

        With a budget, after half of it (coasted when tracking the ``held`` frames at the expected cost would
        end over it, with ``coast``); otherwise after ``keyframe_wait_timeout`` seconds of waiting for this
        keyframe (0: never).
        """
        if pending is None:
            self._pending_since = None
            return None
        budget = self.config.max_latency
        if budget > 0 and pending_arrived is not None and now - pending_arrived >= 0.5 * budget:
            late = now - pending_arrived + self.cost * held > budget and self.config.overload_policy == 'coast'
            return Release(coast=late, reason='budget')
        if self._pending_since is None or self._pending_since[0] != pending:
            self._pending_since = (pending, now)
            return None
        timeout = self.config.keyframe_wait_timeout
        if timeout > 0 and now - self._pending_since[1] >= timeout:
            self._pending_since = None
            return Release(coast=False, reason='timeout')
        return None


class _Capped(Protocol):
    skipped: bool

    @property
    def id(self) -> int: ...

    @property
    def last_stamp(self) -> float: ...

    @property
    def history(self) -> Sized: ...  # the boxes tracked since its keyframe: fewer = fewer turns


C = TypeVar('C', bound=_Capped)


def cap_updates(tracks: list[C], cap: int, stats: Any) -> list[C]:
    """The tracks to update on a frame under a per-frame cap (``max_groups_per_frame``; 0 = no cap).

    The ``cap`` tracks updated longest ago (oldest ``last_stamp``, then fewest boxes in ``history``, then lowest
    id) are kept, so that every track gets its turn in a round; the others get ``skipped = True`` (the group tracker outputs them with
    their last box, as coasted) and are counted in ``stats.capped_groups``.
    """
    if cap <= 0 or len(tracks) <= cap:
        for t in tracks:
            t.skipped = False
        return tracks
    ordered = sorted(tracks, key=lambda t: (t.last_stamp, len(t.history), t.id))
    for k, t in enumerate(ordered):
        t.skipped = k >= cap
    stats.capped_groups += len(ordered) - cap
    return ordered[:cap]
