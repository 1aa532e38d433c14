"""QoS profiles between rclpy and a bag's ``offered_qos_profiles`` (rosbags' ``Qos``).

The recorder stores the profiles the publishers of a topic offered, as rosbag2 does; the
replay tool publishes each topic with the profile recorded, so a latched topic (the road
preview, the configurations) is latched again. The enum values are the rmw ones on both
sides; an infinite duration is written as rosbag2 writes it (2147483647 s, 4294967295 ns).
"""

from __future__ import annotations

from collections.abc import Sequence

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

__all__ = ["INFINITE", "from_bag_qos", "to_bag_qos"]

INFINITE = QosTime(2147483647, 4294967295)  # RMW_DURATION_INFINITE as rosbag2 writes it
_INFINITE_NS = 2**63 - 1


def _to_time(d: Duration) -> QosTime:
    ns = d.nanoseconds
    if ns >= _INFINITE_NS or ns < 0:
        return INFINITE
    sec, nsec = divmod(ns, 1_000_000_000)
    return QosTime(int(sec), int(nsec))


def _from_time(t: QosTime) -> Duration:
    if (t.sec, t.nsec) == (INFINITE.sec, INFINITE.nsec) or (t.sec, t.nsec) == (0, 0):
        return Duration()  # 0: the rmw's default, i.e. infinite
    return Duration(seconds=t.sec, nanoseconds=t.nsec)


def to_bag_qos(profile: QoSProfile) -> Qos:
    return Qos(QosHistory(int(profile.history)), int(profile.depth), QosReliability(int(profile.reliability)),
               QosDurability(int(profile.durability)), _to_time(profile.deadline), _to_time(profile.lifespan),
               QosLiveliness(int(profile.liveliness)), _to_time(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


def from_bag_qos(profiles: Sequence[Qos], default: QoSProfile) -> QoSProfile:
    """The profile to replay a topic with: the first offered one (reliable and latched if
    any publisher was), ``default`` when the bag recorded none."""
    if not profiles:
        return default
    first = profiles[0]
    reliable = any(p.reliability == QosReliability.RELIABLE for p in profiles)
    latched = any(p.durability == QosDurability.TRANSIENT_LOCAL for p in profiles)
    history = HistoryPolicy.KEEP_ALL if first.history == QosHistory.KEEP_ALL else HistoryPolicy.KEEP_LAST
    return QoSProfile(history=history, depth=max(int(first.depth), 1) if history == HistoryPolicy.KEEP_LAST else 1,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
                      deadline=_from_time(first.deadline), lifespan=_from_time(first.lifespan),
                      liveliness=LivelinessPolicy.AUTOMATIC, liveliness_lease_duration=_from_time(
                          first.liveliness_lease_duration))
