"""QoS of recorded and played topics, as rosbag2 chooses it (rosbag2_storage ``qos.cpp``).

- :func:`adapt_request_to_offers` (``Rosbag2QoS::adapt_request_to_offers``): the recorder's subscription
  QoS for a topic, from the publishers it discovers: reliable only if every publisher is reliable (else
  best effort, which matches every publisher), transient local only if every publisher is transient local
  (then latched messages published before the recorder started are received).
- :func:`adapt_offer_to_recorded_offers` (``Rosbag2QoS::adapt_offer_to_recorded_offers``): the player's
  publisher QoS for a topic: the recorded publishers' profile when they all agree on the policies that
  decide compatibility, else the default offer.
- :func:`to_bag_qos` turns an rclpy profile into the ``rosbags`` ``Qos`` tuple that
  :class:`~zone_group_ros.bags.writer.BagWriter` writes to ``offered_qos_profiles``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

_INFINITE_NS = 9223372036854775807


def _time(duration: Any) -> QosTime:
    ns = int(getattr(duration, 'nanoseconds', 0))
    if ns >= _INFINITE_NS or ns < 0:
        ns = _INFINITE_NS
    sec, nsec = divmod(ns, 1_000_000_000)
    return QosTime(sec, nsec)


def _enum(cls: Any, policy: Any) -> Any:
    return cls.__members__.get(getattr(policy, 'name', ''), cls.UNKNOWN)


def to_bag_qos(profile: QoSProfile) -> Qos:
    """An rclpy QoS profile (e.g. a publisher's, from ``get_publishers_info_by_topic``) as a bag ``Qos``."""
    return Qos(_enum(QosHistory, profile.history), int(profile.depth), _enum(QosReliability, profile.reliability),
               _enum(QosDurability, profile.durability), _time(profile.deadline), _time(profile.lifespan),
               _enum(QosLiveliness, profile.liveliness), _time(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


def adapt_request_to_offers(offers: Sequence[QoSProfile], depth: int,
                            warn: Callable[[str], None] | None = None, topic: str = '') -> QoSProfile:
    """The subscription QoS that receives from every publisher in ``offers`` (rosbag2's recorder rule)."""
    qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    if not offers:
        return qos
    reliable = sum(1 for o in offers if o.reliability == ReliabilityPolicy.RELIABLE)
    latched = sum(1 for o in offers if o.durability == DurabilityPolicy.TRANSIENT_LOCAL)
    if reliable < len(offers):
        qos.reliability = ReliabilityPolicy.BEST_EFFORT
        if reliable and warn is not None:
            warn(f'{topic}: some but not all publishers are reliable: recording best effort (every publisher '
                 f'matches; messages of the reliable ones may be dropped)')
    if latched == len(offers):
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    elif latched and warn is not None:
        warn(f'{topic}: some but not all publishers are transient local: recording volatile (latched messages '
             f'published before the recorder started are not received)')
    return qos


def _duration(t: QosTime) -> Duration | None:
    ns = int(t.sec) * 1_000_000_000 + int(t.nsec)
    return None if ns <= 0 or ns >= _INFINITE_NS else Duration(nanoseconds=ns)


def adapt_offer_to_recorded_offers(profiles: Sequence[Qos], depth: int,
                                   warn: Callable[[str], None] | None = None, topic: str = '') -> QoSProfile:
    """The publisher QoS that offers what the recorded publishers offered (rosbag2's player rule).

    History is always keep-last ``depth`` (rosbag2 uses its default history too), liveliness automatic
    (a player cannot assert a recorded publisher's manual liveliness). Without recorded
    profiles, or when they disagree on reliability, durability, deadline or liveliness, the default offer
    (reliable, volatile) is used.
    """
    qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    if not profiles:
        return qos
    keys = {(p.reliability, p.durability, p.deadline, p.liveliness, p.liveliness_lease_duration) for p in profiles}
    if len(keys) > 1:
        if warn is not None:
            warn(f'{topic}: the recorded publishers offered different QoS profiles: playing with the default '
                 f'offer (reliable, volatile)')
        return qos
    p = profiles[0]
    if p.reliability == QosReliability.BEST_EFFORT:
        qos.reliability = ReliabilityPolicy.BEST_EFFORT
    if p.durability == QosDurability.TRANSIENT_LOCAL:
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    for name, value in (('deadline', p.deadline), ('lifespan', p.lifespan),
                        ('liveliness_lease_duration', p.liveliness_lease_duration)):
        duration = _duration(value)
        if duration is not None:
            setattr(qos, name, duration)
    return qos


def describe(qos: QoSProfile) -> str:
    """``reliable/volatile`` style summary for log lines."""
    return f'{qos.reliability.name.lower()}/{qos.durability.name.lower()}'
