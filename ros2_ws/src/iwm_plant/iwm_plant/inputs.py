"""The plant's inputs, bytes to values: a damper command and a road chunk, each taken by
offsets when it has the bound peer's layout, refused by its sender's name before any
deserialising when it comes from anyone else, and checked field by field otherwise."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from nav_msgs.msg import Path as PathMsg
from rclpy.serialization import deserialize_message

from iwm_core.control.law_ids import FORCE, SEMI_ACTIVE
from iwm_core.loop.policy import CommandRefusedError
from iwm_core.loop.road_buffer import RoadChunkError
from iwm_msgs_py.cdr import frame_id_of
from iwm_msgs_py.graph import NEXT_STEP_SUFFIX
from iwm_msgs_py.interfaces import command_from_msg, road_from_msg
from iwm_msgs_py.wire import DecodedPath, JointStateWire, PathWire

__all__ = ["ForeignCommandError", "decode_command", "decode_road", "decode_wheel_road"]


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
    try:  # the controller's, of another layout: the full message, checked field by field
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
