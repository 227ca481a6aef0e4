"""The set-up is idempotent, and what it installs works from a fresh interpreter with an empty environment."""

from __future__ import annotations

import subprocess
import sys

from conftest import REPO


def test_second_setup_run_skips_every_step() -> None:
    # `make test` has just run the set-up, so a second run must find every step done.
    result = subprocess.run(['bash', str(REPO / 'tools' / 'setup_env.sh')], capture_output=True, text=True,
                            timeout=600, cwd=REPO)
    assert result.returncode == 0, result.stderr
    assert '[setup] dependencies up to date' in result.stdout
    assert '[setup] zone_group_msgs up to date' in result.stdout
    assert '[setup] zone_group_ros up to date' in result.stdout
    assert 'installing' not in result.stdout and 'building' not in result.stdout


def test_messages_import_in_fresh_interpreter_with_empty_environment() -> None:
    code = (
        'import zone_group_msgs.msg as m\n'
        'from rclpy.type_support import check_for_type_support\n'
        'for name in ("ImageBox", "GroundPoint", "Pedestrian", "PedestrianArray", "Group", "GroupArray"):\n'
        '    check_for_type_support(getattr(m, name))\n'
        'print("types", len(m.GroupArray.get_fields_and_field_types()))\n'
    )
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60,
                            env={'PATH': '/usr/bin:/bin'}, cwd='/')
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "types 11"


def test_fix_ros_wheel_cmake_is_idempotent() -> None:
    result = subprocess.run([sys.executable, str(REPO / 'tools' / 'fix_ros_wheel_cmake.py')], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0
    assert result.stdout.startswith('fix_ros_wheel_cmake: 0 CMake file(s) rewritten')


def test_lock_file_matches_the_venv() -> None:
    # A dependency installed by hand but missing from requirements.lock would pass here and fail on a new machine.
    result = subprocess.run([sys.executable, str(REPO / 'tools' / 'write_lock.py')], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0
    want = (REPO / 'requirements.lock').read_text().splitlines()
    got = result.stdout.splitlines()
    missing = sorted(set(got) - set(want))
    assert not missing, f'installed in .venv but not pinned in requirements.lock: {missing}'
