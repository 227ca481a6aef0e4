"""The real-ROS path: colcon builds both packages in a fresh workspace, and a node starts from the install space.

This is what a ROS user does (`colcon build`, `source install/setup.bash`, `ros2 run zone_group_ros <node>`);
`ros2 run` starts ``install/zone_group_ros/lib/zone_group_ros/<node>``, so the test starts exactly that file.
The ROS underlay here is the venv's ROS 2 wheels (AMENT_PREFIX_PATH / CMAKE_PREFIX_PATH = the venv).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, VENV_BIN, Processes, ros_env

NODES = ['grouping_node', 'detector_node', 'tracker_node', 'bag_player_node', 'zone-group']


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ws = tmp_path_factory.mktemp('colcon_ws')
    (ws / 'src').mkdir()
    os.symlink(REPO, ws / 'src' / 'zone_group_ros')
    venv = Path(sys.prefix)
    env = dict(os.environ, VIRTUAL_ENV=str(venv), AMENT_PREFIX_PATH=str(venv), CMAKE_PREFIX_PATH=str(venv),
               PATH=f'{VENV_BIN}{os.pathsep}{os.environ.get("PATH", "")}')
    result = subprocess.run(
        [str(VENV_BIN / 'colcon'), 'build', '--base-paths', 'src/zone_group_ros', 'src/zone_group_ros/msg_defs',
         '--cmake-args', f'-DPython3_EXECUTABLE={sys.executable}', '-DBUILD_TESTING=OFF'],
        cwd=ws, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert 'Summary: 2 packages finished' in result.stdout
    return ws / 'install'


def test_node_executables_are_where_ros2_run_looks(colcon_install: Path) -> None:
    lib = colcon_install / 'zone_group_ros' / 'lib' / 'zone_group_ros'
    for name in NODES:
        exe = lib / name
        assert exe.is_file() and os.access(exe, os.X_OK), f'{exe} missing or not executable'


def test_ament_index_marker_package_xml_and_config_installed(colcon_install: Path) -> None:
    share = colcon_install / 'zone_group_ros' / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'zone_group_ros').is_file()
    assert (share / 'zone_group_ros' / 'package.xml').read_text() == (REPO / 'package.xml').read_text()
    msgs = colcon_install / 'zone_group_msgs'
    assert (msgs / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'zone_group_msgs').is_file()
    assert (msgs / 'share' / 'zone_group_msgs' / 'msg' / 'GroupArray.msg').is_file()
    for cfg in sorted((REPO / 'config').glob('*.yaml')):
        assert (share / 'zone_group_ros' / 'config' / cfg.name).is_file()


def test_node_starts_from_install_space(colcon_install: Path, processes: Processes) -> None:
    env = ros_env(98)
    exe = colcon_install / 'zone_group_ros' / 'lib' / 'zone_group_ros' / 'grouping_node'
    setup = colcon_install / 'setup.sh'
    source = f'. {setup} >/dev/null && '
    # The package that the installed scripts import must be the install space's copy, not the repo's.
    where = subprocess.run(['bash', '-c', source + f'{sys.executable} -c "import zone_group_ros; print(zone_group_ros.__file__)"'],
                           env=env, capture_output=True, text=True, timeout=60, cwd=colcon_install)
    assert where.returncode == 0, where.stderr
    assert where.stdout.strip().startswith(str(colcon_install)), where.stdout
    node = processes.start(['bash', '-c', source + f'exec {exe}'], env, cwd=colcon_install)
    listed = subprocess.run([str(VENV_BIN / 'zone-group'), 'topic', 'list', '--expect', '/keyframe_groups',
                             '--timeout', '60'], env=env, capture_output=True, text=True, timeout=90)
    assert node.poll() is None, node.communicate()[1]
    assert listed.returncode == 0, listed.stderr
    assert '/keyframe_groups [zone_group_msgs/msg/GroupArray]' in listed.stdout
