"""diagnostic_msgs/DiagnosticArray for the nodes' status on /diagnostics (about 1 Hz).

Each node reports DiagnosticStatus entries named "<node name>: <what>", hardware_id the
node's fully qualified name, with named values carrying their units in the key
("command latency p99 (us)"), as the ROS 2 diagnostics tools expect.
"""

from __future__ import annotations

from collections.abc import Iterable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from .interfaces import to_time

__all__ = ["diagnostic_array", "status", "values_of"]


def status(name: str, hardware_id: str, level: int, message: str,
           values: Iterable[tuple[str, str]]) -> DiagnosticStatus:
    """One status; ``level`` 0 OK, 1 WARN, 2 ERROR, 3 STALE."""
    return DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=v) for k, v in values])


def diagnostic_array(stamp_ns: int, statuses: Iterable[DiagnosticStatus]) -> DiagnosticArray:
    """The statuses, stamped ``stamp_ns`` (ns; sim time for the plant, which owns it)."""
    msg = DiagnosticArray(status=list(statuses))
    msg.header.stamp = to_time(stamp_ns)
    return msg


def values_of(entry: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in entry.values}
