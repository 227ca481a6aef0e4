"""Scores and reports: metrics (ARI, group F1), offline sequence evaluation, scores of recorded pipeline runs,
plots and the generated ``docs/results.md``.
"""

