"""The plant's inputs, bytes to values: a damper command and a road chunk, each taken by
offsets when it has the bound peer's layout, refused by its sender's name before any
deserialising when it comes from anyone else, and checked field by field otherwise."""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import Path as PathMsg
from rclpy.serialization import deserialize_message

from iwm_core.bag.cdr import frame_id_of
from iwm_core.control.law_ids import FORCE, SEMI_ACTIVE
from iwm_core.loop.policy import CommandRefusedError
from iwm_core.loop.road_buffer import RoadChunkError
from iwm_msgs_py.interfaces import command_from_msg, road_from_msg
from iwm_msgs_py.wire import DecodedPath, JointStateWire, PathWire

__all__ = ["ForeignCommandError", "decode_command", "decode_road"]


class ForeignCommandError(CommandRefusedError):
    """A command from another sender than the bound controller (``source``: its name)."""

    def __init__(self, message: str, source: str) -> None:
        super().__init__(message)
        self.source = source


_KINDS = {SEMI_ACTIVE: "semi-active command (effort: N s/m)",
          FORCE: "force command (position: N s/m, effort: N)"}


def decode_command(data: bytes, wire: JointStateWire, controller: str,
                   dampers: tuple[str, ...], actuation: str = SEMI_ACTIVE) -> tuple[int, np.ndarray]:
    """(stamp in ns, values) of a command from ``controller`` to dampers of ``actuation``:
    the coefficients (N s/m), then for force actuation the forces (N). Raises
    ``CommandRefusedError`` (a command of the other kind among them), ``ForeignCommandError``
    when it is another sender's."""
    decoded = wire.decode(data)
    if decoded is not None:
        if actuation == SEMI_ACTIVE:
            return decoded.stamp_ns, decoded.arrays["effort"]
        return decoded.stamp_ns, np.concatenate([decoded.arrays["position"], decoded.arrays["effort"]])
    source = frame_id_of(data)
    if source != controller:  # refused by its sender, before any deserialising
        raise ForeignCommandError(f"from {source or 'an unnamed sender'!r}, not the controller {controller}",
                                  source or "")
    try:  # the controller's, of another layout: the full message, checked field by field
        command = command_from_msg(JointStateWire.to_message(data))
    except (ValueError, RuntimeError) as exc:
        raise CommandRefusedError(str(exc)) from None
    if command.dampers != dampers:
        raise CommandRefusedError(f"dampers {command.dampers}, expected {dampers}")
    if command.actuation != actuation:
        raise CommandRefusedError(f"a {_KINDS[command.actuation]} to {actuation} dampers: the plant's actuation "
                                  f"is {actuation}, it takes a {_KINDS[actuation]}")
    if command.forces is None:
        return command.stamp_ns, np.array(command.coefficients)
    return command.stamp_ns, np.array(command.coefficients + command.forces)


def decode_road(data: bytes, wire: PathWire, road_node: str, dt_ns: int) -> DecodedPath:
    """Times (ns), distances (m) and heights (m) of a road chunk from ``road_node``; raises
    ``RoadChunkError``."""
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
