"""The layer order of the package, written down once: no module imports a layer above its own.

Lowest first:

0. **base**: the top-level modules (``types``, ``errors``) and the package itself (``__version__``).
1. **settings** (parameter specs, shipped parameter files) and **sensors** (camera payload decoding): used by
   every stage above, and independent of each other.
2. **datasets**: readers and writers of the data the package replays, the synthetic scene. Below the other core
   packages because they read datasets (``bags.convert`` writes a dataset sequence into a bag); the box check it
   needs at read time is ``Box.problem`` in ``types``, not the grouping core's filter.
3. **core**: ``geometry``, ``grouping``, ``tracking``, ``detection``, ``bags``, the stages of the pipeline. They
   do not import each other, except what :data:`CORE_USES` allows: grouping places groups on the ground, so it
   uses geometry.
4. **evaluation**: scores of the core's output (metrics, sequence evaluation, recorded runs, ground positions,
   detector recall) and the report's rendering. It runs the core; nothing in the core is scored by itself.
5. **batch**: many inputs at once (``zone-group batch``), serially or as Ray tasks; ROS-free, it runs the
   evaluation of each input.
6. **ros**: the nodes and the ROS tools (``ros.tools``: launcher, player, recorder). They wrap the core.
7. **bench**: benchmarks; some launch the nodes (``bench realtime``) and score them with ``evaluation``, one
   times ``batch``.
8. **cli**: the ``zone-group`` commands; the top, which nothing else imports.

The rules the issue names (:data:`FORBIDDEN`) are checked on their own as well, so that reordering the layers
cannot quietly drop one. Every import counts: module level and inside functions, ``if TYPE_CHECKING`` blocks,
relative imports, and ``importlib.import_module('zone_group_ros...')`` with a literal name.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Iterator
from pathlib import Path

import pytest

import zone_group_ros

PACKAGE = 'zone_group_ros'
ROOT = Path(zone_group_ros.__path__[0])

#: Rank of each layer, lowest first. A module may import its own layer's modules and lower layers'.
LAYERS: dict[str, int] = {
    'base': 0,
    'settings': 1, 'sensors': 1,
    'datasets': 2,
    'geometry': 3, 'grouping': 3, 'tracking': 3, 'detection': 3, 'bags': 3,
    'fusion': 3,
    'evaluation': 4,
    'batch': 5,
    'ros': 6,
    'bench': 7,
    'cli': 8,
}
#: Within the core (one rank, several packages): which package may import which other.
CORE_USES: dict[str, frozenset[str]] = {'grouping': frozenset({'geometry'}), 'fusion': frozenset({'geometry'})}
CORE = frozenset({'geometry', 'grouping', 'tracking', 'detection', 'bags', 'fusion'})
#: The issue's explicit rules: (importing layers, imported layers, why).
FORBIDDEN: tuple[tuple[frozenset[str], frozenset[str], str], ...] = (
    (CORE, frozenset({'ros', 'cli', 'bench', 'evaluation'}), 'the core imports none of ros, cli, bench, evaluation'),
    (frozenset({'datasets'}), frozenset({'grouping'}), 'datasets does not import grouping'),
    (frozenset({'evaluation'}), frozenset({'bench', 'cli'}), 'evaluation imports neither bench nor cli'),
    (frozenset(LAYERS) - {'cli'}, frozenset({'cli'}), 'nothing outside cli/ imports cli'),
)


def layer_of(module: str) -> str:
    """The layer of a module of the package: its subpackage, or ``base`` for a top-level module."""
    parts = module.split('.')
    if parts[0] != PACKAGE:
        raise ValueError(f'{module} is not in {PACKAGE}')
    if len(parts) > 1 and (ROOT / parts[1]).is_dir():
        return parts[1]
    return 'base'


def module_name(path: Path) -> str:
    """Dotted name of a source file of the package (``grouping/__init__.py`` -> ``zone_group_ros.grouping``)."""
    parts = [PACKAGE, *path.relative_to(ROOT).with_suffix('').parts]
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def _resolve(importer: str, is_package: bool, level: int, module: str | None) -> str:
    """The absolute name of ``from <level dots><module> import ...`` written in ``importer``."""
    if level == 0:
        return module or ''
    base = importer.split('.') if is_package else importer.split('.')[:-1]
    base = base[:len(base) - (level - 1)]
    return '.'.join([*base, module] if module else base)


def _is_module(name: str) -> bool:
    """Whether ``name`` is a module or subpackage of the package (as opposed to a name defined in one)."""
    parts = name.split('.')
    if parts[0] != PACKAGE or len(parts) < 2:
        return False
    path = ROOT.joinpath(*parts[1:])
    return (path / '__init__.py').is_file() or path.with_suffix('.py').is_file()


def imports_of(source: str, importer: str, is_package: bool = False) -> Iterator[tuple[str, int]]:
    """(imported module of the package, line) of every import in ``source``, wherever it sits in the file."""
    for node in ast.walk(ast.parse(source)):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(importer, is_package, node.level, node.module)
            # ``from zone_group_ros import cli`` imports the subpackage, not the package: name it.
            names = [f'{target}.{alias.name}' if _is_module(f'{target}.{alias.name}') else target
                     for alias in node.names]
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else ''
            if called in ('import_module', '__import__'):
                names = [node.args[0].value]
        for name in names:
            if name == PACKAGE or name.startswith(PACKAGE + '.'):
                yield name, node.lineno


def package_imports() -> Iterator[tuple[str, str, int]]:
    """(importing module, imported module, line) over every source file of the package."""
    for path in sorted(ROOT.rglob('*.py')):
        importer = module_name(path)
        for imported, line in imports_of(path.read_text(encoding='utf-8'), importer, path.name == '__init__.py'):
            yield importer, imported, line


def violations(imports: Iterable[tuple[str, str, int]]) -> list[str]:
    """One line per import that runs up the layers, or sideways in the core beyond :data:`CORE_USES`."""
    found: list[str] = []
    for importer, imported, line in dict.fromkeys(imports):  # one line per import statement and module
        src, dst = layer_of(importer), layer_of(imported)
        if src == dst:
            continue
        reasons = [why for sources, targets, why in FORBIDDEN if src in sources and dst in targets]
        if LAYERS[dst] > LAYERS[src]:
            reasons.append(f'{dst} (layer {LAYERS[dst]}) is above {src} (layer {LAYERS[src]})')
        elif LAYERS[dst] == LAYERS[src] and dst not in CORE_USES.get(src, frozenset()):
            reasons.append(f'{src} may not import {dst} (same layer; CORE_USES says who may)')
        if reasons:
            found.append(f'{importer}:{line} imports {imported}: {"; ".join(reasons)}')
    return found


def test_every_package_has_a_layer() -> None:
    packages = {p.name for p in ROOT.iterdir() if (p / '__init__.py').is_file()}
    assert packages <= set(LAYERS) - {'base'}, f'give these a layer in LAYERS: {sorted(packages - set(LAYERS))}'
    assert {name for name, rank in LAYERS.items() if rank == LAYERS['grouping']} == CORE


def test_no_module_imports_a_layer_above_its_own() -> None:
    imports = list(package_imports())
    assert len(imports) > 200, 'the import scan found too little: is it reading the package?'
    bad = violations(imports)
    assert not bad, 'imports running up the layers:\n' + '\n'.join(bad)


def test_the_checker_names_each_offending_import() -> None:
    fake = [
        ('zone_group_ros.datasets.readers', 'zone_group_ros.grouping.filtering', 43),
        ('zone_group_ros.bench.realtime', 'zone_group_ros.cli.demo', 106),
        ('zone_group_ros.evaluation.report', 'zone_group_ros.bench.realtime', 86),
        ('zone_group_ros.geometry.ground', 'zone_group_ros.grouping.groups', 5),
        ('zone_group_ros.types', 'zone_group_ros.errors', 1),          # base inside base
        ('zone_group_ros.grouping.groups', 'zone_group_ros.geometry.ground', 7),   # CORE_USES
        ('zone_group_ros.bags.convert', 'zone_group_ros.datasets.mot', 9),         # a lower layer
        ('zone_group_ros.cli.report', 'zone_group_ros.evaluation.report', 3),
        ('zone_group_ros.cli.main', 'zone_group_ros', 15),
    ]
    bad = violations(fake)
    assert len(bad) == 4, bad
    assert bad[0] == ('zone_group_ros.datasets.readers:43 imports zone_group_ros.grouping.filtering: datasets does '
                      'not import grouping; grouping (layer 3) is above datasets (layer 2)')
    assert 'nothing outside cli/ imports cli' in bad[1] and 'cli (layer 8) is above bench (layer 7)' in bad[1]
    assert 'evaluation imports neither bench nor cli' in bad[2]
    assert bad[3].startswith('zone_group_ros.geometry.ground:5 ') and 'geometry may not import grouping' in bad[3]


def test_the_scan_sees_function_level_relative_and_dynamic_imports() -> None:
    source = '\n'.join([
        'from typing import TYPE_CHECKING',
        'import numpy',
        'from . import sequence',
        'from ..cli import main',
        'from zone_group_ros import ros',
        'def f():',
        '    from zone_group_ros.bench.realtime import run',
        '    import importlib',
        "    importlib.import_module('zone_group_ros.cli.demo')",
        'if TYPE_CHECKING:',
        '    import zone_group_ros.ros.node_base',
    ])
    found = sorted(imports_of(source, 'zone_group_ros.evaluation.report'), key=lambda item: item[1])
    assert found == [
        ('zone_group_ros.evaluation.sequence', 3), ('zone_group_ros.cli.main', 4), ('zone_group_ros.ros', 5),
        ('zone_group_ros.bench.realtime', 7), ('zone_group_ros.cli.demo', 9), ('zone_group_ros.ros.node_base', 11),
    ]
    assert [layer_of(name) for name, _ in found] == \
        ['evaluation', 'cli', 'ros', 'bench', 'cli', 'ros']
    assert list(imports_of('from . import groups', 'zone_group_ros.grouping', is_package=True)) == \
        [('zone_group_ros.grouping.groups', 1)]


@pytest.mark.parametrize(('path', 'name'), [
    ('grouping/__init__.py', 'zone_group_ros.grouping'),
    ('ros/tools/launcher.py', 'zone_group_ros.ros.tools.launcher'),
    ('types.py', 'zone_group_ros.types'),
])
def test_module_names_and_layers(path: str, name: str) -> None:
    assert module_name(ROOT / path) == name
    assert layer_of(name) == {'grouping': 'grouping', 'ros': 'ros', 'types': 'base'}[name.split('.')[1]]
