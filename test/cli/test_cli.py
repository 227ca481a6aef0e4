"""The zone-group entry point: help, version, and a clean error for an unknown command."""

from __future__ import annotations

import subprocess

from conftest import VENV_BIN

from zone_group_ros import __version__
from zone_group_ros.cli.main import SUBCOMMANDS


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(VENV_BIN / 'zone-group'), *args], capture_output=True, text=True, timeout=60)


def test_help_lists_every_subcommand() -> None:
    result = _run('--help')
    assert result.returncode == 0, result.stderr
    for name in SUBCOMMANDS:
        assert f'    {name}' in result.stdout, f'{name} missing from --help'


def test_version() -> None:
    result = _run('--version')
    assert result.returncode == 0
    assert result.stdout.strip() == f'zone-group {__version__}'


def test_unknown_subcommand_fails() -> None:
    result = _run('no-such-command')
    assert result.returncode == 2
    assert "invalid choice: 'no-such-command'" in result.stderr


def test_no_subcommand_prints_help_and_fails() -> None:
    result = _run()
    assert result.returncode == 2
    assert 'usage: zone-group' in result.stdout
