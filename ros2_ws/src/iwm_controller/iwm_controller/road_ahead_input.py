"""The preview law's look-ahead sensor as the controller reads it: the strips of ``iwm/road_ahead``
from its road node (another sender refused by name before any deserialising), the road-ahead
terms of a step and the next, and the wait for the first strip at the start."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from nav_msgs.msg import Path as PathMsg
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from iwm_core.loop.road_ahead import AheadBuffer
from iwm_msgs_py.cdr import frame_id_of
from iwm_msgs_py.graph import TOPIC_ROAD_AHEAD
from iwm_msgs_py.interfaces import ROAD_QOS, road_from_msg, road_wire

__all__ = ["AHEAD_WAIT", "RoadAheadInput"]

AHEAD_WAIT = 3.0  # s of wall time the preview law waits for its first strip before answering without


class RoadAheadInput:
    """The road ahead of the wheel, as sensed.

    Parameters
    ----------
    node : Node
        The controller (the subscription is its).
    road_name : str
        The road node's fully qualified name: the only sender taken.
    dt_ns : int
        The plant's step (ns).
    warn : callable
        Says a refused strip (throttled).
    """

    def __init__(self, node: Node, road_name: str, dt_ns: int, warn: Callable[[str], None]) -> None:
        self.road_name, self.dt_ns = road_name, dt_ns
        self.buffer = AheadBuffer(dt_ns, keep_steps=1000)
        self.short_preview = 0  # states answered with less of the road ahead than the law's horizon
        self._wait_since: float | None = None  # when the preview law began waiting for its first strip
        self._wait_told = False
        self._wire = road_wire(source=road_name)
        self._logger, self._warn = node.get_logger(), warn
        node.create_subscription(PathMsg, TOPIC_ROAD_AHEAD, self.on_strip, ROAD_QOS, raw=True)

    @property
    def strips(self) -> int:
        """Strips taken so far."""
        return self.buffer.strips

    def awaiting(self) -> bool:
        """Whether the preview law still waits for its first strip of the road ahead: up to
        AHEAD_WAIT s from the first state, so a first strip late on the wire (a large sample,
        resent after a heartbeat) is not answered as a flat road; past that it answers what it
        has (a road node without a sensor: short previews, counted) and says so once."""
        if self.buffer.strips:
            return False
        now = time.monotonic()
        if self._wait_since is None:
            self._wait_since = now
            self._logger.info(f"waiting for the road ahead (iwm/road_ahead from {self.road_name}) before the "
                              "first answer")
        if now - self._wait_since < AHEAD_WAIT:
            return True
        if not self._wait_told:
            self._wait_told = True
            self._logger.warning(f"no road ahead from {self.road_name} within {AHEAD_WAIT:g} s (its preview_m "
                                 "0?): the preview law answers with a flat road ahead, counted as short previews")
        return False

    def terms(self, step: int, z: float, weights: np.ndarray, ff: np.ndarray, ff_next: np.ndarray) -> float:
        """The preview law's road-ahead terms for this step and the next into ``ff`` and ``ff_next``.

        Parameters
        ----------
        step : int
            The state's step.
        z : float
            The road height under the wheel now (m).
        weights : (dampers, N + 1) ndarray
            The law's height weights.
        ff, ff_next : (dampers,) ndarray
            Receive the terms (N).

        Returns
        -------
        float
            The sensed height at the next step (m).
        """
        window, whole = self.buffer.window(step, weights.shape[1] + 1)
        if not whole:
            self.short_preview += 1
            if self.buffer.heights.size == 0:
                window = np.full(window.size, z)  # nothing sensed yet: a flat road at the wheel's height
        np.dot(weights, window[:-1], out=ff)
        np.dot(weights, window[1:], out=ff_next)
        return float(window[1])

    def on_strip(self, data: bytes) -> None:
        """A strip's CDR into the buffer, or refused (counted, said).

        Parameters
        ----------
        data : bytes
            The strip.
        """
        decoded = self._wire.decode(data)
        if decoded is None:
            source = frame_id_of(data)
            if source != self.road_name:  # refused by its sender, before any deserialising
                self.buffer.refused += 1
                self._warn(f"road ahead refused: from {source or 'an unnamed sender'!r}, not the road node "
                           f"{self.road_name}")
                return
            try:
                chunk = road_from_msg(deserialize_message(data, PathMsg), self.dt_ns)
            except (ValueError, RuntimeError) as exc:
                self.buffer.refused += 1
                self._warn(f"road ahead refused: {exc}")
                return
            times, heights = np.array(chunk.times_ns, np.int64), np.array(chunk.heights, float)
        else:
            times, heights = decoded.times_ns, decoded.heights
        if not self.buffer.add(times, heights):
            self._warn("road ahead refused: off the step grid, not finite or after a gap")
