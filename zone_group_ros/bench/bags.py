"""``zone-group bench bags``: converter and player throughput on a synthetic 1080p sequence.

Generates a synthetic MOT17-format sequence (default 600 frames, 1920x1080, 30 fps, from
:mod:`zone_group_ros.datasets.synth_scene`), converts it to an MCAP bag, then plays the bag as fast as the player can
(``rate`` far above real time) to a recorder in another process (``zone-group record``, the realistic load:
a reliable subscriber that receives every byte), and at ``--rate 3`` to check that 3x real time is held.
Prints frames per second and MB/s; asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options, all with defaults."""
    parser.add_argument('--frames', type=int, default=600, help='frames of the synthetic sequence (default 600)')
    parser.add_argument('--size', default='1920x1080', help='image size WxH (default 1920x1080)')
    parser.add_argument('--fps', type=float, default=30.0, help='sequence frame rate (default 30)')
    parser.add_argument('--domain-id', type=int, default=149, help='ROS_DOMAIN_ID for the player test (default 149)')
    parser.add_argument('--keep', type=Path, default=None, help='keep the sequence and bags in this folder')
    parser.add_argument('--no-subscriber', action='store_true', help='play with no recorder listening')


def _play(bag: Path, rate: float, env: dict[str, str], topics: list[str], tmp: Path, name: str,
          subscriber: bool) -> tuple[float, int, float]:
    """Play ``bag`` at ``rate``; returns (seconds, messages, MB) as the player reports them."""
    from zone_group_ros.bags.reader import BagReader

    rec = None
    if subscriber:
        rec = subprocess.Popen([sys.executable, '-m', 'zone_group_ros.cli.main', 'record', '--topics', *topics,
                                '--out', str(tmp / name)], env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
    try:
        cmd = [sys.executable, '-c',
               'import sys, time, rclpy\n'
               'from rclpy.parameter import Parameter\n'
               'from zone_group_ros.ros.tools.bag_player_node import BagPlayerNode\n'
               'rclpy.init()\n'
               f'ov = [Parameter("bag", value={str(bag)!r}), Parameter("rate", value={rate!r}),'
               f' Parameter("wait_for_subscribers", value={1 if subscriber else 0}), Parameter("wait_timeout", value=60.0)]\n'
               'node = BagPlayerNode(parameter_overrides=ov)\n'
               'rclpy.spin_until_future_complete(node, node.done)\n'
               's = node.done.result()\n'
               'print(s.seconds, s.messages, s.bytes / 1e6)\n'
               'node.destroy_node(); rclpy.try_shutdown()\n']
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900, check=True)
        seconds, messages, mb = out.stdout.split()
    finally:
        if rec is not None:
            time.sleep(1.0)
            rec.send_signal(2)
            _, err = rec.communicate(timeout=120)
    if rec is not None:
        with BagReader(tmp / name) as reader:
            got = reader.message_count
        print(f'  recorder received {got} of {messages} messages ({err.strip().splitlines()[-1] if err else ""})')
        shutil.rmtree(tmp / name, ignore_errors=True)
    return float(seconds), int(messages), float(mb)


def run(args: argparse.Namespace) -> int:
    """Generate, convert, play; print the figures."""
    from zone_group_ros.bags.convert import TOPIC_COMPRESSED, convert_sequence
    from zone_group_ros.bags.reader import BagReader
    from zone_group_ros.datasets.groups_csv import read_group_labels
    from zone_group_ros.datasets.mot import open_mot_sequence
    from zone_group_ros.datasets.synth import generate_sequence
    from zone_group_ros.datasets.synth_scene import SynthConfig

    width, height = (int(v) for v in args.size.lower().split('x'))
    tmp = Path(tempfile.mkdtemp(prefix='zone-group-bench-bags-')) if args.keep is None else args.keep
    tmp.mkdir(parents=True, exist_ok=True)
    try:
        seq_dir = tmp / 'seq'
        t0 = time.perf_counter()
        generate_sequence(seq_dir, SynthConfig(frames=args.frames, width=width, height=height, fps=args.fps,
                                               seed=0, name='BENCH-01'))
        gen_s = time.perf_counter() - t0
        jpeg_mb = sum(p.stat().st_size for p in (seq_dir / 'img1').iterdir()) / 1e6
        print(f'synthetic sequence: {args.frames} frames {width}x{height} @ {args.fps:g} fps, '
              f'{jpeg_mb:.0f} MB of JPEG, generated in {gen_s:.1f} s')

        seq = open_mot_sequence(seq_dir)
        stats = convert_sequence(seq, tmp / 'bag', labels=read_group_labels(seq_dir / 'groups.csv'),
                                 progress=False)
        print(f'convert: {stats.frames} frames in {stats.seconds:.2f} s = {stats.fps:.0f} frames/s, '
              f'{stats.mb_per_s:.0f} MB/s ({stats.bytes_written / 1e6:.0f} MB of payload)')

        with BagReader(tmp / 'bag') as reader:
            duration = (reader.duration_ns / 1e9) + 1.0 / args.fps
            topics = sorted(reader.topics)
            t0 = time.perf_counter()
            n = sum(1 for _ in reader.messages([TOPIC_COMPRESSED]))
            read_s = time.perf_counter() - t0
        print(f'bag read (images only, no DDS): {n / read_s:.0f} frames/s')

        env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id))
        subscriber = not args.no_subscriber
        seconds, messages, mb = _play(tmp / 'bag', 1e6, env, topics, tmp, 'rec-max', subscriber)
        fps = args.frames / seconds
        print(f'play as fast as possible{" to a recorder" if subscriber else ""}: {messages} messages '
              f'({args.frames} frames) in {seconds:.2f} s = {fps:.0f} frames/s, {mb / seconds:.0f} MB/s, '
              f'{duration / seconds:.1f}x real time (target >= 3x: {"met" if duration / seconds >= 3 else "NOT met"})')
        seconds, messages, mb = _play(tmp / 'bag', 3.0, env, topics, tmp, 'rec-3x', subscriber)
        ideal = duration / 3.0 - 1.0 / args.fps / 3.0
        print(f'play --rate 3: {seconds:.2f} s for an ideal {ideal:.2f} s (late by {seconds - ideal:+.2f} s), '
              f'{args.frames / seconds:.0f} frames/s, {mb / seconds:.0f} MB/s')
    finally:
        if args.keep is None:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0
