"""Decide whether tools/setup_env.sh builds one of the upstream interface copies in msg_defs_upstream/.

A copy is built only when the real package is absent: when ``NAME`` imports from anywhere but this venv (a sourced
ROS install, an apt package), or from this venv without the stamp that our own build leaves, the real package wins
and nothing is built. Run by the venv's interpreter, so it sees the same ``sys.path`` as the nodes will:

    python tools/upstream_msgs.py NAME HASH      # prints one line: build | up-to-date | real <where>

``HASH`` is the hash of the copy's sources; the stamp ``$VIRTUAL_ENV/.stamp-upstream-NAME`` holds it after a build.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path


def decide(name: str, source_hash: str, prefix: Path, search: list[str] | None = None) -> str:
    """``'build'``, ``'up-to-date'`` or ``'real <location>'`` for interface package ``name`` (see module doc)."""
    # PathFinder, not importlib.util.find_spec: the latter answers from sys.modules once the package has been
    # imported in this process, whatever the search path says.
    spec = importlib.machinery.PathFinder.find_spec(name, None if search is None else list(search))
    stamp = prefix / f'.stamp-upstream-{name}'
    ours = stamp.is_file()
    if spec is None or not spec.submodule_search_locations:
        return 'build'
    where = Path(next(iter(spec.submodule_search_locations))).resolve()
    inside = where.is_relative_to(prefix.resolve())
    if not inside or not ours:
        return f'real {where}'
    if stamp.read_text(encoding='utf-8').strip() != source_hash:
        return 'build'
    return 'up-to-date'


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print('usage: upstream_msgs.py NAME HASH', file=sys.stderr)
        return 2
    print(decide(argv[0], argv[1], Path(sys.prefix)))
    return 0


if __name__ == '__main__':
    raise SystemExit(main(sys.argv[1:]))
