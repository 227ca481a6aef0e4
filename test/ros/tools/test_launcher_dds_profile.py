"""zone-group launch gives its node processes config/fastdds_live.xml, unless the user chose a profile."""

from __future__ import annotations

from pathlib import Path

import pytest

from zone_group_ros.ros.tools.launcher import dds_profile_env


def test_children_get_the_shipped_profile(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv('FASTRTPS_DEFAULT_PROFILES_FILE', raising=False)
    monkeypatch.delenv('FASTDDS_DEFAULT_PROFILES_FILE', raising=False)
    env = dds_profile_env()
    path = Path(env['FASTRTPS_DEFAULT_PROFILES_FILE'])
    assert path.name == 'fastdds_live.xml' and env['FASTDDS_DEFAULT_PROFILES_FILE'] == str(path)
    text = path.read_text()
    assert '<type>UDPv4</type>' in text and '<receiveBufferSize>33554432</receiveBufferSize>' in text
    assert '<useBuiltinTransports>false</useBuiltinTransports>' in text


def test_a_profile_of_the_user_wins(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('FASTRTPS_DEFAULT_PROFILES_FILE', '/etc/mine.xml')
    assert dds_profile_env() == {}
