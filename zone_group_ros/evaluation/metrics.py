"""Group-detection metrics: Adjusted Rand Index (the paper's measure, Section V.C) and group precision/recall/F1.

Labels are given per frame as ``{pedestrian id: group id}``. Every comparison uses only the pedestrians present
in both the prediction and the truth of a frame; frames with no such pedestrian are not compared.

Group matching follows the GCFF criterion of the group-detection literature: a predicted group G matches a true
group T when ``|G ∩ T| / max(|G|, |T|) >= t``, with t = 2/3 or t = 1; singletons count as groups. For t > 1/2 a
group can match at most one group of the other side, so the matches are unique. Precision, recall and F1 are
*pooled* over frames (true positives, predicted groups and true groups summed over all frames, then divided),
so frames with many groups weigh more; the per-frame ARI is averaged with equal frame weights, as in the paper.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from fractions import Fraction

from sklearn.metrics import adjusted_rand_score

FrameLabels = Mapping[int, int]
SequenceLabels = Mapping[int, Mapping[int, int]]

#: The two GCFF thresholds.
THRESHOLD_TWO_THIRDS = Fraction(2, 3)
THRESHOLD_ONE = Fraction(1)


def _common(pred: FrameLabels, truth: FrameLabels) -> list[int]:
    return sorted(set(pred) & set(truth))


def frame_ari(pred: FrameLabels, truth: FrameLabels) -> float | None:
    """Adjusted Rand Index of one frame over the common pedestrians (None when there are none).

    One common pedestrian, or identical partitions, give 1.0 (scikit-learn's convention).
    """
    ids = _common(pred, truth)
    if not ids:
        return None
    return float(adjusted_rand_score([truth[i] for i in ids], [pred[i] for i in ids]))


def groups_of(labels: FrameLabels, ids: list[int]) -> list[frozenset[int]]:
    """The groups (sets of pedestrian ids) of ``labels`` restricted to ``ids``."""
    members: dict[int, set[int]] = defaultdict(set)
    for i in ids:
        members[labels[i]].add(i)
    return [frozenset(m) for _, m in sorted(members.items())]


def matched_groups(pred: list[frozenset[int]], truth: list[frozenset[int]], threshold: Fraction) -> int:
    """Number of predicted groups that match a true group (``|G ∩ T| >= threshold * max(|G|, |T|)``).

    Exact rational arithmetic, so a group of 2 of 3 matches at t = 2/3.
    """
    if threshold <= Fraction(1, 2):
        raise ValueError(f'threshold must exceed 1/2 for unique matches, got {threshold}')
    count = 0
    for g in pred:
        for t in truth:
            if len(g & t) >= threshold * max(len(g), len(t)):
                count += 1
                break
    return count


@dataclass(frozen=True)
class GroupScore:
    """Pooled precision, recall and F1 at one threshold."""

    threshold: Fraction
    true_positives: int
    predicted: int
    truth: int

    @property
    def precision(self) -> float:
        """Matched predicted groups / predicted groups (0 when none were predicted)."""
        return self.true_positives / self.predicted if self.predicted else 0.0

    @property
    def recall(self) -> float:
        """Matched groups / true groups (0 when there are none)."""
        return self.true_positives / self.truth if self.truth else 0.0

    @property
    def f1(self) -> float:
        """Harmonic mean of precision and recall (0 when both are 0)."""
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0


@dataclass(frozen=True)
class Evaluation:
    """Metrics of a prediction against the truth over a sequence.

    Attributes
    ----------
    frames
        Frames compared (those with at least one common pedestrian).
    pedestrians
        Common pedestrian rows compared, summed over frames.
    ari_per_frame
        Frame number -> ARI.
    f1_two_thirds, f1_one
        Group scores at t = 2/3 and t = 1.
    predicted_groups_per_frame, true_groups_per_frame
        Frame number -> number of groups (over the common pedestrians).
    """

    frames: int
    pedestrians: int
    ari_per_frame: dict[int, float]
    f1_two_thirds: GroupScore
    f1_one: GroupScore
    predicted_groups_per_frame: dict[int, int]
    true_groups_per_frame: dict[int, int]

    @property
    def mean_ari(self) -> float:
        """Mean of the per-frame ARI (nan when no frame was compared)."""
        values = list(self.ari_per_frame.values())
        return sum(values) / len(values) if values else float('nan')

    @property
    def mean_group_count_error(self) -> float:
        """Mean over frames of |predicted groups - true groups| (nan when no frame was compared)."""
        if not self.frames:
            return float('nan')
        return sum(abs(self.predicted_groups_per_frame[f] - self.true_groups_per_frame[f])
                   for f in self.ari_per_frame) / self.frames


def evaluate(pred: SequenceLabels, truth: SequenceLabels) -> Evaluation:
    """Compare predicted group labels with the truth over every frame present in both.

    Parameters
    ----------
    pred, truth
        ``{frame: {pedestrian id: group id}}``.

    Returns
    -------
    Evaluation
        The per-frame ARI, the pooled group scores at t = 2/3 and t = 1 and the group counts.
    """
    ari: dict[int, float] = {}
    n_pred: dict[int, int] = {}
    n_truth: dict[int, int] = {}
    tp = {THRESHOLD_TWO_THIRDS: 0, THRESHOLD_ONE: 0}
    pedestrians = 0
    for frame in sorted(set(pred) & set(truth)):
        ids = _common(pred[frame], truth[frame])
        if not ids:
            continue
        pedestrians += len(ids)
        ari[frame] = float(adjusted_rand_score([truth[frame][i] for i in ids], [pred[frame][i] for i in ids]))
        g_pred, g_truth = groups_of(pred[frame], ids), groups_of(truth[frame], ids)
        n_pred[frame], n_truth[frame] = len(g_pred), len(g_truth)
        for threshold in tp:
            tp[threshold] += matched_groups(g_pred, g_truth, threshold)
    total_pred, total_truth = sum(n_pred.values()), sum(n_truth.values())
    return Evaluation(
        frames=len(ari), pedestrians=pedestrians, ari_per_frame=ari,
        f1_two_thirds=GroupScore(THRESHOLD_TWO_THIRDS, tp[THRESHOLD_TWO_THIRDS], total_pred, total_truth),
        f1_one=GroupScore(THRESHOLD_ONE, tp[THRESHOLD_ONE], total_pred, total_truth),
        predicted_groups_per_frame=n_pred, true_groups_per_frame=n_truth,
    )


#: The group-detection criteria of the end-to-end scores (half, 2/3, exact), as in the PANDA and JRDB-Group
#: evaluations: a predicted group G matches a true group T when |G ∩ T| >= t * max(|G|, |T|).
END_TO_END_THRESHOLDS: tuple[Fraction, ...] = (Fraction(1, 2), Fraction(2, 3), Fraction(1))


@dataclass(frozen=True)
class EndToEnd:
    """Scores against every true pedestrian and group, whether it was detected or not.

    Attributes
    ----------
    frames
        Labelled frames scored (every frame of the truth).
    true_pedestrians, found_pedestrians
        True pedestrian rows, and those present in the prediction (detected, matched to the truth, kept).
    scores
        Threshold -> pooled group precision / recall / F1. Predicted groups include the detections that match
        no true pedestrian (false positives make their groups larger); true groups include the members that
        were not detected, and a true group none of whose members was detected is simply missed.
    """

    frames: int
    true_pedestrians: int
    found_pedestrians: int
    scores: dict[Fraction, GroupScore]

    @property
    def pedestrian_recall(self) -> float:
        """Found / true pedestrian rows (nan when the truth is empty)."""
        return self.found_pedestrians / self.true_pedestrians if self.true_pedestrians else float('nan')


def one_to_one_matches(pred: list[frozenset[int]], truth: list[frozenset[int]], threshold: Fraction) -> int:
    """Largest number of one-to-one matches ``|G ∩ T| >= threshold * max(|G|, |T|)`` (needed at t = 1/2, where
    one group can meet the criterion with two of the other side; for t > 1/2 it equals :func:`matched_groups`)."""
    if not pred or not truth:
        return 0
    import numpy as np
    from scipy.optimize import linear_sum_assignment

    ok = np.array([[len(g & t) >= threshold * max(len(g), len(t)) for t in truth] for g in pred], dtype=float)
    rows, cols = linear_sum_assignment(ok, maximize=True)
    return int(ok[rows, cols].sum())


def end_to_end(pred: SequenceLabels, truth: SequenceLabels,
               thresholds: tuple[Fraction, ...] = END_TO_END_THRESHOLDS,
               keep: Mapping[int, Collection[int]] | None = None) -> EndToEnd:
    """Pedestrian recall and group precision / recall / F1 against all true groups, over every labelled frame.

    ``pred`` holds every predicted pedestrian (ids not in the truth are false detections); a frame of the truth
    without prediction counts its groups as missed. ``keep`` (frame -> ids) scores a subset, e.g. the pedestrians
    the far filter keeps or those within 20 m: every frame's truth and prediction are cut to those ids first (a
    true group is then its kept members; false detections count where the caller's ids include them).
    """
    tp = dict.fromkeys(thresholds, 0)
    n_pred = n_truth = true_peds = found = 0
    for frame, true_labels in truth.items():
        pred_labels = pred.get(frame, {})
        if keep is not None:
            ids = set(keep.get(frame, ()))
            true_labels = {i: g for i, g in true_labels.items() if i in ids}
            pred_labels = {i: g for i, g in pred_labels.items() if i in ids}
        g_truth = groups_of(true_labels, sorted(true_labels))
        g_pred = groups_of(pred_labels, sorted(pred_labels))
        true_peds += len(true_labels)
        found += len(set(true_labels) & set(pred_labels))
        n_pred += len(g_pred)
        n_truth += len(g_truth)
        for t in thresholds:
            tp[t] += one_to_one_matches(g_pred, g_truth, t)
    return EndToEnd(len(truth), true_peds, found, {t: GroupScore(t, tp[t], n_pred, n_truth) for t in thresholds})
