"""The plant's inputs: their subscriptions (``PlantInputs``) and bytes to values: a damper command
and a road chunk, each taken by offsets when it has the bound peer's layout, refused by its
sender's name before any deserialising when it comes from anyone else, and checked field by
field otherwise."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from sensor_msgs.msg import JointState

from iwm_core.control.law_ids import FORCE, SEMI_ACTIVE
from iwm_core.loop.policy import CommandRefusedError, StepPolicy
from iwm_core.loop.road_buffer import RoadChunkError
from iwm_core.loop.timing import StepTiming
from iwm_msgs_py.cdr import frame_id_of
from iwm_msgs_py.graph import (
    NEXT_STEP_SUFFIX,
    RECORDING_REPORT,
    TOPIC_COMMAND,
    TOPIC_CONFIG,
    TOPIC_DIAGNOSTICS,
    TOPIC_ROAD,
)
from iwm_msgs_py.interfaces import (
    CONTROL_QOS,
    DIAGNOSTICS_QOS,
    POLLED_CONTROL_QOS,
    ROAD_QOS,
    command_from_msg,
    command_wire,
    road_from_msg,
    road_wire,
)
from iwm_msgs_py.wire import DecodedPath, JointStateWire, PathWire
from iwm_runtime.configuration import configurations_of
from iwm_runtime.node_names import in_namespace, qualified_name
from iwm_runtime.rclpy_private import TakenSubscription
from iwm_runtime.throttled import ThrottledWarning

from .peers import Peer
from .plant_report import PlantCounts

if TYPE_CHECKING:
    from .plant_params import PlantNodeConfig

__all__ = ["ForeignCommandError", "PlantInputs", "decode_command", "decode_road", "decode_wheel_road"]


class ForeignCommandError(CommandRefusedError):
    """A command from another sender than the bound controller (``source``: its name)."""

    def __init__(self, message: str, source: str) -> None:
        super().__init__(message)
        self.source = source


_KINDS = {SEMI_ACTIVE: "semi-active command (effort: N s/m)",
          FORCE: "force command (position: N s/m, effort: N)"}


def decode_command(data: bytes, wire: JointStateWire, controller: str, dampers: tuple[str, ...],
                   actuation: str = SEMI_ACTIVE, sequence: JointStateWire | None = None
                   ) -> tuple[int, np.ndarray, np.ndarray | None]:
    """A command from ``controller`` to dampers of ``actuation``.

    Parameters
    ----------
    data : bytes
        The serialised JointState.
    wire, sequence : JointStateWire
        The controller's layouts: its plain command, and (semi-active) its command with the
        next step's coefficients (``interfaces.command_wire(..., sequence=True)``).
    controller : str
        The bound controller's name; another sender's command raises ``ForeignCommandError``.
    dampers : tuple of str
        The plant's dampers.
    actuation : str, default semi-active
        The plant's slots.

    Returns
    -------
    stamp_ns : int
        The stamp of the state it answers.
    values : ndarray
        The coefficients (N s/m), then for force actuation the forces (N).
    following : ndarray or None
        The next step's coefficients (N s/m) of a sequence command, else None.

    Raises
    ------
    CommandRefusedError
        A command of the other kind, or malformed.
    """
    decoded = wire.decode(data)
    if decoded is not None:
        if actuation == SEMI_ACTIVE:
            return decoded.stamp_ns, decoded.arrays["effort"], None
        return decoded.stamp_ns, np.concatenate([decoded.arrays["position"], decoded.arrays["effort"]]), None
    decoded = sequence.decode(data) if sequence is not None else None
    if decoded is not None:
        both = decoded.arrays["effort"]
        return decoded.stamp_ns, both[:len(dampers)], both[len(dampers):]
    source = frame_id_of(data)
    if source != controller:  # refused by its sender, before any deserialising
        raise ForeignCommandError(f"from {source or 'an unnamed sender'!r}, not the controller {controller}",
                                  source or "")
    return _decode_command_slowly(data, dampers, actuation)


def _decode_command_slowly(data: bytes, dampers: tuple[str, ...], actuation: str
                           ) -> tuple[int, np.ndarray, np.ndarray | None]:
    """The bound controller's command of another layout: the full message, checked field by field."""
    try:
        command = command_from_msg(JointStateWire.to_message(data))
    except (ValueError, RuntimeError) as exc:
        raise CommandRefusedError(str(exc)) from None
    following = None
    if command.actuation == SEMI_ACTIVE and command.dampers == (*dampers, *(f"{d}{NEXT_STEP_SUFFIX}" for d in dampers)):
        n = len(dampers)
        command, following = replace(command, dampers=dampers, coefficients=command.coefficients[:n]), \
            np.array(command.coefficients[n:])
    if command.dampers != dampers:
        raise CommandRefusedError(f"dampers {command.dampers}, expected {dampers}")
    if command.actuation != actuation:
        raise CommandRefusedError(f"a {_KINDS[command.actuation]} to {actuation} dampers: the plant's actuation "
                                  f"is {actuation}, it takes a {_KINDS[actuation]}")
    if command.forces is None:
        return command.stamp_ns, np.array(command.coefficients), following
    return command.stamp_ns, np.array(command.coefficients + command.forces), None


