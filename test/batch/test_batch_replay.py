"""``zone-group batch --replay``: bags through the launched pipeline, one ROS_DOMAIN_ID per task.

The live test plays two tiny synthetic bags (``zone-group synth`` + ``zone-group convert``: 20 frames, 320x180)
through ``zone-group launch`` as two Ray tasks at once on a local Ray with 2 CPUs, with the detector node
republishing the bags' ground truth. This file owns ROS_DOMAIN_IDs 15-19 (the replays take theirs from them);
run it inside ``unshare -n``. The rest needs neither Ray nor DDS.
"""

from __future__ import annotations

import fcntl
import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from zone_group_ros.batch.jobs import BatchOptions, make_jobs
from zone_group_ros.batch.replay import domain_id, node_overrides, parse_domain_ids
from zone_group_ros.batch.runner import run_batch
from zone_group_ros.bench.batch import make_sequences
from zone_group_ros.cli.main import main
from zone_group_ros.errors import BatchError

DOMAINS = (15, 19)
FRAMES = 20
ZONE_GROUP = str(Path(sys.executable).parent / 'zone-group')


def test_domain_ids_parse() -> None:
    assert parse_domain_ids('15:19') == (15, 19)
    assert parse_domain_ids('7') == (7, 7)
    for bad in ('19:15', '0:233', 'a:b', '-1:3'):
        with pytest.raises(BatchError, match='--domain-ids'):
            parse_domain_ids(bad)


def test_domain_id_takes_the_next_free_one(tmp_path: Path) -> None:
    with domain_id(0, (15, 16), tmp_path) as first:
        assert first == 15
        with domain_id(0, (15, 16), tmp_path) as second:  # 15 is held (by this process's other handle)
            assert second == 16
            with pytest.raises(BatchError, match='every ROS_DOMAIN_ID 15-16 is held'), \
                    domain_id(1, (15, 16), tmp_path):
                pass
    with domain_id(1, (15, 16), tmp_path) as again:  # released, and the index picks the start
        assert again == 16
    with open(tmp_path / 'zone_group_batch_domain_16.lock', 'w') as other:  # another process's lock
        fcntl.flock(other, fcntl.LOCK_EX)
        with domain_id(1, (15, 16), tmp_path) as taken:
            assert taken == 15


def test_node_overrides() -> None:
    setting = {'grouping_node.eps_ratio': 1.2, 'detector_node.hog_scale': 1.1}
    gt = node_overrides(BatchOptions(boxes='gt'), {}, 'z-dbscan')
    assert gt == {'detector_node': {'backend': 'ground_truth'}, 'grouping_node': {'method': 'z-dbscan'}}
    hog = node_overrides(BatchOptions(boxes='hog'), setting, 'temporal')
    assert hog == {'detector_node': {'backend': 'hog', 'hog_scale': 1.1},
                   'grouping_node': {'eps_ratio': 1.2, 'method': 'temporal'}}
    assert node_overrides(BatchOptions(boxes='det'), {}, 'grid')['detector_node'] == {'backend': 'recorded'}


def test_replay_of_a_sequence_folder_fails_that_input(tmp_path: Path) -> None:
    seq = make_sequences(tmp_path / 'seqs', 1, 4, (320, 180))
    options = BatchOptions(methods=('z-dbscan',), replay=True, domain_ids=DOMAINS, replay_dir=tmp_path / 'replay')
    results = run_batch(make_jobs(seq, [{}]), options, tmp_path / 'out', serial=True, progress=False)
    assert results['inputs'][0]['status'] == 'failed'
    assert '--replay plays bags, this is a mot input' in results['inputs'][0]['error']


