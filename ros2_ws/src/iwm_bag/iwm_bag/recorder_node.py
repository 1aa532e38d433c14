"""Recorder node: every topic of the graph, as serialized CDR, into one rosbag2 bag, and a
word when anything is missing.

The bag is a folder in the layout ``ros2 bag`` expects: ``<name>_0.mcap`` and
``metadata.yaml``, written by rosbags' rosbag2 writer on the official ``mcap`` writer
(``iwm_bag.write``). Subscriptions are raw (no deserialisation at 1 kHz); schemas are
the ROS 2 message definitions of rosbags' Jazzy typestore; a topic's channel is made when
its first message arrives, with the QoS profiles its publishers offer (as rosbag2 records
them: a replay of the road preview is latched again). Log time = arrival time on the
recorder's clock, as rosbag2 records it: wall time, when the message reached the recorder's
reader (DDS's reception time, whenever the main thread took it); under ``use_sim_time`` the
ROS clock at that reception: the last /clock received by then. The header stamps carry sim
time.

The recorded topics are not on the executor: their messages wait in the readers' histories
(``RECORD_DEPTH``) and a timer takes them all every ``TAKE_PERIOD``, each reader in turn
(whatever executor spins the node: its own process's, or a test's). Measured (``benchmarks/take_speed.py``):
a message so taken costs the main thread a fifth of one delivered by the EventsExecutor, a
wake-up and a callback each; only timers, parameter services and the live view's clients
are on the executor. Each node's configuration (``iwm/config``) is also written
as an MCAP metadata record. Of the global topics (``/diagnostics``, ``/parameter_events``)
only what the nodes of the recorder's own namespace publish is kept: two graphs side by
side do not mix in each other's bag.

Nothing is lost without a word:
- the recorder runs at SCHED_FIFO ``rt_priority`` (below the control loop's; its main thread
  one above its DDS threads), so ordinary load on the machine cannot starve it; the file is
  written by a thread of its own, so a stalled disk cannot stop it taking messages;
- the plant's publishers keep ``STREAM_DEPTH`` samples, the readers ``RECORD_DEPTH``; a sample
  that fell out of a publisher's history before it arrived shows as a gap in the plant's
  step grid (state: one per step; outputs, applied: batches of consecutive steps), counted
  as it happens; the outputs are
  subscribed only once the state and command streams are matched (the plant starts when
  they have a subscriber), so a run is recorded from its first message. (DDS's own
  message-lost event is not used: with the EventsExecutor it deadlocks the reader under real
  loss in this rmw_fastrtps, ros2/rmw_fastrtps#890, seen here as a recorder that never ends);
- when stopped (Ctrl-C, SIGTERM) it takes what is still in flight (until the graph has been
  quiet for ``DRAIN_QUIET`` s, at most ``DRAIN_MAX`` s) before it closes the bag;
- at the end it compares what it received with what the plant and the controller say they
  published (their last reports, recorded), writes the result into the bag (MCAP metadata
  record ``recording``) and exits with status 4 when anything is missing, naming it.

The file is flushed every ``flush_period`` seconds of wall time: a process killed mid-run
loses at most that much, the file is readable without its summary and ``recover`` makes
it a complete bag again.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterEvent
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import Executor
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import WriterError

from iwm_bag.write import BagWriter, bag_file
from iwm_core.errors import ConfigError
from iwm_msgs_py.graph import (
    ALL_TOPICS,
    CONFIGURATION_SUFFIX,
    RECORDING_REPORT,
    TOPIC_APPLIED,
    TOPIC_CLOCK,
    TOPIC_COMMAND,
    TOPIC_CONFIG,
    TOPIC_DIAGNOSTICS,
    TOPIC_OUTPUTS,
    TOPIC_PARAMETER_EVENTS,
    TOPIC_STATE,
    TOPICS_RECORD,
    graph_name,
)
from iwm_msgs_py.interfaces import DIAGNOSTICS_QOS, message_class, record_qos_for
from iwm_msgs_py.wire import encode_diagnostic_array
from iwm_runtime.configuration import ConfigurationPublisher
from iwm_runtime.node_names import in_namespace
from iwm_runtime.params import (
    Param,
    ParameterError,
    accept_integers,
    change_checker,
    declare,
    help_text,
    parameter_types,
)
from iwm_runtime.process import apply_process_settings, collect_young
from iwm_runtime.rclpy_private import TakenSubscription, overrides
from iwm_runtime.spin import StopRequest, run_node, spin_events
from iwm_runtime.throttled import ThrottledByKey

from .completeness import RecordingCheck
from .live_view import LiveView
from .log_clock import LogClock
from .sink import BagSink

__all__ = ["PARAMETERS", "RecorderNode", "main"]

ANNOUNCE_TIMEOUT = 5.0  # s of wall time
ANNOUNCE_SETTLE = 0.5  # s of wall time between matching the streams and announcing
DRAIN_QUIET = 0.3  # s of wall time without a message: nothing more is in flight ...
# ... unless a final report says more was published: a sample dropped on the way (a full
# shared-memory queue in a burst) is sent again after the writer's next heartbeat, 0.25 s apart
DRAIN_MAX = 5.0  # s of wall time at most for the drain
STOP_GRACE = 30.0  # s from a stop signal to a forced exit (spin.StopWatchdog): the drain, then the bag closed
TAKE_PERIOD = 0.01  # s of wall time at most between two takes of every recorded topic
GRID_TOPICS = (TOPIC_STATE, TOPIC_OUTPUTS, TOPIC_APPLIED)  # every plant step, in order
BATCHED_TOPICS = (TOPIC_OUTPUTS, TOPIC_APPLIED)  # a message holds consecutive steps, one point each


def default_output() -> str:
    return str(Path("bags") / f"iwm_{datetime.now(UTC).strftime('%Y%m%dT%H%M%SZ')}")


def bag_folder(output: str) -> Path:
    """The bag folder to create for ``output``; ParameterError when it cannot be made."""
    folder = Path(output or default_output())
    if folder.suffix == ".mcap":
        raise ParameterError(f"output = {output!r}: a bag is a folder (rosbag2 layout: metadata.yaml and "
                             f"{folder.stem}_0.mcap in it); give a folder name, e.g. {folder.with_suffix('')}")
    if folder.exists():
        raise ParameterError(f"output = {output!r}: {folder} exists already; a recorder never overwrites a bag")
    return folder


PARAMETERS = (
    Param("output", "", "the bag folder to create (rosbag2 layout: <name>_0.mcap and metadata.yaml; its "
                        "parent is made); empty: bags/iwm_<UTC time>"),
    Param("flush_period", 0.5, "seconds of wall time between flushes to disk: what a killed recorder loses (s)",
          range=(0.01, 60.0), dynamic=True),
    Param("rt_priority", 40, "SCHED_FIFO priority of the process when the system allows, below the control "
                             "loop's 50 (0: normal scheduling)", range=(0, 99)),
    Param("cpu", -1, "CPU to pin the process to (-1: any)", range=(-1, 1023)),
    Param("foxglove", 0, "serve a live view of the run to Foxglove on ws://localhost:PORT (0: none); the layout "
                         "to import is share/iwm_bag/config/foxglove_layout.json", range=(0, 65535)),
    Param("foxglove_rate", 100.0, "the live view's samples per second of sim time, per stream (Hz)",
          range=(1.0, 1000.0)),
)
SUMMARY = ("Recorder: every topic of the graph (under the recorder's namespace and remappings), as raw CDR, "
           "into one rosbag2 bag (MCAP storage) flushed every flush_period; reports and refuses to be silent "
           "about any message lost (exit status 4).")


def _live_view(logger: RcutilsLogger, port: int, rate: float, namespace: str) -> LiveView | None:
    """The Foxglove live view on ``port`` (0: none); a port taken is said, and recording goes on."""
    if not port:
        return None
    try:
        live = LiveView(port, rate=rate, name=f"iwm graph {namespace}")
    except ConfigError as exc:
        logger.error(f"{exc}; recording goes on")
        return None
    logger.info(f"live view for Foxglove on ws://localhost:{live.port} ({rate:g} Hz per stream)")
    return live


def _ours(relative: str, data: bytes, namespace: str, check: RecordingCheck) -> bool:
    """Of the global topics, only ``namespace``'s nodes' messages are kept; the reports of its
    nodes are remembered for the final check."""
    if relative == TOPIC_DIAGNOSTICS:
        msg = deserialize_message(data, DiagnosticArray)
        ours = [s for s in msg.status if in_namespace(s.hardware_id, namespace)]
        for s in ours:
            check.note_report(s.name, {kv.key: kv.value for kv in s.values})
        return bool(ours) or not msg.status
    if relative == TOPIC_PARAMETER_EVENTS:
        return in_namespace(deserialize_message(data, ParameterEvent).node, namespace)
    return True


class RecorderNode(Node):
    """The recorder: every topic of its graph, raw CDR, into one rosbag2 MCAP bag; checks the
    step grid as messages come and, at the end, the plant's and controller's published counts;
    exits 4 when anything is missing."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("iwm_recorder", **kwargs)  # type: ignore[arg-type]
        given = overrides(self).get("output")  # before declare: what the user passed, if anything
        values = declare(self, PARAMETERS)
        accept_integers(self, lambda: PARAMETERS)
        self.rt_priority, self.cpu = int(values["rt_priority"]), int(values["cpu"])
        self.flush_period = float(values["flush_period"])
        self.path, writer = self._open_bag(str(values["output"]), given)
        self.sink = BagSink(self.path, writer, lambda t: [i.qos_profile for i in self.get_publishers_info_by_topic(t)],
                            self._write_failed)
        # log time = arrival on the recorder's clock, as rosbag2 records it: wall time, or
        # the ROS clock (the plant's /clock) under use_sim_time
        self.log_clock = LogClock(bool(self.get_parameter("use_sim_time").value))
        self.namespace = self.get_namespace()
        self.counts: dict[str, int] = {}  # received and written, by the topic names actually subscribed
        # each stream's first gap said at once (a process killed with -9 says nothing more), then
        # at most a line a second each: a flood of lines would slow it more
        self.check = RecordingCheck(self.counts, ThrottledByKey(self.get_logger(), level="error"))
        self._written: dict[str, int] = {}  # batches known to be in the file, reported once the run is over
        self._batched = tuple(self.resolve_topic_name(t) for t in BATCHED_TOPICS)
        self.foreign: dict[str, int] = {}  # of global topics: another namespace's, not recorded
        self.callback_seconds = 0.0  # time spent taking and writing messages (what the recorder costs)
        self.last_arrival = time.monotonic()
        self._closed = False
        self._recorded: dict[str, TakenSubscription] = {}
        self._takes: list[tuple[TakenSubscription, Callable[[bytes, int], None]]] = []  # each reader, its writer
        for topic in ALL_TOPICS:
            self.counts[self.resolve_topic_name(topic)] = 0
            if topic != TOPIC_OUTPUTS:
                self._subscribe(topic)
        # The plant starts when its outputs have a subscriber (wait_subscribers): subscribe to
        # them only once the state and command streams are matched too, so that a run the plant
        # starts is recorded from its first message (or after ANNOUNCE_TIMEOUT, for a graph
        # without a controller).
        self._announce_deadline = time.monotonic() + ANNOUNCE_TIMEOUT
        self._matched_at = 0.0
        steady = Clock(clock_type=ClockType.STEADY_TIME)  # a recorder with use_sim_time still works on wall time
        self._announce_timer = self.create_timer(0.02, self._announce, clock=steady)
        # flushed by the timer when the graph is idle, and by the take that finds the period over
        # when it is busy
        self._flush_timer = self.create_timer(self.flush_period, self._flush, clock=steady)
        self.create_timer(TAKE_PERIOD, self.take_all, clock=steady)
        self._next_flush = time.monotonic() + self.flush_period
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, DIAGNOSTICS_QOS)
        self.create_timer(1.0, self._report, clock=steady)
        self.add_on_set_parameters_callback(change_checker(lambda: PARAMETERS))
        self.add_post_set_parameters_callback(self._apply_change)
        self.configuration = ConfigurationPublisher(self, lambda: {"bag.folder": str(self.path.resolve())})
        self.live = _live_view(self.get_logger(), int(values["foxglove"]), float(values["foxglove_rate"]),
                               self.namespace)
        self.get_logger().info(f"recording {len(ALL_TOPICS)} topics to {bag_file(self.path)}")

    def _open_bag(self, output: str, given: RosParameter | None) -> tuple[Path, BagWriter]:
        """The bag folder made and its writer open, the streams' names first in the file;
        ParameterError naming ``output`` when it cannot be."""
        if given is not None and not str(given.value).strip():  # output:='' would record into ./bags of any cwd
            raise ParameterError(f"output = {given.value!r}: empty; name the bag folder, or leave output out for "
                                 "bags/iwm_<UTC time> in the current directory")
        path = bag_folder(output)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:  # a parent that cannot be made: the parameter named, not an errno
            raise ParameterError(f"output = {output!r}: cannot make the folder {path.parent} "
                                 f"({exc.strerror or exc})") from None
        writer = BagWriter(path)
        try:
            writer.open()
        except WriterError as exc:
            raise ParameterError(f"output = {output!r}: {exc}") from None
        # first in the file: which name each stream has here (remapped or not), for the readers
        writer.add_metadata(TOPICS_RECORD, {graph_name(self.get_namespace(), topic): self.resolve_topic_name(topic)
                                            for topic in ALL_TOPICS})
        return path, writer

    def _apply_change(self, params: list[RosParameter]) -> None:
        for param in params:
            if param.name == "flush_period":
                self._flush_timer.cancel()
                self.destroy_timer(self._flush_timer)
                self.flush_period = float(param.value)
                self._flush_timer = self.create_timer(self.flush_period, self._flush,
                                                      clock=Clock(clock_type=ClockType.STEADY_TIME))
                self.get_logger().info(f"flush_period now {self.flush_period:g} s")
        self.configuration.publish()

    def _subscribe(self, topic: str) -> None:
        name = self.resolve_topic_name(topic)
        self.check.watch(name)
        reader = TakenSubscription(self, message_class(ALL_TOPICS[topic]), topic, record_qos_for(topic))
        self._recorded[topic] = reader
        taken = (reader, self._writer_for(topic, name, ALL_TOPICS[topic]))
        # /clock first in each round: a log time under use_sim_time needs the clocks received before it
        self._takes.insert(0, taken) if topic == TOPIC_CLOCK else self._takes.append(taken)

    def take_all(self) -> int:
        """Everything waiting in the recorded topics' readers, written (reader by reader, in
        arrival order within each); the file flushed when its period is over. Returns how
        many messages were taken."""
        start = time.monotonic()
        taken = 0
        for reader, write in self._takes:
            while (message := reader.take()) is not None:
                write(*message)
                taken += 1
        now = time.monotonic()
        if taken:
            self.last_arrival = now
            self.callback_seconds += now - start
        if now > self._next_flush:
            self._flush()
        # once the plant's final report is in: everything taken written to the file and said
        # ("written TOPIC N"), so the plant knows its last step is recorded before it exits
        if self.check.final_seen and self._batches_taken() != self._written and self.sink.written_through():
            self._written = self._batches_taken()
            self._report()
        return taken

    def _write_failed(self, line: str) -> None:
        """Said once, and on /diagnostics at once: the plant names why it has no recorder."""
        self.get_logger().error(f"{line}; recording stopped")
        self._report()

    def _batches_taken(self) -> dict[str, int]:
        return {t: self.counts.get(t, 0) for t in self._batched}

    def destroy_node(self) -> None:
        """The readers first (no executor knows them), then the node."""
        for reader, _ in self._takes:
            reader.destroy()
        self._takes.clear()
        super().destroy_node()

    def _announce(self) -> None:
        now = time.monotonic()
        matched = all(self._recorded[t].get_publisher_count() > 0 for t in (TOPIC_STATE, TOPIC_COMMAND))
        if matched and not self._matched_at:
            self._matched_at = now
        late = now > self._announce_deadline
        # DDS discovery is asymmetric: our readers see the writers before the writers have
        # matched our readers, and a volatile writer sends nothing to a reader it has not
        # matched. Measured: up to 140 commands lost at a lockstep start without the wait.
        if (matched and now - self._matched_at > ANNOUNCE_SETTLE) or late:
            self._announce_timer.cancel()
            self._subscribe(TOPIC_OUTPUTS)
            if not matched:
                self.get_logger().info(f"no controller matched within {ANNOUNCE_TIMEOUT:g} s: recording what comes")

    @property
    def write_error(self) -> str | None:
        """The first failed write (the recorder stops, status 3), or None."""
        return self.sink.error

    def _flush(self) -> None:
        self._next_flush = time.monotonic() + self.flush_period
        self.sink.flush()
        collect_young()

    def _writer_for(self, relative: str, topic: str, msgtype: str) -> Callable[[bytes, int], None]:
        configuration, clock = relative == TOPIC_CONFIG, relative == TOPIC_CLOCK
        filtered = relative in (TOPIC_DIAGNOSTICS, TOPIC_PARAMETER_EVENTS)
        grid, batched = relative in GRID_TOPICS, relative in BATCHED_TOPICS

        def write(data: bytes, received_ns: int) -> None:
            if self.write_error is not None:
                return
            if clock and self.log_clock.sim_time:
                self.log_clock.saw_clock(data, received_ns)
            if filtered and not _ours(relative, data, self.namespace, self.check):
                self.foreign[topic] = self.foreign.get(topic, 0) + 1
                return
            if grid:
                self.check.check_grid(topic, data, batched)
            if not self.sink.write(topic, msgtype, self.log_clock.log_time(received_ns), data):
                return
            if configuration:
                self._write_configuration(data)
            self.counts[topic] += 1
            if self.live is not None:
                self.live.offer(relative, data, full_name=topic)
        return write

    def _write_configuration(self, data: bytes) -> None:
        """A node's configuration as an MCAP metadata record named after the node; the
        plant's step for the grid check."""
        msg = deserialize_message(data, DiagnosticArray)
        for status in msg.status:
            if status.name.endswith(CONFIGURATION_SUFFIX):
                values = {kv.key: kv.value for kv in status.values}
                self.sink.add_metadata(f"configuration {status.hardware_id}", values)
                if status.hardware_id == f"{self.namespace.rstrip('/')}/iwm_plant" and "dt" in values:
                    try:
                        self.check.dt_ns = max(int(round(float(values["dt"]) * 1e9)), 1)
                    except ValueError:
                        pass

    # -- what is missing ---------------------------------------------------------------
    def _report(self) -> None:
        name = self.get_fully_qualified_name()
        missing = self.check.missing(final=False)
        disk = self.sink.writer.mcap_storage.file if self.write_error is None and not self._closed else None
        values = [*((f"received {t}", str(n)) for t, n in self.counts.items()),
                  *((f"steps missing {t}", str(n)) for t, n in self.check.lost.items() if n),
                  *((f"written {t}", str(n)) for t, n in self._written.items()),
                  ("callbacks (s)", f"{self.callback_seconds:.3f}"), ("flushes (s)", f"{self.sink.flush_seconds:.3f}"),
                  ("disk writes (s)", f"{disk.disk_seconds:.3f}" if disk else ""),
                  ("longest disk write (s)", f"{disk.longest_write:.3f}" if disk else ""),
                  ("waiting for the disk (bytes)", str(disk.pending_bytes) if disk else "")]
        level, message = (2, self.write_error) if self.write_error else \
            (2, "missing: " + "; ".join(f"{t} {w}" for t, w in missing.items())) if missing else (0, "ok")
        if self.context.ok():
            self.diagnostics_pub.publish(encode_diagnostic_array(self.get_clock().now().nanoseconds,
                                                                 [(level, f"{name}{RECORDING_REPORT}", message, name,
                                                                   values)]))

    def drain(self, executor: Executor) -> None:
        """Take what is still in flight: until the graph has been quiet for DRAIN_QUIET s and
        nothing the final reports count is missing, at most DRAIN_MAX s (a second signal ends
        it at once: KeyboardInterrupt).

        Parameters
        ----------
        executor : Executor
            The executor the recorder is in.
        """
        end = time.monotonic() + DRAIN_MAX
        while self.context.ok() and time.monotonic() < end and (
                time.monotonic() - self.last_arrival < DRAIN_QUIET or self.check.missing()):
            executor.spin_once(timeout_sec=0.02)
            self.take_all()

    def close(self) -> None:
        """Finish the bag (the check of what is missing as metadata record ``recording``,
        MCAP summary and footer, metadata.yaml); idempotent; a failing disk is reported,
        not raised."""
        if not self._closed:
            self._closed = True
            self.sink.close(self.check.record() if self.write_error is None else {})
            if self.write_error is None:  # the bag whole: every message taken is in it
                self._written = self._batches_taken()
                self._report()
            if self.live is not None:  # after the bag is whole: its close drains the clients' queues
                self.live.close()
                if self.live.refused:
                    self.get_logger().warning(f"live view: {self.live.refused} messages would not decode, not served")


