"""The upstream interface copies (msg_defs_upstream/): byte-identical to upstream, built only when absent.

vision_msgs and tf2_msgs have no wheel; tools/setup_env.sh builds the copies into the venv unless a real package
is importable (tools/upstream_msgs.py decides). A real ROS graph matches types by hash, computed from the field
names, types and order: identical files give identical hashes.
"""

from __future__ import annotations

import hashlib
import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest
from conftest import REPO

UPSTREAM = REPO / 'msg_defs_upstream'
PACKAGES = ('vision_msgs', 'tf2_msgs')


def _tool() -> ModuleType:
    spec = importlib.util.spec_from_file_location('upstream_msgs', REPO / 'tools' / 'upstream_msgs.py')
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _blob_id(path: Path) -> str:
    data = path.read_bytes()
    return hashlib.sha1(b'blob %d\0' % len(data) + data).hexdigest()


@pytest.mark.parametrize('package', PACKAGES)
def test_copies_are_upstreams_files_byte_for_byte(package: str) -> None:
    listed = {}
    for line in (UPSTREAM / package / 'UPSTREAM_BLOBS').read_text().splitlines():
        if line and not line.startswith('#'):
            blob, name = line.split()
            listed[name] = blob
    interface_files = sorted(str(p.relative_to(UPSTREAM / package)) for p in (UPSTREAM / package).rglob('*')
                             if p.suffix in ('.msg', '.srv', '.action'))
    assert interface_files and set(interface_files) <= set(listed), 'an interface file is not from upstream'
    for name, blob in listed.items():
        assert _blob_id(UPSTREAM / package / name) == blob, f'{package}/{name} differs from upstream'


def _fake_package(root: Path, name: str) -> None:
    (root / name / 'msg').mkdir(parents=True)
    (root / name / '__init__.py').write_text('')


def test_absent_package_is_built(tmp_path: Path) -> None:
    assert _tool().decide('vision_msgs', 'h1', tmp_path / 'venv', search=[str(tmp_path / 'empty')]) == 'build'


def test_real_package_elsewhere_wins(tmp_path: Path) -> None:
    # a sourced ROS install puts /opt/ros/jazzy/lib/python3.x/site-packages on the path: nothing is built then
    ros = tmp_path / 'opt_ros' / 'site-packages'
    venv = tmp_path / 'venv'
    _fake_package(ros, 'vision_msgs')
    venv.mkdir()
    (venv / '.stamp-upstream-vision_msgs').write_text('h1\n')  # even a build of ours in the venv loses to it
    decision = _tool().decide('vision_msgs', 'h1', venv, search=[str(ros)])
    assert decision == f'real {(ros / "vision_msgs").resolve()}'


def test_real_package_inside_the_venv_without_our_stamp_wins(tmp_path: Path) -> None:
    site = tmp_path / 'venv' / 'lib' / 'site-packages'
    _fake_package(site, 'tf2_msgs')
    assert _tool().decide('tf2_msgs', 'h1', tmp_path / 'venv', search=[str(site)]).startswith('real ')


def test_our_build_is_rebuilt_only_when_its_sources_change(tmp_path: Path) -> None:
    venv = tmp_path / 'venv'
    site = venv / 'lib' / 'site-packages'
    _fake_package(site, 'tf2_msgs')
    (venv / '.stamp-upstream-tf2_msgs').write_text('h1\n')
    tool = _tool()
    assert tool.decide('tf2_msgs', 'h1', venv, search=[str(site)]) == 'up-to-date'
    assert tool.decide('tf2_msgs', 'h2', venv, search=[str(site)]) == 'build'


def test_command_line_answers_one_line_for_the_venv() -> None:
    result = subprocess.run([sys.executable, str(REPO / 'tools' / 'upstream_msgs.py'), 'no_such_msgs_pkg', 'x'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and result.stdout == 'build\n'


def test_built_types_import_with_upstream_fields_in_a_bare_environment() -> None:
    code = (
        'import vision_msgs.msg as v, tf2_msgs.msg as t\n'
        'from rclpy.type_support import check_for_type_support\n'
        'for c in (v.Detection2DArray, v.Detection2D, v.ObjectHypothesisWithPose, t.TFMessage):\n'
        '    check_for_type_support(c)\n'
        'for c in (v.Detection2DArray, v.Detection2D, v.BoundingBox2D, v.Pose2D, v.Point2D,\n'
        '          v.ObjectHypothesisWithPose, v.ObjectHypothesis, t.TFMessage):\n'
        '    print(c.__name__, list(c.get_fields_and_field_types().items()))\n'
    )
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60,
                            env={'PATH': '/usr/bin:/bin'}, cwd='/')
    assert result.returncode == 0, result.stderr
    # shared/notes/upstream-interfaces.md: the upstream field layouts, in order
    assert result.stdout.splitlines() == [
        "Detection2DArray [('header', 'std_msgs/Header'), ('detections', 'sequence<vision_msgs/Detection2D>')]",
        "Detection2D [('header', 'std_msgs/Header'), ('results', 'sequence<vision_msgs/ObjectHypothesisWithPose>'), "
        "('bbox', 'vision_msgs/BoundingBox2D'), ('id', 'string')]",
        "BoundingBox2D [('center', 'vision_msgs/Pose2D'), ('size_x', 'double'), ('size_y', 'double')]",
        "Pose2D [('position', 'vision_msgs/Point2D'), ('theta', 'double')]",
        "Point2D [('x', 'double'), ('y', 'double')]",
        "ObjectHypothesisWithPose [('hypothesis', 'vision_msgs/ObjectHypothesis'), "
        "('pose', 'geometry_msgs/PoseWithCovariance')]",
        "ObjectHypothesis [('class_id', 'string'), ('score', 'double')]",
        "TFMessage [('transforms', 'sequence<geometry_msgs/TransformStamped>')]",
    ]
