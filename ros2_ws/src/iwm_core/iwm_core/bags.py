"""Offline scoring of recorded MCAP bags: the RMS of the plant's outputs, per segment.

Reads with ``mcap`` (sequentially, so a bag whose recorder was killed before writing its
summary still scores up to its last complete chunk) and deserialises CDR with rosbags'
Jazzy typestore. No rclpy: bags are scored on machines without ROS.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore

from .errors import ConfigError
from .metrics import PerformanceRms, RunningRms
from .models import OUTPUT_NAMES

__all__ = ["COMMAND_TOPIC", "OUTPUTS_TOPIC", "STATE_TOPIC", "BagScore", "graph_topic", "iter_messages", "score_bag"]

# The graph's topic names relative to its namespace (as iwm_msgs_py.interfaces has them;
# a test checks they agree): a bag recorded under /fl has /fl/iwm/outputs.
OUTPUTS_TOPIC = "iwm/outputs"
COMMAND_TOPIC = "iwm/damper_command"
STATE_TOPIC = "iwm/state"


@dataclass
class BagScore:
    path: Path
    messages: dict[str, int] = field(default_factory=dict)
    overall: PerformanceRms | None = None
    segments: list[tuple[float, float, PerformanceRms]] = field(default_factory=list)  # (t0, t1, rms) s
    sim_duration: float = 0.0  # s, from the outputs' stamps
    mean_coefficients: dict[str, float] = field(default_factory=dict)  # N s/m
    complete: bool = True  # the file is whole and the plant's final report says it finished as planned
    file_complete: bool = True  # False when the file ended early (recorder killed) or is damaged
    run_finished: bool | None = None  # the plant's last /diagnostics report: finished, not failed
    # (None: the bag holds no report of the plant)
    damage: str = ""  # why the file could not be read to its end
    unreadable: dict[str, int] = field(default_factory=dict)  # per topic: messages not of its type
    namespace: str = ""  # of the graph scored ("" for the root namespace)


def graph_topic(topics: Iterable[str], relative: str, namespace: str | None, path: Path) -> str | None:
    """The one topic of ``topics`` that is ``relative`` under ``namespace`` (any namespace
    when None); ConfigError when several graphs' topics match."""
    found = sorted(t for t in topics if _matches(t, relative, namespace))
    if len(found) > 1:
        raise ConfigError(f"bag {path}: several graphs recorded ({', '.join(found)}): choose one with --namespace")
    return found[0] if found else None


MCAP_MAGIC = b"\x89MCAP0\r\n"
MAX_SEGMENTS = 100_000
DIAGNOSTICS_TOPIC = "/diagnostics"


def iter_messages(path: Path) -> Iterator[tuple[str, str, Message] | str]:
    """(topic, type, message) in file order (chunk CRCs checked), then the reason as a
    string when the file ended early or is damaged past that point (a killed recorder:
    everything it flushed is still read)."""
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    with open(path, "rb") as stream:
        if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise ConfigError(f"bag {path}: not an MCAP file")
        stream.seek(0)
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
                elif isinstance(record, Message) and record.channel_id in channels:
                    yield (*channels[record.channel_id], record)
        except Exception as exc:
            # a truncated or damaged file (McapError, a CRC mismatch, zstd or lz4 errors, short
            # reads, bad lengths: the readers raise all of these): what came before is
            # scored and the file is marked incomplete
            yield f"{type(exc).__name__} at byte {stream.tell()}"


def _matches(topic: str, relative: str, namespace: str | None) -> bool:
    if namespace is None:
        return topic == f"/{relative}" or topic.endswith(f"/{relative}")
    return topic == (f"{namespace.rstrip('/')}/{relative}" if namespace.strip("/") else f"/{relative}")


