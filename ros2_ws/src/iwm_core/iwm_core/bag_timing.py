"""Timing of a recorded run, from its MCAP bag alone (pure, no rclpy).

The recorder stamps every message with its arrival time (log time, wall clock, ns); the
state and command messages carry the sim time of the state (their header stamp, the first
field of their CDR payload, read without deserialising). From these:

- real-time factor: sim time spanned by the outputs over the wall time they took to arrive;
- state period: intervals between the arrivals of consecutive states (p50/p99/max, us);
- command latency: arrival of the command answering state k minus arrival of state k;
- fresh fraction: states whose answer arrived before the next state did (what the plant
  needs to apply the answer to the previous state at the next step).

The recorder's arrival times include its own delivery delay, so these figures bound the
plant's own (``/diagnostics``, also in the bag: the plant's last whole-run report and the
controller's counters are returned as recorded).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_typestore

from .bags import COMMAND_TOPIC, OUTPUTS_TOPIC, STATE_TOPIC, graph_topic, iter_messages
from .errors import ConfigError

__all__ = ["BagTiming", "bag_timing"]

DIAGNOSTICS_TOPIC = "/diagnostics"
_STAMP = struct.Struct("<iI")


@dataclass
class BagTiming:
    messages: dict[str, int] = field(default_factory=dict)
    real_time_factor: float = float("nan")
    period_us: tuple[float, float, float] = (float("nan"),) * 3  # p50, p99, max
    latency_us: tuple[float, float, float] = (float("nan"),) * 3
    fresh_fraction: float = float("nan")
    diagnostics: dict[str, dict[str, str]] = field(default_factory=dict)  # last status per name
    complete: bool = True


def _stamp_ns(data: bytes) -> int:
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return int(sec) * 1_000_000_000 + int(nanosec)


def _percentiles(values_ns: np.ndarray) -> tuple[float, float, float]:
    if values_ns.size == 0:
        return (float("nan"),) * 3
    us = values_ns * 1e-3
    return float(np.percentile(us, 50)), float(np.percentile(us, 99)), float(us.max())


def bag_timing(path: Path, namespace: str | None = None) -> BagTiming:
    """Timing figures of the run recorded in ``path`` (of the graph under ``namespace``, or
    the one graph the bag holds)."""
    if not path.is_file():
        raise ConfigError(f"bag {path}: {'is not a regular file' if path.exists() else 'does not exist'}")
    typestore = get_typestore(Stores.ROS2_JAZZY)
    result = BagTiming()
    by_topic: dict[str, list[tuple[int, int]]] = {}
    for item in iter_messages(path):
        if isinstance(item, str):
            result.complete = False
            break
        topic, msgtype, record = item
        result.messages[topic] = result.messages.get(topic, 0) + 1
        if any(topic.endswith(f"/{relative}") for relative in (STATE_TOPIC, COMMAND_TOPIC, OUTPUTS_TOPIC)):
            by_topic.setdefault(topic, []).append((_stamp_ns(record.data), record.log_time))
        elif topic == DIAGNOSTICS_TOPIC:
            msg: Any = typestore.deserialize_cdr(record.data, msgtype)
            for s in msg.status:
                result.diagnostics[s.name] = {"level": str(s.level), "message": s.message,
                                              **{kv.key: kv.value for kv in s.values}}
    arrivals = {relative: by_topic.get(graph_topic(by_topic, relative, namespace, path) or "", [])
                for relative in (STATE_TOPIC, COMMAND_TOPIC, OUTPUTS_TOPIC)}
    outputs = np.array(arrivals[OUTPUTS_TOPIC], dtype=np.int64).reshape(-1, 2)
    if len(outputs) > 1:
        sim = outputs[:, 0].max() - outputs[:, 0].min()
        wall = outputs[:, 1].max() - outputs[:, 1].min()
        result.real_time_factor = float(sim / wall) if wall > 0 else float("nan")
    states = np.array(arrivals[STATE_TOPIC], dtype=np.int64).reshape(-1, 2)
    if len(states) > 1:
        states = states[np.argsort(states[:, 0], kind="stable")]
        result.period_us = _percentiles(np.diff(states[:, 1]))
        answers: dict[int, int] = {}
        for stamp, arrived in arrivals[COMMAND_TOPIC]:
            answers.setdefault(stamp, arrived)  # the first answer to each state
        got = np.array([answers.get(int(s), -1) for s in states[:, 0]], dtype=np.int64)
        answered = got >= 0
        result.latency_us = _percentiles((got - states[:, 1])[answered])
        # fresh: the answer to state k came before state k+1 (the last state has no successor)
        before_next = answered[:-1] & (got[:-1] < states[1:, 1])
        result.fresh_fraction = float(before_next.mean())
    return result