@pytest.mark.parametrize('extra, message', [
    (['--domain-ids', '0:300'], '--domain-ids'),
    (['--frames', '1:4'], '--frames does not apply to --replay'),
    (['--replay-rate', 'nan'], '--replay-rate must be a positive number'),
    (['--cpus-per-task', '0'], '--cpus-per-task must be a positive number'),
])
def test_replay_usage_errors(tmp_path: Path, extra: list[str], message: str,
                             capsys: pytest.CaptureFixture[str]) -> None:
    assert main(['batch', str(tmp_path), '--replay', '--serial', '--out', str(tmp_path / 'o'), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


@pytest.fixture(scope='module')
def bags(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Two bags made the way a user makes them: ``zone-group synth`` then ``zone-group convert mot``."""
    root = tmp_path_factory.mktemp('bags')
    out = []
    for seed in (0, 1):
        seq, bag = root / f'seq{seed}', root / f'bag{seed}'
        subprocess.run([ZONE_GROUP, 'synth', '--out', str(seq), '--frames', str(FRAMES), '--size', '320x180',
                        '--seed', str(seed), '--no-progress'], check=True, capture_output=True, timeout=300)
        subprocess.run([ZONE_GROUP, 'convert', 'mot', str(seq), '--out', str(bag), '--quiet'], check=True,
                       capture_output=True, timeout=300)
        out.append(bag)
    return out


@pytest.fixture
def local_ray() -> Iterator[None]:
    import ray

    from zone_group_ros.batch.runner import RayConfig, ray_init

    address = os.environ.pop('RAY_ADDRESS', None)
    assert ray_init(RayConfig(num_cpus=2))
    yield
    ray.shutdown()
    if address is not None:
        os.environ['RAY_ADDRESS'] = address


def test_two_bags_replayed_side_by_side_on_ray(tmp_path: Path, bags: list[Path], local_ray: None) -> None:
    out = tmp_path / 'out'
    code = main(['batch', *map(str, bags), '--replay', '--boxes', 'gt', '--methods', 'z-dbscan', '--out', str(out),
                 '--domain-ids', f'{DOMAINS[0]}:{DOMAINS[1]}', '--cpus-per-task', '1', '--no-progress'])
    results: dict[str, Any] = json.loads((out / 'results.json').read_text(encoding='utf-8'))
    entries = results['inputs']
    assert code == 0, [e['error'] for e in entries]
    assert results['run']['mode'] == 'ray'
    domains = [e['replay']['domain_id'] for e in entries]
    assert len(set(domains)) == 2 and all(DOMAINS[0] <= d <= DOMAINS[1] for d in domains)
    for entry in entries:
        assert entry['kind'] == 'bag' and entry['frames'] == FRAMES
        figures = entry['methods']['z-dbscan']  # keyed by the method the pipeline reported
        assert figures['published_frames'] == FRAMES  # one /pedestrian_groups per image
        assert figures['keyframes'] == FRAMES // 10  # the detector's keyframe_interval of config/synthetic.yaml
        assert figures['pedestrian_recall'] == 1.0  # ground-truth boxes: every true pedestrian is found
        assert figures['ari'] is not None and figures['ari'] > 0.6
        assert (Path(entry['replay']['dir']) / 'z-dbscan' / 'record').is_dir()
    # the two tasks overlapped in time (Ray ran them side by side, each with its own domain)
    assert results['run']['seconds'] < sum(e['seconds'] for e in entries)


@pytest.mark.parametrize('inherited', ['default', 'ignored'])
def test_launch_child_gets_sigint_when_its_task_dies(tmp_path: Path, inherited: str) -> None:
    """The preexec hook of the launch: a task process killed outright (``ray.cancel(force=True)``) leaves no
    launch behind; here the task is a Python process and the launch a ``sleep``, which SIGINT ends. ``ignored``:
    the task was started with SIGINT ignored (a background job of a script), which the launch must not inherit."""
    import signal
    import time

    pid_file = tmp_path / 'child.pid'
    ignore = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if inherited == 'ignored' else None
    task = subprocess.Popen([sys.executable, '-c', (
        'import subprocess, sys, time\n'
        'from zone_group_ros.batch.replay import _die_with_parent\n'
        'child = subprocess.Popen(["sleep", "300"], preexec_fn=_die_with_parent())\n'
        f'open({str(pid_file)!r}, "w").write(str(child.pid))\n'
        'time.sleep(300)\n')], preexec_fn=ignore)
    deadline = time.monotonic() + 60
    while not pid_file.is_file() or not pid_file.read_text():
        assert time.monotonic() < deadline and task.poll() is None
        time.sleep(0.05)
    child = int(pid_file.read_text())
    os.kill(child, 0)  # running
    task.send_signal(signal.SIGKILL)
    task.wait()
    deadline = time.monotonic() + 20
    while _alive(child):
        assert time.monotonic() < deadline, 'the child outlived its parent'
        time.sleep(0.05)


def _alive(pid: int) -> bool:
    """Running (not gone, not a zombie waiting for its new parent to reap it)."""
    try:
        return Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0] != 'Z'
    except (OSError, IndexError):
        return False
