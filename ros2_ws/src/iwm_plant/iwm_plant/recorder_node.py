"""Recorder node: every topic of the graph, as serialized CDR, into one rosbag2 bag.

The bag is a folder in the layout ``ros2 bag`` expects: ``<name>_0.mcap`` and
``metadata.yaml``, written by rosbags' rosbag2 writer on the official ``mcap`` writer
(``iwm_core.bag_writer``). Subscriptions are raw (no deserialisation at 1 kHz); schemas are
the ROS 2 message definitions of rosbags' Jazzy typestore; a topic's channel is made when
its first message arrives, with the QoS profiles its publishers offer (as rosbag2 records
them: a replay of the road preview is latched again). Log time = arrival time on the
recorder's clock, as rosbag2 records it (wall time; the /clock time under ``use_sim_time``);
the header stamps carry sim time. Each
node's configuration (``iwm/config``) is also written as an MCAP metadata record.

The file is flushed every ``flush_period`` seconds of wall time: a process killed mid-run
loses at most that much, the file is readable without its summary and ``recover`` makes
it a complete bag again. Its readers are deep (``RECORD_QOS``) and the publishers keep
100 samples, so a recorder busy for less than that loses nothing.
"""

from __future__ import annotations

import sys
import time
from datetime import UTC, datetime
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rosbags.interfaces import Connection
from rosbags.rosbag2 import WriterError
from rosbags.typesys import Stores, get_typestore

from iwm_core.bag_writer import BagWriter, bag_file
from iwm_msgs_py.bag_qos import to_bag_qos
from iwm_msgs_py.configuration import CONFIGURATION_SUFFIX, ConfigurationPublisher
from iwm_msgs_py.interfaces import (
    ALL_TOPICS,
    TOPIC_COMMAND,
    TOPIC_CONFIG,
    TOPIC_OUTPUTS,
    TOPIC_STATE,
    message_class,
    record_qos_for,
)
from iwm_msgs_py.params import Param, ParameterError, change_checker, declare, help_text
from iwm_msgs_py.spin import run_node

__all__ = ["RecorderNode", "main"]

ANNOUNCE_TIMEOUT = 5.0  # s of wall time
ANNOUNCE_SETTLE = 0.5  # s of wall time between matching the streams and announcing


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
)
SUMMARY = ("Recorder: every topic of the graph (under the recorder's namespace and remappings), as raw CDR, "
           "into one rosbag2 bag (MCAP storage) flushed every flush_period.")


class RecorderNode(Node):
    def __init__(self, **kwargs: object) -> None:
        super().__init__("iwm_recorder", **kwargs)  # type: ignore[arg-type]
        values = declare(self, PARAMETERS)
        self.path = bag_folder(str(values["output"]))
        self.flush_period = float(values["flush_period"])
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = BagWriter(self.path)
        try:
            self.writer.open()
        except WriterError as exc:
            raise ParameterError(f"output = {str(values['output'])!r}: {exc}") from None
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        # log time = arrival on the recorder's clock, as rosbag2 records it: wall time, or
        # the ROS clock (the plant's /clock) under use_sim_time
        sim_time = bool(self.get_parameter("use_sim_time").value)
        self._now = (lambda: self.get_clock().now().nanoseconds) if sim_time else time.time_ns
        self.counts: dict[str, int] = {}  # by the topic names actually subscribed
        self._closed = False
        self._connections: dict[str, Connection] = {}  # made at a topic's first message
        self._recorded: dict[str, Subscription] = {}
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
        self._announce_timer = self.create_timer(0.02, self._announce, clock=Clock(clock_type=ClockType.STEADY_TIME))
        # steady clock: a recorder with use_sim_time still flushes on wall time
        self.write_error: str | None = None  # the first failed write: the recorder stops, status 3
        self._flush_timer = self.create_timer(self.flush_period, self._flush,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(change_checker(lambda: PARAMETERS))
        self.add_post_set_parameters_callback(self._apply_change)
        self.configuration = ConfigurationPublisher(self, lambda: {"bag.folder": str(self.path.resolve())})
        self.get_logger().info(f"recording {len(ALL_TOPICS)} topics to {bag_file(self.path)}")

    def _apply_change(self, params: list[RosParameter]) -> None:
        for param in params:
            if param.name == "flush_period":
                self._flush_timer.cancel()
                self.destroy_timer(self._flush_timer)
                self.flush_period = float(param.value)
                self._flush_timer = self.create_timer(self.flush_period, self._flush,
                                                      clock=Clock(clock_type=ClockType.STEADY_TIME))
                self.get_logger().info(f"flush_period now {self.flush_period:g} s")

    def _subscribe(self, topic: str) -> None:
        write = self._writer_for(self.resolve_topic_name(topic), ALL_TOPICS[topic])
        self._recorded[topic] = self.create_subscription(message_class(ALL_TOPICS[topic]), topic, write,
                                                         record_qos_for(topic), raw=True)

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

    def _failed(self, exc: OSError) -> None:
        if self.write_error is None:
            self.write_error = f"cannot write {self.path}: {exc.strerror or exc}"
            self.get_logger().error(f"{self.write_error}; recording stopped")

    def _flush(self) -> None:
        if self.write_error is None:
            try:
                self.writer.flush()
            except OSError as exc:
                self._failed(exc)

    def _connection(self, topic: str, msgtype: str) -> Connection:
        """The bag connection of ``topic``, made at its first message with the QoS profiles
        its publishers offer (one per publisher, as rosbag2 records them)."""
        offered = [to_bag_qos(info.qos_profile) for info in self.get_publishers_info_by_topic(topic)]
        connection = self.writer.add_connection(topic, msgtype, typestore=self.typestore,
                                                offered_qos_profiles=offered)
        self._connections[topic] = connection
        return connection

    def _writer_for(self, topic: str, msgtype: str):  # type: ignore[no-untyped-def]
        configuration = topic == self.resolve_topic_name(TOPIC_CONFIG)

        def write(data: bytes) -> None:
            if self.write_error is not None:
                return
            now = self._now()
            try:
                connection = self._connections.get(topic) or self._connection(topic, msgtype)
                self.writer.write(connection, now, data)
                if configuration:
                    self._write_configuration(data)
            except OSError as exc:
                self._failed(exc)
                return
            self.counts[topic] += 1
        return write

    def _write_configuration(self, data: bytes) -> None:
        """A node's configuration as an MCAP metadata record named after the node."""
        msg = deserialize_message(data, DiagnosticArray)
        for status in msg.status:
            if status.name.endswith(CONFIGURATION_SUFFIX):
                self.writer.add_metadata(f"configuration {status.hardware_id}",
                                         {kv.key: kv.value for kv in status.values})

    def close(self) -> None:
        """Finish the bag (MCAP summary and footer, metadata.yaml); idempotent; a failing
        disk is reported, not raised."""
        if not self._closed:
            self._closed = True
            try:
                if self.write_error is None:
                    self.writer.close()
                else:
                    self.writer.abort()
            except OSError as exc:
                self._failed(exc)


def _close(node: Node) -> int:
    assert isinstance(node, RecorderNode)
    node.close()
    if node.write_error is not None:
        print(f"recorder: error: {node.write_error}", file=sys.stderr, flush=True)
        return 3
    return 0


def main(args: list[str] | None = None) -> None:
    run_node(RecorderNode, "recorder", args, on_exit=_close, config_errors=(OSError, ParameterError),
             done=lambda node: node.write_error is not None,  # type: ignore[attr-defined]
             help_text=help_text("recorder", SUMMARY, PARAMETERS))
