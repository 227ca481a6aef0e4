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
    """Score matrix (len(groups), len(tracked)): member_weight * Jaccard + (1 - member_weight) * IoU."""
    scores = np.zeros((len(groups), len(tracked)), dtype=np.float64)
    for i, g in enumerate(groups):
        for j, t in enumerate(tracked):
            scores[i, j] = member_weight * jaccard(g.member_ids, t.member_ids) + (1.0 - member_weight) * g.box.iou(t.box)
    return scores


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

