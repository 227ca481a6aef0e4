"""Rewrite the build-machine paths that the ROS 2 wheels bake into their exported CMake files.

The ``ros-jazzy-*`` wheels on PyPI were built under ``/opt/python/cpXY-cpXY``; their
``share/*/cmake/*.cmake`` files name include directories of that machine (the Python headers and
numpy's include dir). CMake's generate step fails on a missing include directory, so before a rosidl
package can be built against the wheels those paths are rewritten to this interpreter's own
(fix 3 of ``shared/notes/ros2-from-pip.md``). Idempotent: a second run changes nothing.
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

_INCLUDE = re.compile(r'/opt/python/cp3\d+-cp3\d+/include/python3\.\d+')
_SITE = re.compile(r'/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages')


def main() -> int:
    prefix = Path(sys.prefix)
    include = sysconfig.get_paths()['include']
    site = sysconfig.get_paths()['purelib']
    changed = 0
    for path in sorted((prefix / 'share').glob('*/cmake/*.cmake')):
        text = path.read_text(encoding='utf-8')
        new = _SITE.sub(site, _INCLUDE.sub(include, text))
        if new != text:
            path.write_text(new, encoding='utf-8')
            changed += 1
    print(f'fix_ros_wheel_cmake: {changed} CMake file(s) rewritten under {prefix / "share"}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
