"""Check the ``--params-file`` files of a node's ROS arguments, so that a bad one is one clear line.

rcl parses these files inside ``rclpy.init`` and answers a bad one with an RCLError (a traceback in a node);
a file that parses but names no section for this node, or a misspelled parameter in the node's own section, is
applied silently as nothing at all. :func:`check_params_files` runs before ``rclpy.init`` and names the file
and the line of what is wrong (missing, unreadable, not UTF-8, YAML syntax, no ``ros__parameters`` mapping,
a list at the top); :func:`check_params_file_sections` runs once the node is built and refuses a file with no
section for the node (by its fully qualified name, with rcl's ``*`` / ``**`` wildcards) and, in a section that
names the node by its name (``/grouping_node:``, ``/cam1/grouping_node:`` or ``/**/grouping_node:``, the shipped
configs' form, which serves the node in any namespace), a parameter the node does not declare. Parameter *values* are checked by the nodes.

The file grammar is rcl_yaml_param_parser's: nested mappings of namespace and node names down to a
``ros__parameters`` mapping, whose nested mappings are dotted parameter names. PyYAML (already a dependency)
reads the files; its composed node tree gives the line numbers.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from zone_group_ros.errors import ConfigError

PARAMS_KEY = 'ros__parameters'


@dataclass(frozen=True)
class Section:
    """One ``ros__parameters`` section: the node path it applies to (may hold wildcards), its parameter names,
    and the line (1-based) of its node name."""

    path: str
    parameters: tuple[str, ...]
    line: int


def params_files(args: Sequence[str]) -> list[Path]:
    """The files named by ``--params-file FILE`` inside ``--ros-args ... [--]`` sections of a command line."""
    files: list[Path] = []
    in_ros = False
    it = iter(args)
    for token in it:
        if token == '--ros-args':
            in_ros = True
        elif token == '--':
            in_ros = False
        elif in_ros and token == '--params-file':
            value = next(it, None)
            if value is not None:
                files.append(Path(value))
    return files


def _parameter_names(node: yaml.MappingNode, prefix: str = '') -> list[str]:
    names: list[str] = []
    for key, value in node.value:
        name = f'{prefix}{key.value}'
        if isinstance(value, yaml.MappingNode):
            names += _parameter_names(value, f'{name}.')
        else:
            names.append(name)
    return names


def _sections(path: Path, node: yaml.Node, prefix: str) -> list[Section]:
    line = node.start_mark.line + 1
    if not isinstance(node, yaml.MappingNode):
        where = prefix or 'the top level'
        raise ConfigError(f"parameter file {path}, line {line}: {where} must be a mapping of node names down to "
                          f"'{PARAMS_KEY}:', got {'a list' if isinstance(node, yaml.SequenceNode) else 'a value'}")
    sections: list[Section] = []
    for key, value in node.value:
        if not isinstance(key, yaml.ScalarNode):
            raise ConfigError(f'parameter file {path}, line {key.start_mark.line + 1}: a node name must be a string')
        if key.value == PARAMS_KEY:
            if not prefix:
                raise ConfigError(f"parameter file {path}, line {key.start_mark.line + 1}: '{PARAMS_KEY}:' needs a "
                                  f"node name above it ('/my_node:' or '/**:' for every node)")
            if isinstance(value, yaml.ScalarNode) and value.value in ('', '~', 'null'):
                sections.append(Section(prefix, (), line))
                continue
            if not isinstance(value, yaml.MappingNode):
                raise ConfigError(f"parameter file {path}, line {value.start_mark.line + 1}: {prefix}: "
                                  f"'{PARAMS_KEY}' must be a mapping of parameter names to values")
            sections.append(Section(prefix, tuple(_parameter_names(value)), line))
            continue
        name = key.value.strip('/')
        child = f'{prefix}/{name}'
        if not isinstance(value, yaml.MappingNode):
            hint = (f" (misspelled '{PARAMS_KEY}'?)" if prefix else
                    f" (a node section looks like '/{name}:' then '  {PARAMS_KEY}:')")
            raise ConfigError(f"parameter file {path}, line {key.start_mark.line + 1}: {child} holds a value where "
                              f"a node name or '{PARAMS_KEY}:' was expected{hint}")
        sections += _sections(path, value, child)
    return sections


def read_sections(path: Path) -> list[Section]:
    """The ``ros__parameters`` sections of one parameter file.

    Raises
    ------
    ConfigError
        Naming the file (and the line where there is one) when it is missing, unreadable, not UTF-8 text, not
        YAML, or not in the ``/node: ros__parameters: {...}`` form.
    """
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise ConfigError(f'cannot read parameter file {path}: {exc.strerror or exc}') from None
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b'\n') + 1
        raise ConfigError(f'parameter file {path}, line {line}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at '
                          f'offset {exc.start})') from None
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f', line {mark.line + 1}' if mark is not None else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ConfigError(f'parameter file {path}{where}: not valid YAML: {problem}') from None
    if root is None:
        return []
    return _sections(Path(path), root, '')


def check_params_files(paths: Sequence[Path]) -> None:
    """Raise ConfigError for the first bad parameter file (see :func:`read_sections`)."""
    for path in paths:
        read_sections(path)


def _pattern(path: str) -> re.Pattern[str]:
    """rcl's node-name wildcards: ``**`` any number of names, ``*`` part of one name."""
    parts = []
    for token in path.strip('/').split('/'):
        if token == '**':
            parts.append('(?:/[^/]+)*')
        else:
            parts.append('/' + '[^/]*'.join(re.escape(t) for t in token.split('*')))
    return re.compile(''.join(parts) + r'\Z')


def has_section_for(path: Path, name: str) -> bool:
    """Whether a parameter file has a section (exact or rcl wildcard) for the fully qualified node ``name``."""
    return any(_pattern(s.path).match(name) for s in read_sections(path))


def check_params_file_sections(node: Any, paths: Sequence[Path]) -> None:
    """Refuse a parameter file that has no section for this node, or a parameter the node does not declare in
    a section naming the node (a wildcard in the node name itself, ``/**:`` or ``/*_node:``, serves several nodes,
    so those sections' names are not checked).

    Parameters
    ----------
    node
        The built rclpy node (``get_fully_qualified_name``, ``has_parameter``).
    paths
        Its ``--params-file`` files.

    Raises
    ------
    ConfigError
        ``parameter file F has no section for /grouping_node (its sections: /groupin_node)``, or
        ``parameter file F, line 2: /grouping_node has no parameter eps_ratoi``.
    """
    name = node.get_fully_qualified_name()
    for path in paths:
        sections = read_sections(path)
        mine = [s for s in sections if _pattern(s.path).match(name)]
        if sections and not mine:
            listed = ', '.join(dict.fromkeys(s.path for s in sections))
            raise ConfigError(f'parameter file {path} has no section for {name} (its sections: {listed}); '
                              f'nothing in it would be applied')
        for section in mine:
            if '*' in section.path.rsplit('/', 1)[-1]:
                continue  # '/**:', '/*_node:': several nodes; '/**/grouping_node:' names this one (any namespace)
            unknown = [p for p in section.parameters if not node.has_parameter(p)]
            if unknown:
                raise ConfigError(f"parameter file {path}, line {section.line}: {name} has no parameter "
                                  f"{', '.join(unknown)}")
