"""Where the shipped parameter files (``config/*.yaml``) are: the source tree, else the installed share folder."""

from __future__ import annotations

from pathlib import Path

from zone_group_ros.errors import ConfigError

SOURCE_CONFIG = Path(__file__).resolve().parents[1] / 'config'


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
    except Exception as exc:  # noqa: BLE001 - PackageNotFoundError, or no AMENT_PREFIX_PATH at all
        raise ConfigError(f'config/{name} not found in {SOURCE_CONFIG} nor in an ament install ({exc})') from exc
    if not installed.is_file():
        raise ConfigError(f'config/{name} not found in {SOURCE_CONFIG} nor in {installed.parent}')
    return installed
