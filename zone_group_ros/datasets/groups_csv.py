"""Group labels: the ``groups.csv`` files (header ``frame,id,group``) that the evaluation scores against."""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from pathlib import Path

from zone_group_ros.datasets.text import parse_int, read_text
from zone_group_ros.errors import DatasetError


def read_group_labels(path: Path) -> dict[int, dict[int, int]]:
    """Read a group-label CSV with header ``frame,id,group`` into ``{frame: {pedestrian id: group id}}``.

    Raises
    ------
    DatasetError
        If the file is missing, the header is not ``frame,id,group``, a row has a non-integer or the wrong
        number of fields, or a pedestrian appears twice in one frame.
    """
    path = Path(path)
    labels: dict[int, dict[int, int]] = {}
    reader = csv.reader(io.StringIO(read_text(path), newline=''))
    try:
        header = next(reader, None)
        if header is None or [h.strip() for h in header] != ['frame', 'id', 'group']:
            raise DatasetError(f'{path}:1: header must be frame,id,group, got {",".join(header or [])!r}')
        for row in reader:
            line_no = reader.line_num
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != 3:
                raise DatasetError(f'{path}:{line_no}: expected 3 fields frame,id,group, got {len(row)}')
            frame_no = parse_int(row[0], path, line_no, 'frame')
            ped = parse_int(row[1], path, line_no, 'id')
            group = parse_int(row[2], path, line_no, 'group')
            frame = labels.setdefault(frame_no, {})
            if ped in frame:
                raise DatasetError(f'{path}:{line_no}: pedestrian {ped} appears twice in frame {frame_no}')
            frame[ped] = group
    except csv.Error as exc:  # e.g. a field over csv's size limit, an unterminated quote
        raise DatasetError(f'{path}:{reader.line_num}: not a valid CSV row: {exc}') from None
    return dict(sorted(labels.items()))


def write_group_labels(path: Path, labels: Mapping[int, Mapping[int, int]]) -> None:
    """Write ``{frame: {id: group}}`` as a ``frame,id,group`` CSV (frames and ids ascending)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # what csv.writer writes for integers, joined in one string: a 1000-people crowd frame is 1000 rows
    lines = ['frame,id,group\n']
    for frame_no in sorted(labels):
        frame, number = labels[frame_no], int(frame_no)
        lines.extend(f'{number},{int(ped)},{int(frame[ped])}\n' for ped in sorted(frame))
    with path.open('w', encoding='utf-8', newline='') as fh:
        fh.write(''.join(lines))
