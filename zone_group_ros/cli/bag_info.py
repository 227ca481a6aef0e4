"""``zone-group bag-info``: what ``ros2 bag info`` prints, for rosbag2 MCAP/sqlite3 bags and truncated MCAP."""

from __future__ import annotations

import argparse
import sys
from datetime import datetime, timezone
from pathlib import Path

from zone_group_ros.bags.reader import SERVICE_EVENT_SUFFIX, BagReader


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
    """The ``ros2 bag info`` (Jazzy) style report of an open bag; service-event topics are listed apart."""
    storage = reader.storage + ('  (truncated: damaged or incomplete, read up to the damage)' if reader.truncated
                                else '')
    lines = [
        f'Files:             {", ".join(f.name for f in reader.files)}',
        f'Bag size:          {_size(reader.size_bytes)}',
        f'Storage id:        {storage}',
        f'ROS Distro:        {reader.ros_distro or "unknown"}',
        f'Duration:          {reader.duration_ns // 1_000_000_000}.{reader.duration_ns % 1_000_000_000:09d}s',
        f'Start:             {_time(reader.start_ns)}',
        f'End:               {_time(reader.end_ns)}',
        f'Messages:          {reader.message_count}',
    ]
    topics = sorted((t for t in reader.topics.values() if not t.is_service_event), key=lambda t: t.name)
    services = sorted((t for t in reader.topics.values() if t.is_service_event), key=lambda t: t.name)
    width = max((len(t.name) for t in topics), default=0)
    for i, info in enumerate(topics):
        label = 'Topic information: ' if i == 0 else ' ' * 19
        note = '' if info.msgdef else ' | (no definition in the bag)'
        lines.append(f'{label}Topic: {info.name:<{width}} | Type: {info.msgtype} | Count: {info.count} | '
                     f'Serialization Format: {info.serialization_format}{note}')
    if not topics:
        lines.append('Topic information: ')
    lines.append(f'Services:          {len(services)}')
    width = max((len(t.name) - len(SERVICE_EVENT_SUFFIX) for t in services), default=0)
    for i, info in enumerate(services):
        label = 'Service information: ' if i == 0 else ' ' * 21
        name = info.name[:-len(SERVICE_EVENT_SUFFIX)]
        lines.append(f'{label}Service: {name:<{width}} | Type: {info.msgtype[:-len("_Event")]} | '
                     f'Event Count: {info.count} | Serialization Format: {info.serialization_format}')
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