def decode_road(data: bytes, wire: PathWire, road_node: str, dt_ns: int) -> DecodedPath:
    """Times (ns), distances (m) and heights (m) of a road chunk from ``road_node``; raises
    ``RoadChunkError``.

    Parameters
    ----------
    data : bytes
        The chunk's CDR.
    wire : PathWire
        The road's layout (``road_wire``).
    road_node : str
        The road node the plant takes its road from (another sender is refused).
    dt_ns : int
        The plant's step (ns).

    Returns
    -------
    DecodedPath
        The samples.
    """
    decoded = wire.decode(data)
    if decoded is not None:
        return decoded
    source = frame_id_of(data)  # another sender, or another layout: the full message
    if source != road_node:
        raise RoadChunkError(f"from {source or 'an unnamed sender'!r}, not the road node {road_node}")
    try:
        chunk = road_from_msg(deserialize_message(data, PathMsg), dt_ns)
    except (ValueError, RuntimeError) as exc:
        raise RoadChunkError(str(exc)) from None
    return DecodedPath(np.array(chunk.times_ns, np.int64), np.array(chunk.distances, float),
                       np.array(chunk.heights, float))


def decode_wheel_road(data: bytes, wires: list[PathWire], road_node: str, dt_ns: int) -> tuple[int, DecodedPath]:
    """Which wheel's road a chunk is (its poses' frame: ``road``, or ``road/<wheel>`` of a full
    car, the wires in wheel order) and its samples; raises ``RoadChunkError``.

    Parameters
    ----------
    data : bytes
        The chunk's CDR.
    wires : list of PathWire
        One layout per wheel, in wheel order (one for the quarter car).
    road_node : str
        The road node the plant takes its road from.
    dt_ns : int
        The plant's step (ns).

    Returns
    -------
    (int, DecodedPath)
        The wheel's index and the samples.
    """
    for wheel, wire in enumerate(wires):
        decoded = wire.decode(data)
        if decoded is not None:
            return wheel, decoded
    if len(wires) == 1:
        return 0, decode_road(data, wires[0], road_node, dt_ns)
    source = frame_id_of(data)
    if source != road_node:
        raise RoadChunkError(f"from {source or 'an unnamed sender'!r}, not the road node {road_node}")
    try:
        msg = deserialize_message(data, PathMsg)
        chunk = road_from_msg(msg, dt_ns)
    except (ValueError, RuntimeError) as exc:
        raise RoadChunkError(str(exc)) from None
    frames = {p.header.frame_id for p in msg.poses}
    known = [w.frame_id for w in wires]
    if len(frames) != 1 or next(iter(frames)) not in known:
        raise RoadChunkError(f"poses in frame(s) {sorted(frames)}: a chunk is one wheel's, in one of {known}")
    return known.index(next(iter(frames))), DecodedPath(np.array(chunk.times_ns, np.int64),
                                                        np.array(chunk.distances, float),
                                                        np.array(chunk.heights, float))


