"""Group tracking between detection keyframes: visual trackers, stable group ids, one output per frame.

The paper (Section III.D, "Object and group tracking") detects and groups pedestrians on a keyframe and follows
each group box with OpenCV's CSRT tracker on the frames in between (Table 5 compares tracking groups with
tracking individuals). This module does that on a live stream, where the groups of keyframe K arrive *after*
frames K+1, K+2, ... have come in, because detection and clustering take time.

Output policy (hold back keyframes)
-----------------------------------
Every input frame gets exactly one output, in input order:

* A frame between keyframes is tracked at once with the current trackers and returned by ``on_frame``.
* A keyframe (the first frame and every ``keyframe_interval``-th after it: frame counter % N == 0, the
  detector node's rule) and every frame after it are *held back* until the groups for that keyframe arrive.
  ``on_keyframe_groups`` then starts one tracker per group on the keyframe, returns the keyframe with its
  detected groups, and catches up through the held frames (returned as tracked), after which frames are
  followed live again. The latency this costs is the detection + grouping time of one keyframe (the held
  frames are released all at once when the groups come), on keyframes and the frames right after them only.
* The wait is bounded: when ``buffer_size`` frames are held, or when the caller decides that it has waited
  long enough (``release_pending``; the tracker node calls it after ``keyframe_wait_timeout`` seconds), the
  held frames are tracked with the trackers of the previous keyframe and returned with ``keyframe=False``.
  Groups that arrive later for a frame that is still in the buffer are not lost: the trackers are restarted
  on that frame and silently catch up to the newest frame. Groups for a keyframe *later* than the pending one
  give up the pending one at once (results come in order from one pipeline).
* Groups are matched to frames by stamp, not by counter, so a keyframe the tracker did not expect still
  resets the trackers, and the counter's phase is re-synchronised to it (when one subscriber lost a frame
  that the other got, the counters differ; frames held for a keyframe that was not one are then released); groups whose frame is no longer buffered are counted in ``stats.stale_results``;
  groups that arrive before their frame are kept (a few) until it comes.

With ``keyframe_interval = 0`` nothing is held: no latency, and keyframe groups are applied as late results.

Overload (the caller decides; the tracker node's ``max_latency`` policy): ``on_frame(..., coast=True)`` takes a
frame without updating the trackers on it (it need not even be decoded, unless it is a keyframe) and outputs
it with the last known boxes, source COASTED; ``release_pending`` gives up a keyframe wait early. Late keyframe
groups re-track at most ``catchup_frames`` of the frames already published after the keyframe.
A stamp not after the previous one raises ``TrackingError``; ``reset`` (a jump back in time) starts afresh.

Stable ids: each keyframe's groups are matched to the tracked (and recently lost) groups by member-id overlap
(Jaccard) and box IoU with an optimal assignment (``scipy.optimize.linear_sum_assignment``); unmatched groups
get new ids and tracks that no keyframe matched for ``max_misses`` keyframes in a row are retired. Note that a
detector's pedestrian ids are per-frame indices, so the member term only helps with tracked or ground-truth
pedestrian ids; ``member_weight`` sets the balance.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.errors import TrackingError
from zone_group_ros.tracking.config import (
    GroupSource,
    TrackedFrame,
    TrackedGroup,
    TrackingConfig,
    TrackingStats,
)
from zone_group_ros.tracking.flow_pass import update_trackers
from zone_group_ros.tracking.matching import PERSISTENT_ID_METHODS, match_given_ids, match_groups
from zone_group_ros.tracking.overload import cap_updates
from zone_group_ros.tracking.tracks import Frame, Track, clip, safe_init, safe_update, scaled
from zone_group_ros.tracking.visual import TrackerFactory, TrackerMaker, VisualTracker
from zone_group_ros.types import Box, Group, Pedestrian

_STAMP_TOLERANCE = 1e-6  # seconds; stamps are matched with this tolerance (float sec + nsec * 1e-9)
_MAX_EARLY_RESULTS = 8


class GroupTracker:
    """Follow keyframe groups through the frames in between, with stable ids (see the module docstring).

    Parameters
    ----------
    config : TrackingConfig
        Settings (validated here).
    tracker_factory : callable, optional
        (backend, scale) -> VisualTracker; ``TrackerMaker()`` (OpenCV, flow boxes in one pass) by default.
    """

    def __init__(self, config: TrackingConfig | None = None, tracker_factory: TrackerFactory | None = None) -> None:
        self.config = config if config is not None else TrackingConfig()
        self.config.validate()
        self._factory: TrackerFactory = tracker_factory if tracker_factory is not None else TrackerMaker()
        self._buffer: deque[Frame] = deque(maxlen=self.config.buffer_size)
        self._pending: Frame | None = None
        self._early: dict[float, tuple[list[Group], str, list[Pedestrian] | None]] = {}
        self._tracks: dict[int, Track] = {}
        self._next_id = 0
        self._count = 0
        self._method = ''
        self._keyframe_index = -1
        self._phase = 0  # counter of the latest frame that got keyframe groups, modulo keyframe_interval
        self._lost_now: list[int] = []
        self._pool: ThreadPoolExecutor | None = None
        self._make_pool()
        self.stats = TrackingStats()

    # ------------------------------------------------------------------ public API

    def reconfigure(self, config: TrackingConfig) -> list[TrackedFrame]:
        """Apply new settings; backend and scale take effect on the next keyframe. Returns frames released."""
        config.validate()
        old = self.config
        self.config = config
        out: list[TrackedFrame] = []
        if config.threads != old.threads:
            self._make_pool()
        if config.buffer_size != old.buffer_size:
            while self._pending is not None and self._n_held() > config.buffer_size:
                out += self._release_until(None)
            self._buffer = deque(self._buffer, maxlen=config.buffer_size)
        return out

    def close(self) -> None:
        """Stop the worker threads."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def __enter__(self) -> GroupTracker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def pending_index(self) -> int | None:
        """Counter of the keyframe whose groups are awaited (frames held back), or None."""
        return self._pending.index if self._pending is not None else None

    @property
    def track_ids(self) -> list[int]:
        """Stable ids known now (tracked or remembered), sorted."""
        return sorted(self._tracks)

    @property
    def next_is_keyframe(self) -> bool:
        """Whether the next frame given to ``on_frame`` will be a keyframe (it must then carry its image)."""
        interval = self.config.keyframe_interval
        return interval > 0 and (self._count - self._phase) % interval == 0

    @property
    def last_stamp(self) -> float | None:
        """Stamp of the newest frame taken, or None."""
        return self._buffer[-1].stamp if self._buffer else None

    def on_frame(self, stamp: float, image: NDArray[np.uint8] | None, tag: Any = None,
                 size: tuple[int, int] | None = None, coast: bool = False) -> list[TrackedFrame]:
        """Take the next frame; return the outputs that are ready (in order, possibly none or several).

        Parameters
        ----------
        stamp : float
            Frame stamp (seconds), after the previous frame's; an earlier one is a jump back in time (see
            ``reset``: the caller decides, this raises).
        image : (H, W, 3) uint8 array or None
            The frame; None only with ``coast`` on a frame that is not a keyframe (``next_is_keyframe``).
        tag
            Anything, returned with the frame's output (the tracker node passes the image header).
        size : (width, height), optional
            The camera image's size, when ``image`` is None or was decoded smaller (reduced JPEG decode; boxes
            are always in the camera image's pixels).
        coast : bool
            Overload: do not update the trackers on this frame; its output carries the last known boxes with
            source COASTED (``stats.coasted_frames`` counts them).

        Raises
        ------
        TrackingError
            When the image is not an (H, W, 3) uint8 array (or None without coast / on a keyframe), or the
            stamp is not after the previous frame's.
        """
        if image is None:
            if not coast or self.next_is_keyframe or size is None or min(size) < 1:
                raise TrackingError('a frame without its image must be a coasted non-keyframe with a size')
            width, height = int(size[0]), int(size[1])
        elif not (isinstance(image, np.ndarray) and image.ndim == 3 and image.shape[2] == 3
                  and image.dtype == np.uint8 and image.shape[0] > 0 and image.shape[1] > 0):
            shape = getattr(image, 'shape', None)
            dtype = getattr(image, 'dtype', type(image).__name__)
            raise TrackingError(f'expected an (H, W, 3) uint8 image, got shape {shape} dtype {dtype}')
        elif size is not None:  # decoded smaller than the camera's size (reduced JPEG decode)
            width, height = int(size[0]), int(size[1])
            if not (0 < image.shape[1] <= width and 0 < image.shape[0] <= height):
                raise TrackingError(f'image {image.shape[1]}x{image.shape[0]} is larger than its size {size}')
        else:
            height, width = int(image.shape[0]), int(image.shape[1])
        if not math.isfinite(stamp):
            raise TrackingError(f'frame stamp {stamp} is not finite')
        if self._buffer and stamp <= self._buffer[-1].stamp:
            raise TrackingError(f'frame stamp {stamp:.9f} is not after the previous frame stamp '
                                f'{self._buffer[-1].stamp:.9f}')
        out: list[TrackedFrame] = []
        while self._pending is not None and self._n_held() >= self.config.buffer_size:
            out += self._release_until(None)
        frame = Frame(index=self._count, stamp=float(stamp), image=image, tag=tag,
                       is_keyframe=self.next_is_keyframe, size=(width, height), coast=coast)
        self._count += 1
        self.stats.frames_in += 1
        self._buffer.append(frame)
        if self._pending is None and frame.is_keyframe:
            self._pending = frame
        early = self._pop_early(frame.stamp)
        if early is not None:
            out += self._resolve(frame, *early)
        elif self._pending is None:
            self._advance(frame)
            out.append(self._emit(frame))
        return out

    def on_keyframe_groups(self, stamp: float, groups: Sequence[Group], method: str = '',
                           pedestrians: Sequence[Pedestrian] | None = None,
                           catchup_frames: int | None = None) -> list[TrackedFrame]:
        """Take the groups clustered on the frame with this stamp; return the outputs that are now ready.

        Parameters
        ----------
        stamp : float
            Stamp of the keyframe the groups were found on (seconds).
        groups : sequence of Group
            The keyframe's groups (ids are the grouping node's 0..K-1; stable ids are assigned here).
        method : str
            Clustering method name, copied into the outputs.
        pedestrians : sequence of Pedestrian, optional
            The keyframe's pedestrians (member boxes); required when ``track_individuals`` is set.
        catchup_frames : int, optional
            Overrides ``config.catchup_frames`` for this result (the node asks for less under overload).

        Raises
        ------
        TrackingError
            When a group box is not finite or not positive, or member boxes are missing in
            ``track_individuals`` mode.
        """
        group_list = list(groups)
        for g in group_list:
            b = g.box
            if not (all(math.isfinite(v) for v in (b.x, b.y, b.w, b.h)) and b.w > 0 and b.h > 0):
                raise TrackingError(f'group {g.id} has an invalid box (x={b.x}, y={b.y}, w={b.w}, h={b.h})')
        if self.config.track_individuals and pedestrians is None:
            raise TrackingError('track_individuals needs the keyframe pedestrians (member boxes)')
        peds = list(pedestrians) if pedestrians is not None else None
        frame = self._find(float(stamp))
        if frame is not None and frame.image is None:  # a frame coasted without decoding: cannot start on it
            self.stats.stale_results += 1
            return []
        if frame is None:
            if not self._buffer or stamp > self._buffer[-1].stamp + _STAMP_TOLERANCE:
                self._early[float(stamp)] = (group_list, method, peds)
                while len(self._early) > _MAX_EARLY_RESULTS:
                    del self._early[min(self._early)]
            else:
                self.stats.stale_results += 1
            return []
        return self._resolve(frame, group_list, method, peds, catchup_frames)

    def release_pending(self, coast: bool = False) -> list[TrackedFrame]:
        """Stop waiting for the pending keyframe's groups: track (or, with ``coast``, coast: no tracker update)
        and return the frames held back for it."""
        return self._release_until(None, coast=coast) if self._pending is not None else []

    @property
    def pending_tag(self) -> Any:
        """The tag of the keyframe whose groups are awaited, or None."""
        return self._pending.tag if self._pending is not None else None

    def reset(self) -> list[TrackedFrame]:
        """Forget every track and buffered frame (a jump back in time: a camera clock reset, a looped bag).

        The frames held back are released first (tracked with the current trackers) and returned, so that
        each still gets its output; ids keep counting up, so an id is never reused for another group.
        """
        out = self.release_pending()
        while self._pending is not None:
            out += self._release_until(None)
        self._buffer.clear()
        self._early.clear()
        self._tracks.clear()
        self._lost_now = []
        self._keyframe_index = -1
        self._phase = self._count % self.config.keyframe_interval if self.config.keyframe_interval else 0
        self.stats.time_resets += 1
        return out

    # ------------------------------------------------------------------ internals

    def _make_pool(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        if self.config.threads > 1:
            self._pool = ThreadPoolExecutor(max_workers=self.config.threads, thread_name_prefix='group-tracker')

    def _map(self, fn: Callable[[Any], Any], items: list[Any]) -> list[Any]:
        if self._pool is None or len(items) < 2:
            return [fn(item) for item in items]
        return list(self._pool.map(fn, items))

    def _n_held(self) -> int:
        return sum(1 for f in self._buffer if not f.emitted)

    def _held(self) -> Iterator[Frame]:
        return (f for f in list(self._buffer) if not f.emitted)

    def _find(self, stamp: float) -> Frame | None:
        for f in self._buffer:
            if abs(f.stamp - stamp) <= _STAMP_TOLERANCE:
                return f
        return None

    def _pop_early(self, stamp: float) -> tuple[list[Group], str, list[Pedestrian] | None] | None:
        for key in list(self._early):
            if abs(key - stamp) <= _STAMP_TOLERANCE:
                return self._early.pop(key)
        for key in [k for k in self._early if k < stamp]:  # their frame never came
            del self._early[key]
            self.stats.stale_results += 1
        return None

    def _work_image(self, frame: Frame, scale: float) -> NDArray[np.uint8]:
        """The frame at ``scale`` x its full size (the image may have been decoded smaller already)."""
        image = frame.image
        assert image is not None
        # an explicit size of at least 1 x 1: fx/fy on a tiny image would ask cv2.resize for an empty one
        size = (max(1, int(round(frame.size[0] * scale))), max(1, int(round(frame.size[1] * scale))))
        if (image.shape[1], image.shape[0]) == size:
            return image
        return cv2.resize(image, size, interpolation=cv2.INTER_AREA)  # type: ignore[return-value]

    def _release_until(self, limit: int | None, coast: bool = False) -> list[TrackedFrame]:
        """Give up waiting: track the held frames with the current tracks and emit them.

        Up to frame counter ``limit`` (exclusive), or, when None, up to the next held keyframe after the
        pending one, which then becomes the pending keyframe.
        """
        out: list[TrackedFrame] = []
        first = True
        self._pending = None
        for f in self._held():
            if limit is not None and f.index >= limit:
                self._pending = f
                break
            if limit is None and not first and f.is_keyframe:
                self._pending = f
                break
            if f.is_keyframe:
                self.stats.keyframes_given_up += 1
            first = False
            f.coast = f.coast or coast
            self._advance(f)
            out.append(self._emit(f))
        return out

    def _resolve(self, frame: Frame, groups: list[Group], method: str,
                 pedestrians: list[Pedestrian] | None, catchup: int | None = None) -> list[TrackedFrame]:
        out: list[TrackedFrame] = []
        if self._pending is not None and self._pending.index < frame.index:
            out += self._release_until(frame.index)
        # the boxes followed live up to the newest published frame, for a late result whose re-tracking loses one
        live = {t.id: t.box for t in self._tracks.values() if t.active}
        self._apply(frame, groups, method, pedestrians)
        if not frame.emitted:
            out.append(self._emit(frame))
        # Re-synchronise the keyframe counter with the detector's: a frame lost by one subscriber and not by
        # the other shifts the counters. Held frames that are no longer keyframes are released below.
        interval = self.config.keyframe_interval
        if interval > 0:
            self._phase = frame.index % interval
            for f in self._buffer:
                if not f.emitted:
                    f.is_keyframe = (f.index - self._phase) % interval == 0
        self._pending = None  # the first held keyframe after this one, if any, becomes pending below
        later = [f for f in self._buffer if f.index > frame.index]
        # already published frames are only re-tracked (silently) up to catchup_frames of the newest
        published = [f for f in later if f.emitted and f.image is not None]
        limit = self.config.catchup_frames if catchup is None else catchup
        if 0 < limit < len(published):  # evenly spaced, ending on the newest: equal jumps for the trackers
            published = [published[round((j + 1) * len(published) / limit) - 1] for j in range(limit)]
        retrack = {id(f) for f in published}
        matched = {t.id for t in self._tracks.values() if t.active}  # the keyframe's groups, started on it
        for f in later:
            if not f.emitted and f.is_keyframe:
                self._pending = f
                break
            if f.emitted and id(f) not in retrack:
                continue
            self._advance(f)
            if published and f is published[-1]:
                self._keep_live(live, matched, f)
            if not f.emitted:
                out.append(self._emit(f))
        return out

    def _keep_live(self, live: dict[int, Box], matched: set[int], frame: Frame) -> None:
        """After re-tracking a late keyframe's groups up to the newest published ``frame``: a group of the keyframe
        whose re-tracking failed on the way (a jump of several frames per catch-up step, a small box) but that the
        live tracking still followed goes on from its live box, restarted on ``frame``, instead of vanishing (it
        was published there a moment ago; losing it cost the 30 fps live demo half its groups and most of its id
        switches)."""
        cfg = self.config
        restored = [t for t in self._tracks.values()
                    if t.id in matched and t.id in live and not t.active and frame.image is not None]
        if not restored:
            return
        work = self._work_image(frame, cfg.scale)
        for t in restored:
            box = live[t.id]
            tracker = self._factory(cfg.backend, cfg.scale)
            if not safe_init(tracker, work, scaled(box, cfg.scale)):
                continue
            t.box, t.active, t.scale, t.last_stamp = box, True, cfg.scale, frame.stamp
            t.trackers, t.member_boxes = {-1: tracker}, {-1: box}
            t.history.append((frame.index, box))
            if t.id in self._lost_now:
                self._lost_now.remove(t.id)
            self.stats.kept_live += 1

    def _apply(self, frame: Frame, groups: list[Group], method: str, pedestrians: list[Pedestrian] | None) -> None:
        """Match the keyframe groups to the tracks, (re)start the trackers on the keyframe, retire the missed."""
        cfg = self.config
        self._method = method
        tracks = list(self._tracks.values())
        tracked = [Group(t.id, t.box_at(frame.index), t.member_ids, t.zone) for t in tracks]
        persistent = method in PERSISTENT_ID_METHODS  # the grouping keeps its ids: keep them, do not re-match
        assignment = (match_given_ids(groups, tracked) if persistent
                      else match_groups(groups, tracked, cfg.member_weight, cfg.min_match_score))
        matched_ids = set(assignment.values())
        for t in tracks:
            if t.id not in matched_ids:
                t.misses += 1
                t.active = False
                t.trackers = {}
                if t.misses >= cfg.max_misses:
                    del self._tracks[t.id]
        ped_boxes = {p.id: p.box for p in pedestrians} if pedestrians is not None else {}
        width, height = frame.size
        work = self._work_image(frame, cfg.scale)
        inits: list[tuple[VisualTracker, Box]] = []
        for i, g in enumerate(groups):
            clipped = clip(g.box, width, height)
            if clipped is None:  # less than a pixel of it inside the image: nothing to track
                self.stats.groups_skipped += 1
                if i in assignment:
                    self._tracks[assignment[i]].active = False
                continue
            box = clipped
            if i in assignment:
                t = self._tracks[assignment[i]]
                t.member_ids, t.zone, t.box = tuple(g.member_ids), g.zone, box
                t.misses, t.active = 0, True
            else:
                t = Track(id=g.id if persistent else self._next_id, member_ids=tuple(g.member_ids), zone=g.zone,
                           box=box, first_index=frame.index, first_stamp=frame.stamp, scale=cfg.scale,
                           last_stamp=frame.stamp, history=deque(maxlen=max(2, cfg.buffer_size)))
                self._next_id = max(self._next_id, t.id) + 1 if persistent else self._next_id + 1
                self._tracks[t.id] = t
            t.scale, t.last_stamp = cfg.scale, frame.stamp
            # a late result rewinds the track to its keyframe: forget the boxes tracked after it
            t.history = deque([(j, b) for j, b in t.history if j < frame.index], maxlen=t.history.maxlen)
            t.history.append((frame.index, box))
            t.trackers, t.member_boxes = {}, {}
            if cfg.track_individuals:
                for m in g.member_ids:
                    member = clip(ped_boxes[m], width, height) if m in ped_boxes else None
                    if member is not None:  # NaN / outside boxes are left to the group box
                        t.member_boxes[m] = member
            if not t.member_boxes:
                t.member_boxes[-1] = box
            for key, mbox in t.member_boxes.items():
                tracker = self._factory(cfg.backend, cfg.scale)
                t.trackers[key] = tracker
                inits.append((tracker, scaled(mbox, cfg.scale)))
        refused = {id(job[0]) for job, ok in zip(inits, self._map(lambda job: safe_init(job[0], work, job[1]), inits),
                                                 strict=True) if not ok}
        if refused:  # OpenCV refused to start (a tiny box or image): the group is lost on the next frame
            for t in self._tracks.values():
                t.trackers = {k: tr for k, tr in t.trackers.items() if id(tr) not in refused}
        self._keyframe_index = frame.index
        self.stats.keyframes_applied += 1

    def _advance(self, frame: Frame) -> None:
        """Update every active track's trackers on ``frame``; failed tracks go inactive and are reported."""
        self._lost_now = []
        if frame.coast or frame.image is None:
            self.stats.coasted_frames += 1
            return
        active = cap_updates([t for t in self._tracks.values() if t.active], self.config.max_groups_per_frame, self.stats)
        if not active:
            return
        width, height = frame.size
        works: dict[float, NDArray[np.uint8]] = {}
        jobs: list[tuple[Track, int, VisualTracker, NDArray[np.uint8]]] = []
        for t in active:
            if t.scale not in works:
                works[t.scale] = self._work_image(frame, t.scale)
            jobs.extend((t, key, tr, works[t.scale]) for key, tr in t.trackers.items())
        results = update_trackers([j[2] for j in jobs], [j[3] for j in jobs],  # flow: one pass for all boxes
                                  lambda pairs: self._map(lambda pair: safe_update(*pair), pairs))
        self.stats.tracker_updates += len(jobs)
        new_boxes: dict[int, dict[int, Box]] = {t.id: {} for t in active}
        for (t, key, _tr, _w), res in zip(jobs, results, strict=True):
            clipped = clip(scaled(res, 1.0 / t.scale), width, height) if res is not None else None
            if clipped is not None:
                new_boxes[t.id][key] = clipped
        alpha = self.config.velocity_smoothing
        for t in active:
            boxes = new_boxes[t.id]
            for key in [k for k in t.trackers if k not in boxes]:  # a member's tracker failed: drop it
                del t.trackers[key]
                t.member_boxes.pop(key, None)
            if not boxes:
                t.active = False
                t.trackers = {}
                self._lost_now.append(t.id)
                self.stats.tracker_failures += 1
                continue
            t.member_boxes = boxes
            new_box = Box.union(list(boxes.values()))
            dt = frame.stamp - t.last_stamp
            if dt > 0:
                (cx0, cy0), (cx1, cy1) = t.box.center, new_box.center
                inst = ((cx1 - cx0) / dt, (cy1 - cy0) / dt)
                if t.has_velocity:
                    inst = (alpha * inst[0] + (1 - alpha) * t.velocity[0], alpha * inst[1] + (1 - alpha) * t.velocity[1])
                t.velocity, t.has_velocity = inst, True
            t.box, t.last_stamp = new_box, frame.stamp
            t.history.append((frame.index, new_box))

    def _emit(self, frame: Frame) -> TrackedFrame:
        keyframe = frame.index == self._keyframe_index
        source = GroupSource.DETECTED if keyframe else GroupSource.COASTED if frame.coast else GroupSource.TRACKED
        groups = tuple(
            TrackedGroup(group=Group(t.id, t.box, t.member_ids, t.zone), source=GroupSource.COASTED if t.skipped
                         and not keyframe else source, age_frames=frame.index - t.first_index,
                         age_sec=frame.stamp - t.first_stamp, velocity=t.velocity)
            for t in sorted(self._tracks.values(), key=lambda t: t.id) if t.active
        )
        lost = tuple(self._lost_now) if not keyframe else ()
        self._lost_now = []
        frame.emitted = True
        self.stats.frames_out += 1
        out = TrackedFrame(stamp=frame.stamp, index=frame.index, keyframe=keyframe, method=self._method,
                           groups=groups, lost_ids=lost, image_width=frame.size[0],
                           image_height=frame.size[1], tag=frame.tag)
        return out


__all__ = ['GroupSource', 'GroupTracker', 'TrackedFrame', 'TrackedGroup', 'TrackingConfig', 'TrackingStats']
