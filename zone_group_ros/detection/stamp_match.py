"""Match items to requests by exact header stamp, when either may arrive first (ROS-free).

The detector node's ``ground_truth`` backend republishes the recorded ``/ground_truth/pedestrians`` array whose
stamp equals a keyframe image's stamp. Bag playback publishes both topics for a frame at nearly the same time, so
the array can come just before or just after its image: items are buffered by stamp (at most ``capacity``), and
a request that finds no item yet waits for it for ``window`` seconds.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import Generic, TypeVar

from zone_group_ros.errors import ConfigError

T = TypeVar('T')
K = TypeVar('K')


@dataclass(frozen=True, slots=True)
class _Pending(Generic[K]):
    key: K
    deadline: float


class StampMatcher(Generic[T, K]):
    """Pairs items (e.g. ground-truth arrays) with requests (e.g. keyframes) of the same stamp.

    Parameters
    ----------
    window
        Seconds a request waits for its item (clock of the ``now`` arguments); also how long an unclaimed item
        is kept at least.
    capacity
        Most items and most pending requests kept; the oldest go first.
    """

    def __init__(self, window: float, capacity: int = 300) -> None:
        if not window >= 0.0:
            raise ConfigError(f'window must be >= 0 seconds, got {window}')
        if capacity < 1:
            raise ConfigError(f'capacity must be >= 1, got {capacity}')
        self.window = float(window)
        self.capacity = int(capacity)
        self._items: OrderedDict[int, T] = OrderedDict()
        self._pending: OrderedDict[int, _Pending[K]] = OrderedDict()

    def add_item(self, stamp_ns: int, item: T, now: float) -> list[tuple[K, T]]:
        """Store an item; returns the (request key, item) pairs it completes (at most one)."""
        waiting = self._pending.pop(stamp_ns, None)
        if waiting is not None:
            if waiting.deadline >= now:
                return [(waiting.key, item)]
            self._pending[stamp_ns] = waiting  # too late: let expire() report it
        self._items[stamp_ns] = item
        self._items.move_to_end(stamp_ns)
        while len(self._items) > self.capacity:
            self._items.popitem(last=False)
        return []

    def request(self, stamp_ns: int, key: K, now: float) -> T | None:
        """The item with this stamp if it is there (it is then consumed); otherwise wait for it."""
        item = self._items.pop(stamp_ns, None)
        if item is not None:
            return item
        self._pending[stamp_ns] = _Pending(key, now + self.window)
        while len(self._pending) > self.capacity:
            self._pending.popitem(last=False)
        return None

    def expire(self, now: float) -> list[K]:
        """Remove and return the keys of the requests whose window has passed."""
        gone = [stamp for stamp, p in self._pending.items() if p.deadline < now]
        return [self._pending.pop(stamp).key for stamp in gone]

    @property
    def pending(self) -> int:
        """Requests still waiting."""
        return len(self._pending)

    @property
    def buffered(self) -> int:
        """Items not yet claimed."""
        return len(self._items)
