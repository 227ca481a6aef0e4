"""Text-file helpers the dataset readers share: UTF-8 reading with line numbers, number parsing, box checks.

Every error is a :class:`~zone_group_ros.errors.DatasetError` naming the file and the line number.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from pathlib import Path

from zone_group_ros.errors import DatasetError
from zone_group_ros.types import Box, Frame, Pedestrian


def read_text(path: Path) -> str:
    """A dataset text file as UTF-8 (a leading byte-order mark is dropped), with its lines split as ``\\n``.

    Raises
    ------
    DatasetError
        ``<path>: file not found`` / ``cannot read``, or ``<path>:<line>: not UTF-8 text (byte 0xff in column
        7)`` naming the first byte that is not UTF-8, instead of a UnicodeDecodeError traceback.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f'{path}: file not found')
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DatasetError(f'{path}: cannot read: {exc.strerror or exc}') from None
    try:
        return raw.decode('utf-8-sig')
    except UnicodeDecodeError as exc:
        line = raw.count(b'\n', 0, exc.start) + 1
        column = exc.start - (raw.rfind(b'\n', 0, exc.start) + 1) + 1
        raise DatasetError(f'{path}:{line}: not UTF-8 text (byte 0x{raw[exc.start]:02x} in column {column})') from None


def text_lines(path: Path) -> Iterator[tuple[int, str]]:
    """(line number, line) of a UTF-8 text file (see :func:`read_text`). Lines end at ``\\n`` only, as editors
    and ``grep -n`` count them (``str.splitlines`` would also split at form feeds and other separators)."""
    for line_no, line in enumerate(read_text(path).split('\n'), start=1):
        yield line_no, line.rstrip('\r')


def parse_float(value: str, path: Path, line_no: int, column: str) -> float:
    """``value`` as a finite float; DatasetError ``<path>:<line>: <column> 'v' is not a number`` otherwise."""
    try:
        out = float(value)
    except ValueError:
        raise DatasetError(f'{path}:{line_no}: {column} {value.strip()!r} is not a number') from None
    if not math.isfinite(out):
        raise DatasetError(f'{path}:{line_no}: {column} {value.strip()!r} is not finite')
    return out


def parse_int(value: str, path: Path, line_no: int, column: str) -> int:
    """``value`` as an integer (``3`` or ``3.0``); DatasetError naming the file, line and column otherwise."""
    out = parse_float(value, path, line_no, column)
    if out != int(out):
        raise DatasetError(f'{path}:{line_no}: {column} {value.strip()!r} is not an integer')
    return int(out)


def box_rows(path: Path, split: Callable[[str], list[str]]) -> Iterator[tuple[int, list[str]]]:
    """(line number, columns) of every non-blank line of a box file; DatasetError if the file is missing."""
    for line_no, line in text_lines(path):
        text = line.strip()
        if text:
            yield line_no, split(text)


def check_box(box: Box, path: Path, line_no: int) -> None:
    """The grouping core's box check (:meth:`~zone_group_ros.types.Box.problem`: finite, and edges and foot point
    within +-2**52 px) at read time, so that the error names the file and line."""
    problem = box.problem()
    if problem is not None:
        raise DatasetError(f'{path}:{line_no}: box {problem}')


def add_pedestrian(frames: dict[int, Frame], frame_no: int, pedestrian: Pedestrian, width: int, height: int) -> None:
    """Append a pedestrian to its frame, creating the frame on first use."""
    frame = frames.get(frame_no)
    if frame is None:
        frame = frames[frame_no] = Frame(index=frame_no, image_width=width, image_height=height)
    frame.pedestrians.append(pedestrian)
