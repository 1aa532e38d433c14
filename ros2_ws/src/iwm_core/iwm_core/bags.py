"""Offline scoring of recorded MCAP bags: the RMS of the plant's outputs, per segment.

Reads with ``mcap`` (sequentially, so a bag whose recorder was killed before writing its
summary still scores up to its last complete chunk) and deserialises CDR with rosbags'
Jazzy typestore. No rclpy: bags are scored on machines without ROS.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.typesys import Stores, get_typestore

from .errors import ConfigError
from .metrics import PerformanceRms, RunningRms
from .models import OUTPUT_NAMES

__all__ = ["OUTPUTS_TOPIC", "BagScore", "score_bag"]

OUTPUTS_TOPIC = "/iwm/outputs"
COMMAND_TOPIC = "/iwm/damper_command"


@dataclass
class BagScore:
    path: Path
    messages: dict[str, int] = field(default_factory=dict)
    overall: PerformanceRms | None = None
    segments: list[tuple[float, float, PerformanceRms]] = field(default_factory=list)  # (t0, t1, rms) s
    sim_duration: float = 0.0  # s, from the outputs' stamps
    mean_coefficients: dict[str, float] = field(default_factory=dict)  # N s/m
    complete: bool = True  # False when the file ended early (recorder killed)


def score_bag(path: Path, segment_seconds: float | None = None) -> BagScore:
    """RMS of SMA, TD, SD, MGD from /iwm/outputs; segments of ``segment_seconds`` sim time."""
    if not path.is_file():
        raise ConfigError(f"bag {path}: does not exist")
    if segment_seconds is not None and not segment_seconds > 0:
        raise ConfigError(f"segment = {segment_seconds!r} s: must be > 0")
    typestore = get_typestore(Stores.ROS2_JAZZY)
    result = BagScore(path)
    stamps: list[float] = []
    values: list[tuple[float, ...]] = []
    coeff_sum: dict[str, float] = {}
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}  # id -> (topic, type)
    with open(path, "rb") as stream:
        # record by record, in file order: what a killed recorder flushed is all readable
        try:
            for record in StreamReader(stream).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
                elif isinstance(record, Message) and record.channel_id in channels:
                    topic, msgtype = channels[record.channel_id]
                    result.messages[topic] = result.messages.get(topic, 0) + 1
                    if topic == OUTPUTS_TOPIC:
                        msg: Any = typestore.deserialize_cdr(record.data, msgtype)
                        named = dict(zip(msg.name, msg.position))
                        stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
                        values.append(tuple(named[k] for k in OUTPUT_NAMES))
                    elif topic == COMMAND_TOPIC:
                        cmd: Any = typestore.deserialize_cdr(record.data, msgtype)
                        for name, c in zip(cmd.name, cmd.effort):
                            coeff_sum[name] = coeff_sum.get(name, 0.0) + float(c)
        except McapError:
            result.complete = False
    if not values:
        raise ConfigError(f"bag {path}: no {OUTPUTS_TOPIC} messages to score")
    t = np.array(stamps)
    v = np.array(values)
    order = np.argsort(t, kind="stable")
    t, v = t[order], v[order]
    acc = RunningRms()
    for row in v:
        acc.add(*row)
    result.overall = acc.value()
    result.sim_duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
    n_cmd = result.messages.get(COMMAND_TOPIC, 0)
    result.mean_coefficients = {k: s / n_cmd for k, s in coeff_sum.items()} if n_cmd else {}
    if segment_seconds:
        edges = np.arange(t[0], t[-1] + segment_seconds, segment_seconds)
        for a, b in pairwise(edges):
            inside = (t >= a - 1e-12) & (t < b - 1e-12)
            if inside.any():
                rms = PerformanceRms.from_array(np.sqrt(np.mean(v[inside] ** 2, axis=0)))
                result.segments.append((float(a), float(b), rms))
    return result
