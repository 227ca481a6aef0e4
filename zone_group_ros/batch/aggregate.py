"""The ``overall`` block of ``results.json``: per method (and per setting of a sweep) the spread of each figure.

For every figure of every method: ``mean``, ``std`` (population standard deviation, ``ddof = 0``: the inputs are
the whole population the run is about), ``min``, ``max`` and ``n``, the number of ok inputs that have the figure
(a figure is ``null`` where it is undefined, e.g. an F1 without any true group). Failed inputs are counted, never
averaged. Plain Python (``statistics``) on purpose: a few hundred numbers need no NumPy, and the result must not
depend on its summation order.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping, Sequence
from typing import Any

from zone_group_ros.batch.settings import setting_label


def spread(values: Sequence[float]) -> dict[str, Any]:
    """``mean``, ``std``, ``min``, ``max`` (rounded to 4 places) and ``n`` of the values (``None`` when empty)."""
    if not values:
        return {'mean': None, 'std': None, 'min': None, 'max': None, 'n': 0}
    return {'mean': round(statistics.fmean(values), 4), 'std': round(statistics.pstdev(values), 4),
            'min': round(min(values), 4), 'max': round(max(values), 4), 'n': len(values)}


def method_stats(entries: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """``{method: {figure: spread}}`` over the ok entries (methods and figures in first-seen order)."""
    values: dict[str, dict[str, list[float]]] = {}
    for entry in entries:
        if entry.get('status') != 'ok':
            continue
        for method, figures in entry.get('methods', {}).items():
            per_method = values.setdefault(method, {})
            for figure, value in figures.items():
                bucket = per_method.setdefault(figure, [])
                if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
                    bucket.append(float(value))
    return {m: {f: spread(v) for f, v in figs.items()} for m, figs in values.items()}


def counts(entries: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    """``inputs``, ``ok`` and ``failed`` counts."""
    ok = sum(1 for e in entries if e.get('status') == 'ok')
    return {'inputs': len(entries), 'ok': ok, 'failed': len(entries) - ok}


def aggregate(entries: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The ``overall`` block.

    Returns
    -------
    dict
        ``inputs``, ``ok``, ``failed``, ``methods`` (over every ok entry) and, for a sweep (more than one
        setting), ``by_setting``: one block per setting with ``settings``, ``label``, the counts and ``methods``.
    """
    overall: dict[str, Any] = {**counts(entries), 'methods': method_stats(entries)}
    groups: dict[str, list[Mapping[str, Any]]] = {}
    settings: dict[str, Mapping[str, Any]] = {}
    for entry in entries:
        label = setting_label(entry.get('settings', {}))
        groups.setdefault(label, []).append(entry)
        settings.setdefault(label, entry.get('settings', {}))
    if len(groups) > 1:
        overall['by_setting'] = [{'settings': dict(settings[label]), 'label': label, **counts(group),
                                  'methods': method_stats(group)} for label, group in groups.items()]
    return overall
