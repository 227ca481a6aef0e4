"""The results of a batch run for people: the table ``zone-group batch`` prints, and markdown for the report.

:func:`render_batch` is the hook for ``zone-group report``: it takes a ``results.json`` (as a dict) and returns
markdown lines (a summary per method and setting with the spread over the inputs, the per-input ARI, the failed
inputs with their errors).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from zone_group_ros.batch.settings import setting_label

#: (figure, column head) of the summary tables.
SUMMARY_FIGURES = (('ari', 'ARI'), ('f1_half', 'F1 1/2'), ('f1_2_3', 'F1 2/3'), ('f1_1', 'F1 1'))


def _fmt(value: float | None, digits: int = 3) -> str:
    return '-' if value is None else f'{value:.{digits}f}'


def _mean_std(stats: Mapping[str, Any] | None) -> str:
    if not stats or stats.get('mean') is None:
        return '-'
    return f'{_fmt(stats["mean"])} ± {_fmt(stats["std"])}'


def _blocks(results: Mapping[str, Any]) -> list[tuple[str, Mapping[str, Any]]]:
    """(label, block) per setting: the sweep's ``by_setting`` blocks, or ``overall`` itself without a sweep."""
    overall = results.get('overall', {})
    if overall.get('by_setting'):
        return [(b['label'], b) for b in overall['by_setting']]
    return [('', overall)]


def format_table(results: Mapping[str, Any]) -> str:
    """The text table printed to stdout: per setting and method, mean ± std [min, max] of ARI and the F1s."""
    head = f'{"method":<10} {"ok":>4}  ' + '  '.join(f'{h + " mean±std [min, max]":<28}' for _, h in SUMMARY_FIGURES)
    lines: list[str] = []
    for label, block in _blocks(results):
        lines.append(f'setting {label}: ' if label else '')
        lines[-1] += f'{block.get("ok", 0)} ok, {block.get("failed", 0)} failed of {block.get("inputs", 0)} inputs'
        lines += [head, '-' * len(head)]
        for method, figures in block.get('methods', {}).items():
            cells = []
            for key, _ in SUMMARY_FIGURES:
                s = figures.get(key) or {}
                cells.append(f'{_mean_std(s) + " [" + _fmt(s.get("min")) + ", " + _fmt(s.get("max")) + "]":<28}'
                             if s.get('n') else f'{"-":<28}')
            n = max((figures.get(k, {}).get('n', 0) for k, _ in SUMMARY_FIGURES), default=0)
            lines.append(f'{method:<10} {n:>4}  ' + '  '.join(cells))
        lines.append('')
    lines.append('ARI over the matched pedestrians; F1 1/2, 2/3, 1: end to end, against all true groups. '
                 'std: population standard deviation over the ok inputs.')
    return '\n'.join(lines)


def _summary_table(block: Mapping[str, Any]) -> list[str]:
    heads = ' | '.join(f'{h} mean ± std' for _, h in SUMMARY_FIGURES)
    lines = [f'| method | inputs | {heads} | ARI min | ARI max |',
             '|---|---:|' + '---:|' * len(SUMMARY_FIGURES) + '---:|---:|']
    for method, figures in block.get('methods', {}).items():
        ari = figures.get('ari') or {}
        cells = ' | '.join(_mean_std(figures.get(k)) for k, _ in SUMMARY_FIGURES)
        lines.append(f'| {method} | {ari.get("n", 0)} | {cells} | {_fmt(ari.get("min"))} | {_fmt(ari.get("max"))} |')
    return lines


def _per_input_table(entries: Sequence[Mapping[str, Any]], sweep: bool) -> list[str]:
    methods = list(dict.fromkeys(m for e in entries for m in e.get('methods', {})))
    if not methods:
        return []
    setting_col = ' setting |' if sweep else ''
    lines = [f'| input |{setting_col} status | ' + ' | '.join(f'{m} ARI' for m in methods) + ' |',
             '|---|' + ('---|' if sweep else '') + '---|' + '---:|' * len(methods)]
    for e in entries:
        cells = ' | '.join(_fmt((e.get('methods', {}).get(m) or {}).get('ari')) for m in methods)
        setting = f' {setting_label(e.get("settings", {}))} |' if sweep else ''
        lines.append(f'| {e.get("name", "?")} |{setting} {e.get("status", "?")} | {cells} |')
    return lines


def render_batch(results: dict[str, Any], *, per_input: bool = True) -> list[str]:
    """Markdown lines of a batch run's ``results.json`` for ``zone-group report``.

    Parameters
    ----------
    results
        The parsed ``results.json``.
    per_input
        Also the table of every input's ARI per method (long for hundreds of inputs).
    """
    overall = results.get('overall', {})
    run = results.get('run', {})
    options = run.get('options', {})
    lines = [f'Batch run over {overall.get("inputs", 0)} input(s): {overall.get("ok", 0)} ok, '
             f'{overall.get("failed", 0)} failed; boxes {options.get("boxes", "?")}'
             + (f', {run.get("mode")} in {run["seconds"]:.1f} s' if run.get('seconds') is not None else '')
             + (' (interrupted: partial)' if run.get('interrupted') else '') + '.', '']
    for label, block in _blocks(results):
        if label:
            lines += [f'Setting `{label}` ({block.get("ok", 0)} ok, {block.get("failed", 0)} failed):', '']
        lines += [*_summary_table(block), '']
    lines += ['ARI over the matched pedestrians (the paper\'s measure); F1 1/2, 2/3, 1 end to end against all '
              'true groups; ± the population standard deviation over the ok inputs.', '']
    entries = results.get('inputs', [])
    if per_input:
        table = _per_input_table(entries, bool(overall.get('by_setting')))
        if table:
            lines += [*table, '']
    failed = [e for e in entries if e.get('status') != 'ok']
    if failed:
        lines.append('Failed inputs:')
        lines += [f'- `{e.get("name", "?")}`: {e.get("error", "")}' for e in failed]
        lines.append('')
    return lines


#: Columns of ``results.csv`` before the figures.
CSV_COLUMNS = ('name', 'path', 'kind', 'setting', 'status', 'error', 'boxes', 'frames', 'method')


def csv_rows(entries: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[dict[str, Any]]]:
    """``results.csv``'s header and rows: one row per input, setting and method (a failed input: one row without a
    method), the figures as columns in first-seen order (an undefined figure is empty)."""
    figures: dict[str, None] = {}
    rows: list[dict[str, Any]] = []
    for entry in entries:
        base = {'name': entry.get('name', ''), 'path': entry.get('path', ''), 'kind': entry.get('kind', ''),
                'setting': setting_label(entry.get('settings', {})), 'status': entry.get('status', ''),
                'error': entry.get('error', ''), 'boxes': entry.get('boxes', ''), 'frames': entry.get('frames', '')}
        methods = entry.get('methods') or {}
        if not methods:
            rows.append({**base, 'method': ''})
        for method, values in methods.items():
            figures.update(dict.fromkeys(values))
            rows.append({**base, 'method': method, **{k: ('' if v is None else v) for k, v in values.items()}})
    return [*CSV_COLUMNS, *figures], rows


def write_csv(path: Any, entries: Sequence[Mapping[str, Any]]) -> None:
    """Write ``results.csv`` (:func:`csv_rows`) for spreadsheets and pandas, with the csv module (quoting errors
    that hold commas or newlines)."""
    import csv

    header, rows = csv_rows(entries)
    with open(path, 'w', newline='', encoding='utf-8') as handle:
        writer = csv.DictWriter(handle, fieldnames=header, restval='')
        writer.writeheader()
        writer.writerows(rows)
