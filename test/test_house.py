"""House rules that no linter checks: no function in ``zone_group_ros/`` over 80 lines without a reason.

A function's length is counted from its ``def`` line to its last line (decorators not counted, its docstring and
any nested function or class counted: that is what a reader has to hold at once). A function may be longer when
its docstring has a line that starts with ``Long because:`` and says why it stays in one piece.

Lint (``ruff check .``, rules in ``ruff.toml``) and types (``mypy``, settings in ``mypy.ini``) run in ``make test``
before pytest, not from here.
"""

from __future__ import annotations

import ast
from pathlib import Path

import zone_group_ros

MAX_LINES = 80
REASON = 'Long because:'
PACKAGE = Path(zone_group_ros.__file__).parent

def long_functions(source: str, max_lines: int = MAX_LINES) -> list[tuple[str, int, int]]:
    """``(qualified name, first line, length)`` of each function over ``max_lines`` lines without a reason."""
    found: list[tuple[str, int, int]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f'{prefix}{child.name}'
                if not isinstance(child, ast.ClassDef):
                    length = (child.end_lineno or child.lineno) - child.lineno + 1
                    doc = ast.get_docstring(child) or ''
                    justified = any(line.strip().startswith(REASON) for line in doc.splitlines())
                    if length > max_lines and not justified:
                        found.append((name, child.lineno, length))
                visit(child, f'{name}.')
            else:
                visit(child, prefix)

    visit(ast.parse(source), '')
    return found


def package_long_functions() -> dict[tuple[str, str], tuple[int, int]]:
    """Every unjustified long function of the package: (module path, name) -> (first line, length)."""
    out: dict[tuple[str, str], tuple[int, int]] = {}
    for path in sorted(PACKAGE.rglob('*.py')):
        rel = path.relative_to(PACKAGE).as_posix()
        for name, line, length in long_functions(path.read_text(encoding='utf-8')):
            out[(rel, name)] = (line, length)
    return out


def test_no_function_is_over_80_lines_without_a_reason() -> None:
    found = package_long_functions()
    offenders = [f'zone_group_ros/{rel}:{line} {name} is {length} lines (split it, or say why in its docstring: '
                 f'a line starting "{REASON}")'
                 for (rel, name), (line, length) in sorted(found.items())]
    assert not offenders, '\n'.join(offenders)


def test_the_checker_finds_a_long_function_nested_ones_too_and_accepts_a_reason() -> None:
    def body(indent: int) -> str:
        return '\n'.join(' ' * indent + f'x{i} = {i}' for i in range(80))

    source = '\n'.join([
        'def short():', '    return 1',
        'def long():', body(4), '    return x0',
        'class Node:', '    def method(self):', '        """Long because: a test of the checker."""', body(8),
        'def factory():', '    class Inner:', '        def deep(self):', body(12), '            return 0',
        '    return Inner',
    ])
    found = long_functions(source)
    assert [(name, length) for name, _, length in found] == [('long', 82), ('factory', 85), ('factory.Inner.deep', 82)]
    assert long_functions(source, max_lines=1000) == []
