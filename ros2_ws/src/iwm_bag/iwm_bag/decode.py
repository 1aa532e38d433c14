"""A bag's run decoded: its series (outputs, states, commands, the damper record), its
configurations and reports, and how complete it is (what is missing, cut or unreadable).
CDR is deserialised with rosbags' Jazzy typestore; the file is ``read``'s. No rclpy.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Metadata
from numpy.typing import NDArray
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore

from iwm_bag.metadata_check import metadata_problems
from iwm_bag.read import graph_topic, iter_messages, topic_matches
from iwm_core.errors import ConfigError
from iwm_core.physics.models import OUTPUT_NAMES
from iwm_msgs_py.cdr import frame_id_of, stamp_ns
from iwm_msgs_py.graph import (
    ALL_TOPICS,
    APPLIED_TIMING_ENTRIES,
    BATCH_TYPE,
    BATCHED_BEFORE,
    CONFIGURATION_SUFFIX,
    CONTROLLER_REPORT,
    TOPIC_APPLIED,
    TOPIC_COMMAND,
    TOPIC_CONFIG,
    TOPIC_DIAGNOSTICS,
    TOPIC_OUTPUTS,
    TOPIC_STATE,
    TOPICS_RECORD,
    WHOLE_RUN_REPORT,
    final_report_finished,
    graph_name,
    timing_entries_start,
)

__all__ = ["APPLIED_TOPIC", "COMMAND_TOPIC", "CONFIG_TOPIC", "DIAGNOSTICS_TOPIC", "OUTPUTS_TOPIC", "STATE_TOPIC",
           "BagRun", "read_bag", "step_records"]

# the graph's topic names relative to its namespace: a bag recorded under /fl has /fl/iwm/outputs
OUTPUTS_TOPIC, COMMAND_TOPIC, STATE_TOPIC = TOPIC_OUTPUTS, TOPIC_COMMAND, TOPIC_STATE
APPLIED_TOPIC, CONFIG_TOPIC, DIAGNOSTICS_TOPIC = TOPIC_APPLIED, TOPIC_CONFIG, TOPIC_DIAGNOSTICS

Array = NDArray[np.float64]


@dataclass
class BagRun:
    """What one graph recorded in a bag: series by sim time (s), arrivals by the recorder's
    clock (ns), and the configurations and reports the nodes published."""

    path: Path
    namespace: str = ""  # of the graph ("" for the root namespace)
    messages: dict[str, int] = field(default_factory=dict)
    unreadable: dict[str, int] = field(default_factory=dict)  # per topic: messages not of its type
    file_complete: bool = True  # False when a file ended early (recorder killed) or is damaged
    damage: str = ""  # why the file could not be read to its end
    log_span_ns: tuple[int, int] = (0, 0)  # first and last log time of any message
    t: Array = field(default_factory=lambda: np.zeros(0))  # s, sim time of each output sample
    outputs: Array = field(default_factory=lambda: np.zeros((0, 4)))  # SMA, TD, SD, MGD (SI); a car's: output_names
    output_names: tuple[str, ...] = OUTPUT_NAMES  # the columns of outputs
    applied_t: Array = field(default_factory=lambda: np.zeros(0))  # s
    dampers: tuple[str, ...] = ()
    coefficients: Array = field(default_factory=lambda: np.zeros((0, 0)))  # N s/m, applied by the plant
    damper_velocities: Array = field(default_factory=lambda: np.zeros((0, 0)))  # m/s
    damper_forces: Array = field(default_factory=lambda: np.zeros((0, 0)))  # N
    command_age: Array = field(default_factory=lambda: np.zeros(0))  # steps
    fail_safe: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))
    lateness: Array = field(default_factory=lambda: np.zeros(0))  # s
    arrivals: dict[str, NDArray[np.int64]] = field(default_factory=dict)  # relative topic -> (stamp, log) ns
    commands_by_source: dict[str, tuple[int, dict[str, float]]] = field(default_factory=dict)  # count, sums
    configurations: dict[str, dict[str, str]] = field(default_factory=dict)  # node -> entries
    diagnostics: dict[str, dict[str, str]] = field(default_factory=dict)  # last status per name
    plant_report: dict[str, str] | None = None  # the plant's last whole-run report
    recording: dict[str, str] | None = None  # the recorder's own check (MCAP metadata "recording")
    law_stretches: list[tuple[float, str]] = field(default_factory=list)  # (from sim time s, law) as it changed
    missing: dict[str, str] = field(default_factory=dict)  # per topic: what the bag lacks, in words

    @property
    def run_finished(self) -> bool | None:
        """The plant's final report says it finished, not failed (None: no final report in the
        bag; the last one there was made while the run went on, or there is none)."""
        finished = final_report_finished(self.plant_report)
        return None if finished is None else finished and not (self.plant_report or {}).get("failed")

    @property
    def complete(self) -> bool:
        # outputs read: a stream whose every batch was unreadable (another layout) is not a complete run
        return self.file_complete and self.run_finished is True and not self.missing and self.t.size > 0

    @property
    def full_car(self) -> bool:
        """The outputs are a full car's (each corner's four, the body's, the seat's)."""
        return self.output_names != OUTPUT_NAMES

    @property
    def sim_duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if self.t.size > 1 else 0.0

    def configuration(self, node: str) -> dict[str, str]:
        """The configuration a graph's node published on ``iwm/config``.

        Parameters
        ----------
        node : str
            The node's name without namespace (e.g. "iwm_controller").

        Returns
        -------
        dict of str to str
            Its resolved parameters and design (SI, named); empty when it published none.
        """
        return self.configurations.get(f"{self.namespace}/{node}", {})


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def step_records(msg: Any, msgtype: str) -> Iterator[tuple[int, list[str], Any, Any, Any]]:
    """Each step a recorded-stream message holds.

    Parameters
    ----------
    msg : message object
        Deserialised by rosbags or rclpy (the field names are the same).
    msgtype : str
        ``BATCH_TYPE`` (one step per point, at the header's stamp + its time_from_start) or
        ``BATCHED_BEFORE`` (an older graph's message of one step).

    Yields
    ------
    (int, list of str, array, array, array)
        Stamp (ns), names, position, velocity, effort (JointState's names).
    """
    if msgtype == BATCH_TYPE:
        start = _stamp_ns(msg.header.stamp)
        for p in msg.points:
            yield start + _stamp_ns(p.time_from_start), msg.joint_names, p.positions, p.velocities, p.effort
    elif msgtype == BATCHED_BEFORE:
        yield _stamp_ns(msg.header.stamp), msg.name, msg.position, msg.velocity, msg.effort
    else:
        raise TypeError(f"{msgtype}: not a recorded stream's type")


@dataclass
class _Gathered:
    """What one pass over a bag collects, per topic, before it becomes arrays."""

    outputs: dict[str, tuple[list[float], list[tuple[float, ...]]]] = field(default_factory=dict)
    applied: dict[str, list[Any]] = field(default_factory=dict)
    arrivals: dict[str, list[tuple[int, int]]] = field(default_factory=dict)  # (stamp, log time) ns
    senders: dict[str, list[str | None]] = field(default_factory=dict)  # state, command: each arrival's frame id
    plant_names: dict[str, str] = field(default_factory=dict)  # outputs topic -> its batches' frame id
    output_names: dict[str, tuple[str, ...]] = field(default_factory=dict)  # outputs topic -> the names read
    commands: dict[tuple[str, str], list[Any]] = field(default_factory=dict)  # (topic, sender) -> (names, efforts)
    plant_reports: dict[str, dict[str, str]] = field(default_factory=dict)
    laws: dict[str, list[tuple[int, str]]] = field(default_factory=dict)  # controller -> (log time ns, law)
    first_log: int | None = None
    last_log: int | None = None


_RELATIVES = (STATE_TOPIC, COMMAND_TOPIC, OUTPUTS_TOPIC)


def read_bag(path: str | Path, namespace: str | None = None, topics: Mapping[str, str] | None = None) -> BagRun:
    """Everything the analysis tools need of the graph under ``namespace`` (or the one graph
    the bag holds), in one pass over the file.

    A stream recorded under another name is found by the recorder's ``topics`` record (the
    name it subscribed for each graph topic), or by ``topics``.

    Parameters
    ----------
    path : str or Path
        The bag folder (or its .mcap file), complete or cut short.
    namespace : str, optional
        The graph to read when the bag holds several (``/fl``); None: the only one.
    topics : mapping of str to str, optional
        Graph topic (``iwm/outputs``, relative to ``namespace``) to the name it has in the bag
        (``/car/outs``), for a bag whose recorder did not say (``ros2 bag record``); these
        take precedence over the bag's own record.

    Returns
    -------
    BagRun
        Outputs, per-step damper records, arrivals, configurations, reports and what is missing.

    Raises
    ------
    ConfigError
        No outputs of the graph to score (the message says why: none, damaged, another type).
    """
    path = Path(path)  # a str too
    run = BagRun(path)
    gathered, types = _gather(run, path, namespace, _renames(topics or {}, namespace))
    run.log_span_ns = (gathered.first_log or 0, gathered.last_log or 0)
    outputs_topic = graph_topic(gathered.outputs, OUTPUTS_TOPIC, namespace, path)
    if outputs_topic is None:
        raise _no_outputs(run, path, namespace)
    run.namespace = outputs_topic[:-len(OUTPUTS_TOPIC) - 1]
    run.plant_report = gathered.plant_reports.get(f"{run.namespace}/iwm_plant")
    sent = Counter((topic, who) for topic, whos in gathered.senders.items() for who in whos)  # (topic, sender) -> n
    _keep_bound_senders(run, gathered, sent, gathered.plant_names.get(outputs_topic) or f"{run.namespace}/iwm_plant")
    stamps, rows = gathered.outputs[outputs_topic]
    run.output_names = gathered.output_names.get(outputs_topic, OUTPUT_NAMES)
    t, v = np.array(stamps), np.array(rows, float).reshape(-1, len(run.output_names))
    order = np.argsort(t, kind="stable")
    run.t, run.outputs = t[order], v[order]
    for relative in _RELATIVES:
        name = graph_name(run.namespace, relative)
        run.arrivals[relative] = np.array(gathered.arrivals.get(name, []), dtype=np.int64).reshape(-1, 2)
    _set_applied(run, gathered.applied.get(graph_name(run.namespace, APPLIED_TOPIC), []))
    run.law_stretches = _law_stretches(gathered.laws.get(f"{run.namespace}/iwm_controller", []),
                                       gathered.arrivals.get(outputs_topic, []))
    run.missing = _missing(run, {topic: np.array(sorted(stamp for stamp, _ in pairs), dtype=np.int64)
                                 for topic, pairs in gathered.arrivals.items()}, sent)
    if run.file_complete:  # a cut file's counts differ from any index: the reader says the cut already
        lies = metadata_problems(path, run.messages, types)
        if lies:
            run.missing["metadata.yaml"] = "; ".join(lies)
    _set_commands(run, gathered.commands)
    return run


def _gather(run: BagRun, path: Path, namespace: str | None, given: dict[str, str]
            ) -> tuple[_Gathered, dict[str, str]]:
    """The one pass over the file: metadata records into ``run``, each message into what the
    pass collects (by the graph's name for its stream: ``given``, else the recorder's record);
    also each topic's type in the file's schemas, as read."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    gathered = _Gathered()
    renames = dict(given)  # name in the bag -> the graph's name (graph.graph_name)
    types: dict[str, str] = {}
    for item in iter_messages(path):
        if isinstance(item, str):
            run.file_complete, run.damage = False, item
            break
        if isinstance(item, Metadata):
            if item.name.startswith("configuration "):
                run.configurations.setdefault(item.name.removeprefix("configuration "), dict(item.metadata))
            elif item.name == "recording":
                run.recording = dict(item.metadata)
            elif item.name == TOPICS_RECORD:
                renames = {**{actual: name for name, actual in item.metadata.items() if actual != name}, **given}
            continue
        topic, msgtype, record = item
        run.messages[topic] = run.messages.get(topic, 0) + 1
        types.setdefault(topic, msgtype)
        _take(run, gathered, typestore, namespace, renames.get(topic, topic), msgtype, record)
    return gathered, types


def _take(run: BagRun, gathered: _Gathered, typestore: Any, namespace: str | None, topic: str, msgtype: str,
          record: Any) -> None:
    """One recorded message into what the pass collects; one that is not what its topic
    carries (another publisher's, or another type under the graph's name) is counted, skipped.
    ``topic`` is the graph's name for the message's stream."""
    gathered.first_log = record.log_time if gathered.first_log is None else gathered.first_log
    gathered.last_log = record.log_time
    is_diag = topic == DIAGNOSTICS_TOPIC
    kind = next((r for r in (*_RELATIVES, APPLIED_TOPIC, CONFIG_TOPIC) if topic_matches(topic, r, namespace)), None)
    if kind is None and not is_diag:
        return
    try:
        if kind in (STATE_TOPIC, COMMAND_TOPIC):
            sender = frame_id_of(record.data)
            gathered.arrivals.setdefault(topic, []).append((stamp_ns(record.data), record.log_time))
            gathered.senders.setdefault(topic, []).append(sender)
        if kind == STATE_TOPIC:
            return
        msg: Any = typestore.deserialize_cdr(record.data, msgtype)
        if is_diag:
            for s in msg.status:
                values = {kv.key: kv.value for kv in s.values}
                run.diagnostics[s.name] = {"level": str(s.level), "message": s.message, **values}
                if s.name.endswith(WHOLE_RUN_REPORT):
                    gathered.plant_reports[s.hardware_id] = run.diagnostics[s.name]
        elif kind == CONFIG_TOPIC:
            for s in msg.status:
                if s.name.endswith(CONFIGURATION_SUFFIX):
                    configuration = {kv.key: kv.value for kv in s.values}
                    run.configurations[s.hardware_id] = configuration
                    if "law.in_force" in configuration:
                        gathered.laws.setdefault(s.hardware_id, []).append((record.log_time,
                                                                            configuration["law.in_force"]))
        elif kind == OUTPUTS_TOPIC:
            _take_outputs(gathered, topic, msg, msgtype, record.log_time)
        elif kind == APPLIED_TOPIC:
            gathered.applied.setdefault(topic, []).extend(_applied_steps(topic, msg, msgtype))
        else:  # commands
            gathered.commands.setdefault((topic, msg.header.frame_id), []).append((tuple(msg.name),
                                                                                   tuple(msg.effort)))
    except (SerdeError, KeyError, ValueError, TypeError, IndexError, AttributeError):
        run.unreadable[topic] = run.unreadable.get(topic, 0) + 1


def _take_outputs(gathered: _Gathered, topic: str, msg: Any, msgtype: str, log_time: int) -> None:
    """An outputs message's points (the quarter car's four outputs by name; a full car's every
    output, in its plant's order)."""
    points = list(step_records(msg, msgtype))
    gathered.plant_names.setdefault(topic, msg.header.frame_id)
    stamps, rows = gathered.outputs.setdefault(topic, ([], []))
    arrivals = gathered.arrivals.setdefault(topic, [])
    wanted = gathered.output_names.setdefault(topic, OUTPUT_NAMES if not points or set(OUTPUT_NAMES) <= set(
        points[0][1]) else tuple(points[0][1]))
    for stamp, names, position, _, _ in points:
        named = dict(zip(names, position))
        rows.append(tuple(float(named[k]) for k in wanted))
        stamps.append(stamp * 1e-9)
        arrivals.append((stamp, log_time))


def _applied_steps(topic: str, msg: Any, msgtype: str) -> list[tuple[float, tuple[str, ...], Any, Any, Any]]:
    """A damper record's steps: the dampers first, then the timing entries, read by name (a bag
    with more entries, or fewer of those it does not need, still reads); the whole message or
    none of it (ValueError): a bad point makes it unreadable."""
    steps = []
    for stamp, names, position, velocity, effort in step_records(msg, msgtype):
        n = timing_entries_start(names)
        if n < 1 or not set(APPLIED_TIMING_ENTRIES) <= set(names[n:]) or len(position) != len(names):
            raise ValueError(f"{topic}: unexpected names {list(names)}")
        steps.append((stamp * 1e-9, tuple(names), np.array(position), np.array(velocity[:n]), np.array(effort[:n])))
    return steps


def _renames(topics: Mapping[str, str], namespace: str | None) -> dict[str, str]:
    """Graph topic -> name in the bag (``--topic``) as name in the bag -> the graph's name."""
    renames = {}
    for topic, actual in topics.items():
        if topic not in ALL_TOPICS:
            raise ConfigError(f"topic {topic!r}: not one of the graph's topics ({', '.join(ALL_TOPICS)})")
        if not actual.startswith("/"):
            raise ConfigError(f"topic {topic}:={actual}: the name in the bag is a full name, starting with /")
        renames[actual] = graph_name(namespace or "", topic)
    return renames


def _no_outputs(run: BagRun, path: Path, namespace: str | None) -> ConfigError:
    where = f" under namespace {namespace!r}" if namespace is not None else ""
    damage = f" (the file ends or is damaged early: {run.damage})" if run.damage else ""
    unreadable = {t: n for t, n in run.unreadable.items() if topic_matches(t, OUTPUTS_TOPIC, namespace)}
    if unreadable:
        damage += "; " + ", ".join(f"{t}: {n} messages that are not {BATCH_TYPE} outputs"
                                   for t, n in sorted(unreadable.items()))
    return ConfigError(f"bag {path}: no {OUTPUTS_TOPIC} messages{where} to score{damage}")


def _set_applied(run: BagRun, rows: list[Any]) -> None:
    """The per-step damper record as arrays, in stamp order."""
    if not rows:
        return
    rows.sort(key=lambda r: r[0])
    names = rows[0][1]
    n = timing_entries_start(names)
    run.dampers, entries = names[:n], names[n:]
    run.applied_t = np.array([r[0] for r in rows])
    position = np.array([r[2] for r in rows])
    run.coefficients = position[:, :n]
    column = {name: n + i for i, name in enumerate(entries)}
    run.command_age, run.lateness = position[:, column["command_age"]], position[:, column["lateness"]]
    run.fail_safe = position[:, column["fail_safe"]] > 0.5
    run.damper_velocities = np.array([r[3] for r in rows])
    run.damper_forces = np.array([r[4] for r in rows])


def _set_commands(run: BagRun, commands: dict[tuple[str, str], list[Any]]) -> None:
    """Per sender on the graph's command topic: how many commands, and each damper's sum."""
    for (topic, source), entries in commands.items():
        if topic == graph_name(run.namespace, COMMAND_TOPIC):
            sums: dict[str, float] = {}
            for names, efforts in entries:
                for name, c in zip(names, efforts):
                    sums[name] = sums.get(name, 0.0) + float(c)
            run.commands_by_source[source] = (len(entries), sums)


def _law_stretches(changes: list[tuple[int, str]], outputs: list[tuple[int, int]]) -> list[tuple[float, str]]:
    """The law in force from each sim time on: each configuration's arrival (log time) placed
    at the sim time of the first output that arrived after it; repeats of the same law merged."""
    if not changes:
        return []
    log = np.array([lg for _, lg in outputs], dtype=np.int64)
    sim = np.array([st for st, _ in outputs], dtype=np.int64) * 1e-9
    order = np.argsort(log, kind="stable")
    log, sim = log[order], sim[order]
    stretches: list[tuple[float, str]] = []
    for at, law in sorted(changes):
        i = int(np.searchsorted(log, at))
        t = float(sim[i]) if i < sim.size else (float(sim[-1]) if sim.size else 0.0)
        t = 0.0 if not stretches else t
        if not stretches or stretches[-1][1] != law:
            stretches.append((t, law))
    return stretches


def _keep_bound_senders(run: BagRun, gathered: _Gathered, sent: Mapping[tuple[str, str | None], int],
                        plant: str) -> None:
    """The state and command arrivals cut to the plant's states and its bound controller's
    commands: another node's (a rogue's states stamped ahead, its answers) are in the bag,
    as all traffic is, but timed they would pass for the loop's. A bag whose stream has no
    message from that sender (an older graph's frame ids) keeps them all."""
    controller = (run.plant_report or {}).get("bound controller") or f"{run.namespace}/iwm_controller"
    for relative, sender in ((STATE_TOPIC, plant), (COMMAND_TOPIC, controller)):
        topic = graph_name(run.namespace, relative)
        if (topic, sender) in sent:
            gathered.arrivals[topic] = [a for a, who in zip(gathered.arrivals[topic], gathered.senders[topic])
                                        if who == sender]


def _tail_missing(run: BagRun, last_step: int, dt_ns: int) -> str | None:
    """The steps missing at the end of a stream whose last recorded step is ``last_step``: a
    run of a set ``duration`` whose final report is not in the bag (a recorder killed after
    the plant's last step) and whose stream ends before the duration's last step."""
    try:
        duration = float(run.configuration("iwm_plant").get("duration", "0"))
    except ValueError:
        return None
    end = int(round(duration * 1e9 / dt_ns)) - 1  # the run's last step: states and outputs 0 .. N - 1
    if duration <= 0 or run.run_finished is not None or last_step >= end:
        return None  # until stopped, or the plant's final report says how the run ended
    return (f"{end - last_step} steps at the end missing (after t = {(last_step + 1) * dt_ns * 1e-9:.3f} s of the "
            f"run's {duration:g} s; the plant's final report is not in the bag)")


def _missing(run: BagRun, stamps: dict[str, NDArray[np.int64]],
             sent: Mapping[tuple[str, str | None], int]) -> dict[str, str]:
    """What the bag lacks, per topic: gaps in the plant's step grid (state, outputs: one per
    step from the first), fewer than the plant's and the controller's last reports say they
    published (counting that node's own messages where the bag tells senders apart), what
    the recorder itself found missing."""
    found: dict[str, list[str]] = {}
    dt_ns = int(round(float(run.configuration("iwm_plant").get("dt", "0.001")) * 1e9)) or 1_000_000
    for relative in (STATE_TOPIC, OUTPUTS_TOPIC):
        topic = graph_name(run.namespace, relative)
        steps = np.unique(stamps.get(topic, np.zeros(0, np.int64)) // dt_ns)
        if steps.size:
            expected = int(steps[-1]) + 1  # from step 0
            if steps.size < expected:
                where = np.flatnonzero(np.diff(np.concatenate(([-1], steps))) > 1)
                first = (int(steps[where[0] - 1]) + 1 if where[0] else 0) * dt_ns * 1e-9
                found.setdefault(topic, []).append(f"{expected - steps.size} of {expected} steps missing "
                                                   f"(the first at t = {first:.3f} s)")
            if (tail := _tail_missing(run, int(steps[-1]), dt_ns)) is not None:
                found.setdefault(topic, []).append(tail)
    reports = [(k.removesuffix(WHOLE_RUN_REPORT).removesuffix(CONTROLLER_REPORT), v)
               for k, v in run.diagnostics.items() if k.startswith(f"{run.namespace}/")
               and (k.endswith(WHOLE_RUN_REPORT) or k.endswith(CONTROLLER_REPORT))]
    for name, report in reports:
        for key, value in report.items():
            topic = key.removeprefix("published ")
            recorded = sent.get((topic, name), run.messages.get(topic, 0))
            if key.startswith("published ") and value.isdigit() and int(value) > recorded:
                found.setdefault(topic, []).append(f"{recorded} of {value} published recorded")
    for key, why in (run.recording or {}).items():
        if key.startswith("missing ") and not found.get(key.removeprefix("missing ")):
            found.setdefault(key.removeprefix("missing "), []).append(f"the recorder: {why}")
    return {topic: "; ".join(why) for topic, why in sorted(found.items())}