def score_bag(path: Path, segment_seconds: float | None = None, namespace: str | None = None) -> BagScore:
    """RMS of SMA, TD, SD, MGD from the graph's outputs (under ``namespace``, or the one graph
    the bag holds); segments of ``segment_seconds`` sim time."""
    if not path.is_file():
        raise ConfigError(f"bag {path}: {'is not a regular file' if path.exists() else 'does not exist'}")
    if segment_seconds is not None and not segment_seconds > 0:
        raise ConfigError(f"segment = {segment_seconds!r} s: must be > 0")
    typestore = get_typestore(Stores.ROS2_JAZZY)
    result = BagScore(path)
    outputs: dict[str, tuple[list[float], list[tuple[float, ...]]]] = {}  # per candidate topic
    coefficients: dict[tuple[str, str], tuple[dict[str, float], list[int]]] = {}  # (topic, source)
    plant_reports: dict[str, dict[str, str]] = {}
    for item in iter_messages(path):
        if isinstance(item, str):
            result.file_complete, result.damage = False, item
            break
        topic, msgtype, record = item
        result.messages[topic] = result.messages.get(topic, 0) + 1
        wanted = topic == DIAGNOSTICS_TOPIC or _matches(topic, OUTPUTS_TOPIC, namespace) \
            or _matches(topic, COMMAND_TOPIC, namespace)
        if not wanted:
            continue
        try:
            msg: Any = typestore.deserialize_cdr(record.data, msgtype)
            if topic == DIAGNOSTICS_TOPIC:
                for s in msg.status:
                    if s.name.endswith(": timing (whole run)"):
                        plant_reports[s.hardware_id] = {kv.key: kv.value for kv in s.values}
            elif _matches(topic, OUTPUTS_TOPIC, namespace):
                named = dict(zip(msg.name, msg.position))
                row = tuple(float(named[k]) for k in OUTPUT_NAMES)
                stamps, values = outputs.setdefault(topic, ([], []))
                stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
                values.append(row)
            else:
                sums, count = coefficients.setdefault((topic, msg.header.frame_id), ({}, [0]))
                count[0] += 1
                for name, c in zip(msg.name, msg.effort):
                    sums[name] = sums.get(name, 0.0) + float(c)
        except (SerdeError, KeyError, ValueError, TypeError):
            # a message that is not what its topic carries (another publisher's): counted, skipped
            result.unreadable[topic] = result.unreadable.get(topic, 0) + 1
    outputs_topic = graph_topic(outputs, OUTPUTS_TOPIC, namespace, path)
    if outputs_topic is None:
        where = f" under namespace {namespace!r}" if namespace is not None else ""
        damage = f" (the file ends or is damaged early: {result.damage})" if result.damage else ""
        raise ConfigError(f"bag {path}: no {OUTPUTS_TOPIC} messages{where} to score{damage}")
    result.namespace = outputs_topic[:-len(OUTPUTS_TOPIC) - 1]
    report = plant_reports.get(f"{result.namespace}/iwm_plant")
    # the mean coefficients of the controller the plant was bound to (others were refused)
    bound = (report or {}).get("bound controller", "")
    command_topic = f"{result.namespace}/{COMMAND_TOPIC}"
    totals: dict[str, float] = {}
    n_commands = 0
    for (topic, source), (sums, count) in coefficients.items():
        if topic == command_topic and (not bound or source == bound):
            for name, value in sums.items():
                totals[name] = totals.get(name, 0.0) + value
            n_commands += count[0]
    if report is not None:
        result.run_finished = report.get("finished") == "True" and not report.get("failed")
    result.complete = result.file_complete and result.run_finished is True
    stamps, values = outputs[outputs_topic]
    result.mean_coefficients = {k: v / n_commands for k, v in totals.items()} if n_commands else {}
    t = np.array(stamps)
    v = np.array(values)
    order = np.argsort(t, kind="stable")
    t, v = t[order], v[order]
    acc = RunningRms()
    for row in v:
        acc.add(*row)
    result.overall = acc.value()
    result.sim_duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
    if segment_seconds:
        if (t[-1] - t[0]) / segment_seconds > MAX_SEGMENTS:
            raise ConfigError(f"segment = {segment_seconds:g} s: more than {MAX_SEGMENTS} segments in "
                              f"{t[-1] - t[0]:g} s of sim time")
        edges = np.arange(t[0], t[-1] + segment_seconds, segment_seconds)
        for a, b in pairwise(edges):
            inside = (t >= a - 1e-12) & (t < b - 1e-12)
            if inside.any():
                rms = PerformanceRms.from_array(np.sqrt(np.mean(v[inside] ** 2, axis=0)))
                result.segments.append((float(a), float(b), rms))
    return result
