"""Sparse pair evidence of the temporal grouping: one entry per pair of live tracks that can matter, ROS-free.

The temporal grouping (:mod:`zone_group_ros.grouping.temporal`) keeps, per pair of tracks, a decayed sum of
observations ``S`` and of co-observed time ``W``. Both decay by ``exp(-dt / tau)`` every keyframe; ``W`` grows
by the keyframe's weight whenever both tracks are seen, ``S`` by weight x observation. Only pairs whose ``S`` is
not negligible can ever get evidence (a pair with ``S = 0`` observed apart has evidence 0 whatever ``W`` is), so
this store keeps entries only for

* the pairs observed this keyframe with a possible positive observation (the candidates), and
* the pairs whose ``S`` is still above :data:`PRUNE` of its evidence denominator,

in flat arrays sorted by a pair key (no n x n array, no capacity that only grows: the arrays are rebuilt each
keyframe and a dropped track's entries go with it). A pair that becomes a candidate again after its entry was
pruned needs the ``W`` it would have had: co-observed time is a property of the two tracks' sighting histories,
kept per track as runs of consecutive keyframes, and summed over the keyframe log (weights and times of the
recent keyframes, :meth:`PairEvidence.co_observed`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

#: An entry that is not a candidate is dropped once ``S <= PRUNE * (W + c + prior)``: its evidence is then
#: below 1e-9, which no threshold of the clustering can tell from 0.
PRUNE = 1e-9
#: Keyframes older than this many ``tau`` leave the log: their weight has decayed below exp(-50) ~ 2e-22.
LOG_SPAN_TAUS = 50.0
_KEY = np.int64(1) << 31
_SHIFT, _MASK = np.int64(31), np.int64((1 << 31) - 1)   # lo = key >> 31, hi = key & mask (keys are >= 0)


class PairEvidence:
    """Per-pair decayed sums ``S`` and ``W`` of live tracks, keyed by (track slot, track slot)."""

    def __init__(self, tau: float) -> None:
        self.tau = tau
        self.keys = np.zeros(0, dtype=np.int64)     # lo * 2**31 + hi, sorted; lo < hi are slots
        self.s = np.zeros(0)
        self.w = np.zeros(0)
        # tracks: slot per live track id; per slot the current run of sightings and the closed runs
        self.slot_of: dict[int, int] = {}
        self._free: list[int] = []
        self._run_start = np.zeros(0, dtype=np.int64)
        self._last_seen = np.zeros(0, dtype=np.int64)
        self._closed: dict[int, list[tuple[int, int]]] = {}
        # keyframe log: keyframe index k -> time, weight (k from _log_first on)
        self.keyframe = -1
        self._log_first = 0
        self._log_t: list[float] = []
        self._log_w: list[float] = []
        self._suffix = np.zeros(0)

    @property
    def slot_capacity(self) -> int:
        """Length of the per-slot arrays (a mask over slots has this size)."""
        return int(self._run_start.size)

    # ------------------------------------------------------------------ tracks

    def release(self, track_ids: tuple[int, ...]) -> None:
        """Forget dropped tracks and every entry they are part of."""
        gone = [self.slot_of.pop(t) for t in track_ids if t in self.slot_of]
        if not gone:
            return
        for slot in gone:
            self._closed.pop(slot, None)
        self._free.extend(gone)
        dead = np.zeros(self._run_start.size, dtype=bool)
        dead[gone] = True
        keep = ~(dead[self.keys >> _SHIFT] | dead[self.keys & _MASK])
        self.keys, self.s, self.w = self.keys[keep], self.s[keep], self.w[keep]
        if len(self.slot_of) < self.slot_capacity // 4 and self.slot_capacity > 64:
            self._compact()

    def _compact(self) -> None:
        """Renumber the live tracks' slots 0..n-1 and shrink the per-slot arrays (after a crowd left)."""
        old = np.array(sorted(self.slot_of.values()), dtype=np.intp)
        new_of = np.full(self.slot_capacity, -1, dtype=np.intp)
        new_of[old] = np.arange(old.size)
        capacity = max(16, 2 * old.size)
        run_start = np.zeros(capacity, dtype=np.int64)
        last_seen = np.full(capacity, -2, dtype=np.int64)
        run_start[:old.size], last_seen[:old.size] = self._run_start[old], self._last_seen[old]
        self._run_start, self._last_seen = run_start, last_seen
        self.slot_of = {tid: int(new_of[slot]) for tid, slot in self.slot_of.items()}
        self._closed = {int(new_of[slot]): runs for slot, runs in self._closed.items()}
        self._free = list(range(capacity - 1, old.size - 1, -1))
        a, b = new_of[self.keys >> _SHIFT], new_of[self.keys & _MASK]
        keys = np.minimum(a, b).astype(np.int64) * _KEY + np.maximum(a, b)
        order = np.argsort(keys, kind='stable')
        self.keys, self.s, self.w = keys[order], self.s[order], self.w[order]

    def begin(self, time_s: float, decay: float, weight: float, track_ids: list[int]) -> NDArray[np.intp]:
        """Start a keyframe: decay every entry, log the keyframe, record who is seen; return their slots."""
        if decay != 1.0:
            self.s *= decay
            self.w *= decay
        self.keyframe += 1
        k = self.keyframe
        self._log_t.append(time_s)
        self._log_w.append(weight)
        horizon = time_s - LOG_SPAN_TAUS * self.tau
        drop = 0
        while drop < len(self._log_t) - 1 and self._log_t[drop] < horizon:
            drop += 1
        if drop:
            del self._log_t[:drop], self._log_w[:drop]
            self._log_first += drop
        slots = np.empty(len(track_ids), dtype=np.intp)
        for n, tid in enumerate(track_ids):
            slot = self.slot_of.get(tid)
            if slot is None:
                slot = self._new_slot()
                self.slot_of[tid] = slot
                self._run_start[slot] = k
                self._last_seen[slot] = k - 1   # continues "from" the keyframe before: no closed run
            slots[n] = slot
        broke = slots[self._last_seen[slots] != k - 1]
        for slot in broke.tolist():   # seen again after a gap: the run before the gap is closed (rare)
            self._closed.setdefault(slot, []).append((int(self._run_start[slot]), int(self._last_seen[slot])))
            self._run_start[slot] = k
        self._last_seen[slots] = k
        # e_j = w_j exp(-(t_k - t_j) / tau) for the logged keyframes before this one, summed from j to k - 1
        t, w = np.asarray(self._log_t[:-1]), np.asarray(self._log_w[:-1])
        e = w * np.exp(-(time_s - t) / self.tau)
        self._suffix = np.concatenate([np.cumsum(e[::-1])[::-1], [0.0]])
        return slots

    def _new_slot(self) -> int:
        if not self._free:
            old = self._run_start.size
            new = max(16, 2 * old)
            self._run_start = np.concatenate([self._run_start, np.zeros(new - old, dtype=np.int64)])
            self._last_seen = np.concatenate([self._last_seen, np.full(new - old, -2, dtype=np.int64)])
            self._free.extend(range(new - 1, old - 1, -1))
        return self._free.pop()

    # ------------------------------------------------------------------ co-observed time

    def co_observed(self, lo: NDArray[np.intp], hi: NDArray[np.intp]) -> NDArray[np.float64]:
        """``W`` of pairs of tracks both seen now, from their sightings before this keyframe (decayed to now)."""
        first = self._log_first
        start = np.maximum(np.maximum(self._run_start[lo], self._run_start[hi]) - first, 0)
        out = self._suffix[np.minimum(start, self._suffix.size - 1)]
        if self._closed:
            closed = self._closed
            broken = np.flatnonzero([a in closed or b in closed for a, b in zip(lo.tolist(), hi.tolist(), strict=True)])
            for n in broken.tolist():
                out[n] = self._co_observed_runs(int(lo[n]), int(hi[n]))
        return out

    def _co_observed_runs(self, a: int, b: int) -> float:
        """Slow path of :meth:`co_observed` for tracks with gaps: intersect the two run lists."""
        now = self.keyframe
        runs_a = [*self._closed.get(a, []), (int(self._run_start[a]), now - 1)]
        runs_b = [*self._closed.get(b, []), (int(self._run_start[b]), now - 1)]
        first, total = self._log_first, 0.0
        last = self._suffix.size - 1
        for a0, a1 in runs_a:
            for b0, b1 in runs_b:
                lo, hi = max(a0, b0, first), min(a1, b1)
                if lo <= hi:
                    total += float(self._suffix[lo - first] - self._suffix[min(hi + 1 - first, last)])
        return total

    # ------------------------------------------------------------------ entries

    def observe(self, lo: NDArray[np.intp], hi: NDArray[np.intp], observation: NDArray[np.float64],
                weight: float, seen: NDArray[np.bool_], denominator_extra: float) -> NDArray[np.intp]:
        """Add one keyframe: ``W += weight`` for every entry of two seen tracks, ``S += weight * o`` for the
        candidate pairs ``(lo, hi)`` (slots, lo < hi; new entries start from :meth:`co_observed`), then prune.

        ``seen`` flags the slots seen this keyframe. Returns, per candidate, its position in the entry arrays.
        """
        key = lo.astype(np.int64) * _KEY + hi
        order = np.argsort(key, kind='stable')
        key, lo, hi, observation = key[order], lo[order], hi[order], observation[order]
        at = np.searchsorted(self.keys, key)
        found = at < self.keys.size
        found[found] = self.keys[at[found]] == key[found]
        if weight > 0:
            both = seen[self.keys >> _SHIFT] & seen[self.keys & _MASK]
            self.w[both] += weight
            self.s[at[found]] += weight * observation[found]
        fresh = ~found
        new_w = self.co_observed(lo[fresh], hi[fresh])
        new_s = np.zeros(int(fresh.sum()))
        if weight > 0:
            new_w += weight
            new_s += weight * observation[fresh]
        candidate = np.zeros(self.keys.size, dtype=bool)
        candidate[at[found]] = True
        keep = candidate | (self.s > PRUNE * (self.w + denominator_extra))
        keys = np.concatenate([self.keys[keep], key[fresh]])
        s = np.concatenate([self.s[keep], new_s])
        w = np.concatenate([self.w[keep], new_w])
        merge = np.argsort(keys, kind='stable')
        self.keys, self.s, self.w = keys[merge], s[merge], w[merge]
        position = np.empty(key.size, dtype=np.intp)
        position[order] = np.searchsorted(self.keys, key)
        return position

    def pairs(self) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """Slots ``(lo, hi)`` of every entry."""
        return (self.keys >> _SHIFT).astype(np.intp), (self.keys & _MASK).astype(np.intp)

    def lookup(self, slot_a: int, slot_b: int) -> tuple[float, float]:
        """``(S, W)`` of one pair (0, 0 when it has no entry)."""
        lo, hi = min(slot_a, slot_b), max(slot_a, slot_b)
        key = np.int64(lo) * _KEY + hi
        at = int(np.searchsorted(self.keys, key))
        if at < self.keys.size and self.keys[at] == key:
            return float(self.s[at]), float(self.w[at])
        return 0.0, 0.0

    def nbytes(self) -> int:
        """Bytes held by the arrays (entries, per-slot state, keyframe log)."""
        return int(self.keys.nbytes + self.s.nbytes + self.w.nbytes + self._run_start.nbytes
                   + self._last_seen.nbytes + self._suffix.nbytes) + 16 * len(self._log_t)


def decay_factor(dt: float, tau: float) -> float:
    """``exp(-dt / tau)`` for a positive step, 1 otherwise."""
    return math.exp(-dt / tau) if dt > 0 else 1.0