class PlantInputs:
    """The plant's two inputs, each from one named peer (refused by sender before decoding):
    the damper commands into the step policy, the road chunks into its road buffer. Real time
    takes the commands at each deadline (``take_commands``), so the loop wakes once a step, at
    the deadline, not also when the answer arrives; lockstep steps on the answer, so its
    commands are the executor's callbacks. The peers' latched configurations (``iwm/config``)
    are taken too, for the start's checks, and the recorders' reports of what is written to their
    bag (``written``), for the end's.

    Parameters
    ----------
    node : Node
        The plant node (the subscriptions are its).
    cfg : PlantNodeConfig
        Its ``mode``, ``controller_node``, ``road_node`` and ``actuation``.
    dampers, wheels : tuple of str
        The model's dampers, and a full car's wheels (empty: one road).
    dt_ns : int
        The plant's step (ns).
    state_topic : str
        The topic the controller answers (its peer must listen there).
    policy : StepPolicy
        Takes the commands and the road.
    counts : PlantCounts
        Counts what is refused, by sender.
    timing : StepTiming
        Counts the refused commands.
    newest : callable
        The step of the newest state sent (-1 before state 0).
    answered : callable
        Called with the step an accepted command answers and its reception time (wall clock, ns).
    """

    def __init__(self, node: Node, cfg: PlantNodeConfig, dampers: tuple[str, ...], wheels: tuple[str, ...],
                 dt_ns: int, state_topic: str, policy: StepPolicy, counts: PlantCounts, timing: StepTiming,
                 newest: Callable[[], int], answered: Callable[[int, int], None]) -> None:
        self.command_sub: TakenSubscription | Subscription
        if cfg.mode == "realtime":
            self.command_sub = TakenSubscription(node, JointState, TOPIC_COMMAND, POLLED_CONTROL_QOS)
        else:
            self.command_sub = node.create_subscription(JointState, TOPIC_COMMAND,
                                                        self._on_command_now, CONTROL_QOS, raw=True)
        self.road_sub = node.create_subscription(PathMsg, TOPIC_ROAD, self.on_road, ROAD_QOS, raw=True)
        self.peer_configs: dict[str, dict[str, str]] = {}  # the peers' latched configurations, by node
        node.create_subscription(DiagnosticArray, TOPIC_CONFIG, lambda msg: self.peer_configs.update(
            configurations_of(msg)), ROAD_QOS)
        self.written: dict[str, int] = {}  # per topic: messages a recorder of the namespace says are in its bag
        self.recorder_error = ""  # a recorder of the namespace that cannot write its bag: its name and why
        self._namespace = node.get_namespace()
        node.create_subscription(DiagnosticArray, TOPIC_DIAGNOSTICS, self._on_report, DIAGNOSTICS_QOS)
        self.controller = Peer("controller", qualified_name(node, cfg.controller_node), self.command_sub.topic_name,
                               listens=state_topic)
        self.road_peer = Peer("road node", qualified_name(node, cfg.road_node), self.road_sub.topic_name)
        counts.controller, counts.road = self.controller.name, self.road_peer.name
        self._command_wire = command_wire(dampers, source=self.controller.name, actuation=cfg.actuation)
        self._sequence_wire = command_wire(dampers, source=self.controller.name, sequence=True) \
            if cfg.actuation == SEMI_ACTIVE else None
        self._road_wires = [road_wire(source=self.road_peer.name, wheel=w) for w in wheels or ("",)]
        self._dampers, self._actuation, self._wheels, self._dt_ns = dampers, cfg.actuation, wheels, dt_ns
        self._policy, self._counts, self._timing = policy, counts, timing
        self._newest, self._answered = newest, answered
        self.warn_command = ThrottledWarning(node.get_logger())
        self._warn_road = ThrottledWarning(node.get_logger())

    def on_road(self, data: bytes) -> None:
        """A road chunk's CDR into the road buffer, or refused (counted, said).

        Parameters
        ----------
        data : bytes
            The chunk.
        """
        try:
            wheel, chunk = decode_wheel_road(data, self._road_wires, self.road_peer.name, self._dt_ns)
            if self._wheels:
                self._policy.road.add(chunk.times_ns, chunk.distances, chunk.heights, wheel=wheel)
            else:
                self._policy.road.add(chunk.times_ns, chunk.distances, chunk.heights)
        except RoadChunkError as exc:
            self._counts.road_refused += 1
            self._warn_road(f"road chunk refused: {exc}")

    def _on_report(self, msg: DiagnosticArray) -> None:
        """A recorder's report of this namespace: what it says is written to its bag."""
        for status in msg.status:
            if status.name.endswith(RECORDING_REPORT) and in_namespace(status.hardware_id, self._namespace):
                if status.message.startswith("cannot write"):
                    self.recorder_error = f"{status.hardware_id}: {status.message}"
                for kv in status.values:
                    if kv.key.startswith("written ") and kv.value.isdigit():
                        topic = kv.key.removeprefix("written ")
                        self.written[topic] = max(self.written.get(topic, 0), int(kv.value))

    def _on_command_now(self, data: bytes) -> None:
        self.on_command(data, time.time_ns())

    def take_commands(self) -> None:
        """Real time: the commands waiting, oldest first, into the step policy."""
        reader = self.command_sub
        if isinstance(reader, TakenSubscription):
            while (message := reader.take()) is not None:
                self.on_command(*message)

    def on_command(self, data: bytes, received_ns: int) -> None:
        """A command decoded, checked and taken by the policy, or refused (counted, said).

        Parameters
        ----------
        data : bytes
            Its CDR.
        received_ns : int
            When it arrived (wall clock, ns).
        """
        newest = self._newest()
        try:
            stamp_ns, values, following = decode_command(data, self._command_wire, self.controller.name,
                                                         self._dampers, self._actuation, self._sequence_wire)
            if not self._policy.accept(stamp_ns, values, newest, following):
                return  # a repeat or an older answer than the one in force
        except CommandRefusedError as exc:
            if isinstance(exc, ForeignCommandError):
                self._counts.refuse(exc.source)
            self._timing.record_refused()
            self.warn_command(f"damper command refused: {exc}")
            return
        step = self._policy.command_step
        assert step is not None
        self._answered(step, received_ns)

    def destroy(self) -> None:
        """A polled command reader is destroyed by hand (no executor knows it)."""
        if isinstance(self.command_sub, TakenSubscription):
            self.command_sub.destroy()
