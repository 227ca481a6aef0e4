"""The README, docs/ and package.xml say what the code does (issue 19 item 8): the tracker's default is named
as the code has it and the retired CSRT wording is gone, the README's message table names every field of every
``.msg`` file, package.xml depends on every ROS package the code imports, and the documented encodings are the
decoded ones. (docs/parameters.md is checked against the specs by test/ros/test_param_docs.py.)"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

from zone_group_ros.sensors.images import SUPPORTED_ENCODINGS
from zone_group_ros.tracking.config import TRACKING_PARAMETERS

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / 'README.md', *sorted((REPO / 'docs').glob('*.md')), REPO / 'package.xml']
#: How the docs said CSRT was the tracker, before flow became the default.
RETIRED = [r'keyframes with OpenCV CSRT', r'tracker \(CSRT\)', r'\(CSRT, one message per image\)',
           r'one CSRT \(or KCF\) tracker per group', r'CSRT tracking of the groups', r'`visual` trackers \(CSRT / KCF\)',
           r'TRACKER_BACKENDS`: CSRT and KCF']
#: Imported modules that are ROS packages (besides every ``*_msgs`` and ``*_interfaces``).
ROS_PACKAGES = {'rclpy', 'launch', 'launch_ros', 'ament_index_python', 'rosidl_runtime_py', 'tf2_ros'}


def test_the_tracker_default_is_named_and_csrt_is_not_called_the_tracker() -> None:
    default = TRACKING_PARAMETERS['tracker'].default
    readme = (REPO / 'README.md').read_text(encoding='utf-8')
    assert f'`tracker:={default}` (default' in readme
    for path in DOCS:
        text = path.read_text(encoding='utf-8')
        for pattern in RETIRED:
            assert not re.search(pattern, text), f'{path.name}: {pattern}'


def msg_fields(path: Path) -> list[str]:
    """The field names of a .msg file (constants and comments left out)."""
    names = []
    for line in path.read_text(encoding='utf-8').splitlines():
        line = line.split('#', 1)[0].strip()
        if line and '=' not in line:
            names.append(line.split()[1])
    return names


def test_the_message_table_names_every_field() -> None:
    readme = (REPO / 'README.md').read_text(encoding='utf-8')
    rows = {m.group(1): m.group(2) for m in re.finditer(r'^\| `(\w+)` \| (.*) \|$', readme, re.MULTILINE)}
    msgs = sorted((REPO / 'msg_defs' / 'msg').glob('*.msg'))
    assert len(msgs) >= 6
    for msg in msgs:
        assert msg.stem in rows, f'the README message table has no row for {msg.stem}'
        missing = [f for f in msg_fields(msg) if f'`{f}`' not in rows[msg.stem]]
        assert not missing, f'README row {msg.stem} lacks {missing}'


def imported_ros_packages() -> set[str]:
    found = set()
    for path in [*(REPO / 'zone_group_ros').rglob('*.py'), *(REPO / 'launch').glob('*.py')]:
        for m in re.finditer(r'^\s*(?:from|import) ([a-z0-9_]+)', path.read_text(encoding='utf-8'), re.MULTILINE):
            name = m.group(1)
            if name.endswith(('_msgs', '_interfaces')) or name in ROS_PACKAGES:
                found.add(name)
    return found


def test_package_xml_depends_on_every_imported_ros_package() -> None:
    root = ET.parse(REPO / 'package.xml').getroot()
    listed = {e.text for e in root if e.tag in ('depend', 'exec_depend', 'build_depend')}
    imported = imported_ros_packages()
    assert {'rclpy', 'visualization_msgs', 'geometry_msgs', 'launch_ros'} <= imported  # the scan finds them
    assert imported <= listed, f'package.xml lacks {sorted(imported - listed)}'


def test_every_decoded_encoding_is_documented() -> None:
    text = (REPO / 'docs' / 'robustness.md').read_text(encoding='utf-8')
    missing = [e for e in SUPPORTED_ENCODINGS if f'`{e}`' not in text]
    assert not missing, f'docs/robustness.md does not list {missing}'