def _run(executor: Executor, node: Node, stop: StopRequest) -> None:
    assert isinstance(node, RecorderNode)
    # The main thread one above its DDS threads: Fast DDS's receive thread spends per sample
    # time that grows with what the main thread has left in the readers' histories (perf, a
    # quiet run: ReaderHistory::remove_fragmented_changes_until and History::get_change_nts,
    # 25 % of a core), and at one FIFO priority a busy receive thread kept the main thread off
    # its core. Measured (21 s quiet runs, alternating, 2026-12-16): lossy in 4 of 9 runs with
    # it, in 3 of 3 without; this VM's noise is as large, so it is kept for the reason.
    for note in apply_process_settings(node.rt_priority, node.cpu, node.live.threads if node.live else (),
                                       main_above=True):
        node.get_logger().info(f"process: {note}")
    spin_events(executor, node, stop, done=lambda n: n.write_error is not None)  # type: ignore[attr-defined]
    if node.write_error is None:
        node.drain(executor)


def _close(node: Node, _stop: StopRequest) -> int:
    assert isinstance(node, RecorderNode)
    node.close()
    if node.write_error is not None:
        print(f"recorder: error: {node.write_error}", file=sys.stderr, flush=True)
        node.diagnostics_pub.wait_for_all_acked(Duration(seconds=1.0))  # the report of why reaches the plant
        return 3
    missing = node.check.missing()
    received = sum(node.counts.values())
    if missing:
        for topic, why in missing.items():
            print(f"recorder: error: {topic}: {why}; the bag {node.path} is incomplete", file=sys.stderr, flush=True)
        print(f"recorder: {received} messages in {node.path}, INCOMPLETE", file=sys.stderr, flush=True)
        return 4
    unfinished = "" if node.check.plant_finished() is True else " (no finished plant run in it)"
    print(f"recorder: {received} messages in {node.path}, complete{unfinished}", file=sys.stderr, flush=True)
    return 0


def parameter_types_of_node() -> dict[str, type]:
    """The recorder's parameters, by name: their types (for ``--params-file`` checks)."""
    return parameter_types(PARAMETERS)


def main(args: list[str] | None = None) -> None:
    """The recorder's process: ``ros2 run iwm_bag recorder``.

    Parameters
    ----------
    args : list of str, optional
        The arguments (default: ``sys.argv``), ``--ros-args`` and what follows included.
    """
    run_node(RecorderNode, "recorder", args, loop=_run, on_exit=_close, config_errors=(OSError, ParameterError),
             stop_grace=STOP_GRACE,
             help_text=lambda: help_text("recorder", SUMMARY, PARAMETERS),
             parameter_types=parameter_types_of_node, node_name="iwm_recorder")
