"""Scores and reports: metrics (ARI, group F1), offline sequence evaluation, scores of recorded pipeline runs
(``online``, ``recording``), detector recall (``detection``), ground-position errors (``locate``,
``ground_compare``), proposed group labels (``labels``), the real-time table (``realtime``), plots and the
Markdown of ``docs/results.md`` (``report``; the command is ``zone_group_ros.cli.report``).
"""
