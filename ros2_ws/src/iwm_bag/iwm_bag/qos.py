"""QoS profiles between the graph's endpoints and a bag's ``offered_qos_profiles`` (rosbags'
``Qos``), without rclpy.

The recorder stores the profiles the publishers of a topic offered, as rosbag2 does; the
replay tool publishes each topic with the profile recorded, so a latched topic (the road
preview, the configurations) is latched again. The enum values are the rmw ones on both
sides (rclpy's policies are IntEnums of them); an infinite duration is written as rosbag2
writes it (2147483647 s, 4294967295 ns). ``iwm_msgs_py.interfaces.replay_qos`` turns
``ReplayQos`` into an rclpy ``QoSProfile``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

__all__ = ["INFINITE", "OfferedProfile", "ReplayQos", "replay_qos_of", "to_bag_qos"]

INFINITE = QosTime(2147483647, 4294967295)  # RMW_DURATION_INFINITE as rosbag2 writes it
_INFINITE_NS = 2**63 - 1


class _Duration(Protocol):
    @property
    def nanoseconds(self) -> int: ...


class OfferedProfile(Protocol):
    """What a publisher offers (rclpy's ``QoSProfile`` is one)."""

    history: int
    depth: int
    reliability: int
    durability: int
    deadline: _Duration
    lifespan: _Duration
    liveliness: int
    liveliness_lease_duration: _Duration
    avoid_ros_namespace_conventions: bool


@dataclass(frozen=True)
class ReplayQos:
    """The profile a topic is replayed with; durations in ns, 0 for the rmw's default."""

    keep_all: bool
    depth: int
    reliable: bool
    latched: bool
    deadline_ns: int
    lifespan_ns: int
    lease_ns: int


def _to_time(ns: int) -> QosTime:
    if ns >= _INFINITE_NS or ns < 0:
        return INFINITE
    sec, nsec = divmod(ns, 1_000_000_000)
    return QosTime(int(sec), int(nsec))


def _ns(t: QosTime) -> int:
    if (t.sec, t.nsec) == (INFINITE.sec, INFINITE.nsec):
        return 0  # the rmw's default, i.e. infinite
    return int(t.sec) * 1_000_000_000 + int(t.nsec)


def to_bag_qos(profile: OfferedProfile) -> Qos:
    """A publisher's offered QoS as a bag records it.

    Parameters
    ----------
    profile : OfferedProfile
        What DDS discovery reports of a publisher (history, depth, reliability, durability ...).

    Returns
    -------
    Qos
        The profile in rosbags' ``offered_qos_profiles`` terms.
    """
    return Qos(QosHistory(int(profile.history)), int(profile.depth), QosReliability(int(profile.reliability)),
               QosDurability(int(profile.durability)), _to_time(profile.deadline.nanoseconds),
               _to_time(profile.lifespan.nanoseconds), QosLiveliness(int(profile.liveliness)),
               _to_time(profile.liveliness_lease_duration.nanoseconds), bool(profile.avoid_ros_namespace_conventions))


def replay_qos_of(profiles: Sequence[Qos]) -> ReplayQos | None:
    """The profile to replay a topic with: the first offered one, reliable and latched if any
    publisher was.

    Parameters
    ----------
    profiles : sequence of Qos
        The profiles the bag recorded for the topic.

    Returns
    -------
    ReplayQos or None
        None when the bag recorded none.
    """
    if not profiles:
        return None
    first = profiles[0]
    keep_all = first.history == QosHistory.KEEP_ALL
    return ReplayQos(keep_all=keep_all, depth=1 if keep_all else max(int(first.depth), 1),
                     reliable=any(p.reliability == QosReliability.RELIABLE for p in profiles),
                     latched=any(p.durability == QosDurability.TRANSIENT_LOCAL for p in profiles),
                     deadline_ns=_ns(first.deadline), lifespan_ns=_ns(first.lifespan),
                     lease_ns=_ns(first.liveliness_lease_duration))
