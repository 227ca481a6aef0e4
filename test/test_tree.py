"""The tests mirror the package: a test of ``zone_group_ros/<part>/`` lives in ``test/<part>/``.

Only the tests of the whole tree (layers, ROS-free core, house style, set-up, colcon) stay in ``test/`` itself,
beside the shared helpers.
"""

from __future__ import annotations

from pathlib import Path

import zone_group_ros

TEST = Path(__file__).resolve().parent
PACKAGE = Path(zone_group_ros.__file__).resolve().parent
#: test files of the whole tree or of a top-level module, kept in test/ itself
TOP_LEVEL = {'test_colcon.py', 'test_house.py', 'test_layers.py',
             'test_ros_free.py', 'test_setup.py', 'test_tree.py', 'test_upstream_msgs.py'}


def misplaced(test_root: Path, package: Path) -> list[str]:
    """Test files whose folder is not a folder of the package (relative to ``test_root``), and stray top-level ones."""
    bad = []
    for path in sorted(test_root.rglob('test_*.py')):
        rel = path.relative_to(test_root)
        if len(rel.parts) == 1:
            if rel.name not in TOP_LEVEL:
                bad.append(f'{rel}: put it in the test folder of the package part it tests')
        elif not (package / rel.parent).is_dir():
            bad.append(f'{rel}: zone_group_ros/{rel.parent} does not exist')
    return bad


def test_every_test_file_lives_in_the_folder_of_its_package_part() -> None:
    assert not misplaced(TEST, PACKAGE), '\n'.join(misplaced(TEST, PACKAGE))
    assert len(list(TEST.rglob('test_*.py'))) > 50


def test_the_checker_finds_a_misplaced_file(tmp_path: Path) -> None:
    (tmp_path / 'pkg' / 'grouping').mkdir(parents=True)
    (tmp_path / 'tests' / 'grouping').mkdir(parents=True)
    (tmp_path / 'tests' / 'nowhere').mkdir()
    for rel in ('grouping/test_ok.py', 'nowhere/test_x.py', 'test_stray.py', 'test_layers.py'):
        (tmp_path / 'tests' / rel).write_text('')
    assert misplaced(tmp_path / 'tests', tmp_path / 'pkg') == [
        'nowhere/test_x.py: zone_group_ros/nowhere does not exist',
        'test_stray.py: put it in the test folder of the package part it tests']
