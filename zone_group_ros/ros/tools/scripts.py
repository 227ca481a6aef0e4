"""The package's console scripts (``zone-group``, ``detector_node``, ...) as the processes that start them see them.

ROS-free: the demo, the benchmarks and the launcher start the nodes as child processes of this interpreter's
environment, so they look for the script next to ``sys.executable`` (the venv's ``bin/``) before ``PATH``.
"""

from __future__ import annotations

import sys
from pathlib import Path


def console_script(name: str) -> str:
    """The console script ``name`` next to this interpreter, else ``name`` itself (found on ``PATH``)."""
    exe = Path(sys.executable).parent / name
    return str(exe) if exe.exists() else name
