"""The plant's state as the controller reads it: by offsets when it has the bound plant's layout,
refused by its sender's name before any deserialising when it comes from anyone else (counted
by sender), checked field by field otherwise, and refused when not finite."""

from __future__ import annotations

import math

import numpy as np

from iwm_msgs_py.cdr import frame_id_of
from iwm_msgs_py.interfaces import state_from_msg, state_wire
from iwm_msgs_py.wire import JointStateWire

__all__ = ["StateReader"]


class StateReader:
    """Reads states into ``x``, ``v`` (and a full car's road heights into ``z``), in place.

    Parameters
    ----------
    bodies : tuple of str
        The model's bodies (a full car's coordinates), in state order.
    wheels : tuple of str
        A full car's wheels (a road entry each); empty: one road entry.
    plant_name : str
        The bound plant's fully qualified name: the only sender answered.
    """

    def __init__(self, bodies: tuple[str, ...], wheels: tuple[str, ...], plant_name: str) -> None:
        self.bodies, self.wheels, self.plant_name = bodies, wheels, plant_name
        self.x, self.v = np.zeros(len(bodies)), np.zeros(len(bodies))  # m, m/s
        self.z = np.zeros(len(wheels) or 1)  # m, the road under each wheel
        self.refused_by_source: dict[str, int] = {}
        self._wire = state_wire(bodies, source=plant_name, wheels=wheels)

    def read(self, data: bytes) -> tuple[int, float]:
        """One state's CDR into ``x``, ``v``, ``z``; ValueError saying why when it is refused.

        Parameters
        ----------
        data : bytes
            The state message.

        Returns
        -------
        (int, float)
            Its stamp (ns) and road height (m; a full car's first wheel's).
        """
        n = len(self.bodies)
        decoded = self._wire.decode(data)
        if decoded is not None:
            position, velocity = decoded.arrays["position"], decoded.arrays["velocity"]
            self.x[:], self.v[:] = position[:n], velocity[:n]
            self.z[:] = position[n:]
            stamp_ns, z = decoded.stamp_ns, float(position[n])
        else:  # another sender (refused by its name, not deserialised), or another layout
            stamp_ns, z = self._read_slowly(data)
        # one sum is NaN or infinite when any entry is (a few us; np.all(np.isfinite(...)) costs 15)
        if not math.isfinite(float(self.x.sum()) + float(self.v.sum())):
            raise ValueError("non-finite position or velocity")
        return stamp_ns, z

    def _read_slowly(self, data: bytes) -> tuple[int, float]:
        source = frame_id_of(data)
        if source != self.plant_name:
            self.refused_by_source[source or ""] = self.refused_by_source.get(source or "", 0) + 1
            raise ValueError(f"from {source or 'an unnamed sender'!r}, not the plant {self.plant_name}")
        if self.wheels:
            raise ValueError(f"not the full car's state layout (bodies {list(self.bodies)}, then "
                             f"{', '.join(f'road.{w}' for w in self.wheels)})")
        try:
            state = state_from_msg(JointStateWire.to_message(data))
        except (ValueError, RuntimeError) as exc:
            raise ValueError(str(exc)) from None
        if state.bodies != self.bodies:
            raise ValueError(f"bodies {state.bodies}, expected {self.bodies}")
        self.x[:], self.v[:] = state.positions, state.velocities
        return state.stamp_ns, state.road_height
