"""Where the shipped parameter files (``config/*.yaml``) are (the source tree, else the installed share folder), and
copies of one with per-node overrides (the demo's and the benchmarks' ``params.yaml``)."""

from __future__ import annotations

from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

from zone_group_ros.errors import ConfigError

SOURCE_CONFIG = Path(__file__).resolve().parents[2] / 'config'


def find_config(name: str) -> Path:
    """Path of ``config/<name>``: the source tree's (editable installs), else ``share/zone_group_ros/config``.

    Raises
    ------
    ConfigError
        If neither has it.
    """
    candidate = SOURCE_CONFIG / name
    if candidate.is_file():
        return candidate
    try:
        from ament_index_python.packages import get_package_share_directory

        installed = Path(get_package_share_directory('zone_group_ros')) / 'config' / name
    except Exception as exc:
        raise ConfigError(f'config/{name} not found in {SOURCE_CONFIG} nor in an ament install ({exc})') from exc
    if not installed.is_file():
        raise ConfigError(f'config/{name} not found in {SOURCE_CONFIG} nor in {installed.parent}')
    return installed


def config_or_default(explicit: Path | None, default: str = 'synthetic.yaml') -> Path:
    """The given parameter file, else the shipped ``config/<default>`` (:func:`find_config`)."""
    return explicit if explicit is not None else find_config(default)


def node_section_key(data: Mapping[str, Any], node: str) -> str | None:
    """The key of node ``node``'s section in a parsed parameter file: ``/**/<node>`` (the shipped configs' form,
    which serves the node in any namespace), ``/<node>`` or ``<node>``; None when the file has none."""
    for key in (f'/**/{node}', f'/{node}', node):
        if key in data:
            return key
    return None


def write_params(base: Path, out: Path, overrides: Mapping[str, Mapping[str, Any]]) -> Path:
    """Copy the node parameter YAML ``base`` to ``out`` with per-node overrides, e.g.
    ``{'detector_node': {'backend': 'hog'}}`` (the node's section, :func:`node_section_key`; ``/**/<node>:
    ros__parameters:`` created when missing).

    Returns
    -------
    Path
        ``out``.
    """
    import yaml

    data = yaml.safe_load(base.read_text()) or {}
    for node, values in overrides.items():
        key = node_section_key(data, node) or f'/**/{node}'
        section = data.setdefault(key, {}).setdefault('ros__parameters', {})
        section.update(values)
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def parse_overrides(items: list[str], nodes: Collection[str] | None = None) -> dict[str, dict[str, Any]]:
    """``NODE.PARAM=VALUE`` items (the ``--set`` of ``zone-group demo`` and ``bench realtime``) as write_params
    overrides; VALUE is read as YAML (``0.1`` a float, ``true`` a bool, ``flow`` a string). ``nodes``: the node
    names there are (a misspelt one would otherwise become a section no node reads, silently); an unknown
    PARAM is refused by the node itself at start-up.

    Raises
    ------
    ConfigError
        On an item that is not NODE.PARAM=VALUE, a NODE not in ``nodes``, or a VALUE that is not YAML.
    """
    import yaml

    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, eq, value = item.partition('=')
        node, dot, param = key.partition('.')
        if not (node and param and dot and eq):
            raise ConfigError(f'--set wants NODE.PARAM=VALUE (e.g. tracker_node.max_latency=0.1), got {item!r}')
        if nodes is not None and node not in nodes:
            raise ConfigError(f'--set {item!r}: no node {node!r} (the nodes: {", ".join(nodes)})')
        try:
            out.setdefault(node, {})[param] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise ConfigError(f'--set {item!r}: the value is not YAML ({str(exc).splitlines()[0]})') from None
    return out
