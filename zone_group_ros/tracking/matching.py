"""Stable group ids: keyframe groups matched to tracked groups by member Jaccard and box IoU, optimally.

Methods that keep group ids over time themselves (:data:`PERSISTENT_ID_METHODS`, published with
``GroupArray.persistent_ids`` true) are not re-matched: :func:`match_given_ids` pairs each keyframe group with the
tracked group of the same id, and a new group keeps its own id.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from zone_group_ros.types import Group

#: Grouping methods whose group ids persist over keyframes (the grouping node sets GroupArray.persistent_ids for
#: exactly these); the tracker keeps their ids instead of matching.
PERSISTENT_ID_METHODS: frozenset[str] = frozenset({'temporal'})


def match_given_ids(groups: Sequence[Group], tracked: Sequence[Group]) -> dict[int, int]:
    """Index into ``groups`` -> id of the tracked group with the same id (persistent ids: no matching)."""
    known = {t.id for t in tracked}
    return {i: g.id for i, g in enumerate(groups) if g.id in known}


def jaccard(a: Sequence[int], b: Sequence[int]) -> float:
    """Jaccard index of two id sets (0 when both are empty)."""
    sa, sb = set(a), set(b)
    union = len(sa | sb)
    return len(sa & sb) / union if union else 0.0


def match_scores(groups: Sequence[Group], tracked: Sequence[Group], member_weight: float) -> NDArray[np.float64]:
    """Score matrix (len(groups), len(tracked)): member_weight * Jaccard + (1 - member_weight) * IoU.

    Whole arrays, the same arithmetic per pair as :func:`jaccard` and ``Box.iou`` (the same bits): a crowd's
    keyframe pairs 70 groups with 140 tracks, which per pair in Python cost 25 ms of the tracker node's worker
    (issue #21).
    """
    if not groups or not tracked:
        return np.zeros((len(groups), len(tracked)), dtype=np.float64)
    return member_weight * _jaccard_matrix(groups, tracked) + (1.0 - member_weight) * _iou_matrix(groups, tracked)


def _iou_matrix(groups: Sequence[Group], tracked: Sequence[Group]) -> NDArray[np.float64]:
    a = np.array([(g.box.x, g.box.y, g.box.w, g.box.h) for g in groups], dtype=np.float64)
    b = np.array([(t.box.x, t.box.y, t.box.w, t.box.h) for t in tracked], dtype=np.float64)
    ax, ay, aw, ah = (a[:, k, None] for k in range(4))
    bx, by, bw, bh = (b[None, :, k] for k in range(4))
    ix = np.maximum(0.0, np.minimum(ax + aw, bx + bw) - np.maximum(ax, bx))
    iy = np.maximum(0.0, np.minimum(ay + ah, by + bh) - np.maximum(ay, by))
    inter = ix * iy
    union = aw * ah + bw * bh - inter
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def _jaccard_matrix(groups: Sequence[Group], tracked: Sequence[Group]) -> NDArray[np.float64]:
    """Member-id set overlap of every pair, from one incidence matrix per side (ids deduplicated per group)."""
    sets_a = [set(g.member_ids) for g in groups]
    sets_b = [set(t.member_ids) for t in tracked]
    column: dict[int, int] = {}
    for members in (*sets_a, *sets_b):
        for m in members:
            column.setdefault(m, len(column))
    if not column:
        return np.zeros((len(groups), len(tracked)), dtype=np.float64)
    ia = np.zeros((len(groups), len(column)), dtype=np.int64)
    ib = np.zeros((len(tracked), len(column)), dtype=np.int64)
    for incidence, sets in ((ia, sets_a), (ib, sets_b)):
        for row, members in enumerate(sets):
            incidence[row, [column[m] for m in members]] = 1
    inter = ia @ ib.T
    union = ia.sum(axis=1)[:, None] + ib.sum(axis=1)[None, :] - inter
    return np.where(union > 0, inter / np.maximum(union, 1), 0.0)


def match_groups(groups: Sequence[Group], tracked: Sequence[Group], member_weight: float = 0.5,
                 min_score: float = 0.3) -> dict[int, int]:
    """Optimal one-to-one assignment of keyframe groups to tracked groups.

    Parameters
    ----------
    groups : sequence of Group
        The keyframe's (freshly clustered) groups.
    tracked : sequence of Group
        The tracked groups (``id`` = stable id, ``box`` at the keyframe, ``member_ids`` as last seen).
    member_weight : float
        Weight of the member Jaccard index; the box IoU gets 1 - member_weight.
    min_score : float
        Pairs scoring below this (or 0) stay unmatched.

    Returns
    -------
    dict
        Index into ``groups`` -> stable id of the matched tracked group.
    """
    if not groups or not tracked:
        return {}
    scores = match_scores(groups, tracked, member_weight)
    rows, cols = linear_sum_assignment(scores, maximize=True)
    return {int(r): tracked[int(c)].id for r, c in zip(rows, cols, strict=True)
            if scores[r, c] >= min_score and scores[r, c] > 0.0}

