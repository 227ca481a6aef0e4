"""Tests of zone_group_ros.detection.stamp_match.StampMatcher."""

from __future__ import annotations

import pytest

from zone_group_ros.detection.stamp_match import StampMatcher
from zone_group_ros.errors import ConfigError


def test_item_before_request() -> None:
    m: StampMatcher[str, str] = StampMatcher(window=1.0)
    assert m.add_item(5, 'truth5', now=0.0) == []
    assert m.request(5, 'key5', now=0.2) == 'truth5'
    assert m.buffered == 0 and m.pending == 0
    assert m.request(5, 'again', now=0.3) is None  # consumed: a second request waits


def test_item_after_request_within_window() -> None:
    m: StampMatcher[str, str] = StampMatcher(window=1.0)
    assert m.request(7, 'key7', now=10.0) is None
    assert m.pending == 1
    assert m.add_item(8, 'truth8', now=10.5) == []
    assert m.add_item(7, 'truth7', now=10.9) == [('key7', 'truth7')]
    assert m.pending == 0 and m.buffered == 1
    assert m.expire(now=100.0) == []


def test_item_too_late_is_reported_by_expire() -> None:
    m: StampMatcher[str, str] = StampMatcher(window=1.0)
    assert m.request(7, 'key7', now=10.0) is None
    assert m.add_item(7, 'truth7', now=11.5) == []
    assert m.expire(now=11.6) == ['key7']
    assert m.request(7, 'key7b', now=11.7) == 'truth7'


def test_expire_only_old_requests() -> None:
    m: StampMatcher[str, int] = StampMatcher(window=0.5)
    m.request(1, 1, now=0.0)
    m.request(2, 2, now=0.4)
    assert m.expire(now=0.6) == [1]
    assert m.expire(now=0.95) == [2]
    assert m.pending == 0


def test_capacity_drops_oldest() -> None:
    m: StampMatcher[str, int] = StampMatcher(window=1.0, capacity=2)
    for s in (1, 2, 3):
        m.add_item(s, f't{s}', now=0.0)
    assert m.buffered == 2
    assert m.request(1, 1, now=0.1) is None
    assert m.request(3, 3, now=0.1) == 't3'


def test_bad_arguments() -> None:
    with pytest.raises(ConfigError, match=r'^window must be >= 0 seconds, got -1.0$'):
        StampMatcher(window=-1.0)
    with pytest.raises(ConfigError, match=r'^capacity must be >= 1, got 0$'):
        StampMatcher(window=1.0, capacity=0)
