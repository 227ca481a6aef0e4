"""``zone-group bag-info``: what ``ros2 bag info`` prints, for rosbag2 MCAP/sqlite3 bags and truncated MCAP."""

from __future__ import annotations

import argparse
import sys
from datetime import datetime, timezone
from pathlib import Path

from zone_group_ros.bags.reader import BagReader


def _size(n: float) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.1f} {unit}' if unit != 'B' else f'{int(n)} B'
        n /= 1024
    return f'{n:.1f} GiB'  # pragma: no cover


def _time(ns: int) -> str:
    dt = datetime.fromtimestamp(ns / 1e9, tz=timezone.utc)
    return f'{dt:%b %d %Y %H:%M:%S}.{ns % 1_000_000_000:09d} ({ns // 1_000_000_000}.{ns % 1_000_000_000:09d})'


def format_info(reader: BagReader) -> str:
    """The ``ros2 bag info`` style report of an open bag."""
    lines = [
        f'Files:             {", ".join(f.name for f in reader.files)}',
        f'Bag size:          {_size(reader.size_bytes)}',
        f'Storage id:        {reader.storage}' + ('  (truncated: no footer)' if reader.truncated else ''),
        f'Duration:          {reader.duration_ns // 1_000_000_000}.{reader.duration_ns % 1_000_000_000:09d}s',
        f'Start:             {_time(reader.start_ns)}',
        f'End:               {_time(reader.end_ns)}',
        f'Messages:          {reader.message_count}',
    ]
    width = max((len(t) for t in reader.topics), default=0)
    for i, info in enumerate(sorted(reader.topics.values(), key=lambda t: t.name)):
        label = 'Topic information: ' if i == 0 else ' ' * 19
        note = '' if info.msgdef else ' | (no definition in the bag)'
        lines.append(f'{label}Topic: {info.name:<{width}} | Type: {info.msgtype} | Count: {info.count} | '
                     f'Serialization Format: cdr{note}')
    if not reader.topics:
        lines.append('Topic information: ')
    return '\n'.join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``BAG``."""
    parser.add_argument('bag', type=Path, metavar='BAG', help='rosbag2 folder, or a .mcap/.db3 file')


def run(args: argparse.Namespace) -> int:
    """Print the report; warnings on damage go to stderr."""
    with BagReader(args.bag) as reader:
        print(format_info(reader))
        for w in reader.warnings:
            print(f'warning: {w}', file=sys.stderr)
    return 0
