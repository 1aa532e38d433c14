"""The plant's buffer of road preview samples, keyed by step, with every chunk checked at
the boundary (pure, no rclpy).

A chunk is refused whole, with the reason, when it is empty; has a non-finite value; has
a sample off the plant's step grid; is not one sample per step in increasing order; has a
height beyond +-HEIGHT_LIMIT or a slope beyond +-SLOPE_LIMIT; or overlaps samples already
buffered with different heights (a second road source). Samples of steps already taken
are dropped silently: a latched chunk sent again to a restarted plant is no error.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["HEIGHT_LIMIT", "SLOPE_LIMIT", "RoadBuffer", "RoadChunkError", "WheelRoads"]

HEIGHT_LIMIT = 10.0  # m; an ISO class H road has about 0.5 m rms (assumed bound, not physics)
SLOPE_LIMIT = 5.0  # dz/ds; class H at 1 mm spacing has about 0.5 rms (assumed bound)
_SAME_HEIGHT = 1e-9  # m: overlapping samples must agree to this


class RoadChunkError(ValueError):
    """A road chunk refused at the plant's boundary."""


class RoadBuffer:
    def __init__(self, dt_ns: int) -> None:
        self.dt_ns = dt_ns
        self.heights: dict[int, float] = {}  # step -> height (m)
        self.consumed = 0  # steps below this are taken

    def add(self, times_ns: NDArray[np.int64], distances: NDArray[np.float64], heights: NDArray[np.float64]) -> int:
        """Check and buffer a chunk; returns the number of new samples. Raises RoadChunkError."""
        n = len(times_ns)
        if n == 0:
            raise RoadChunkError("empty chunk")
        if not (np.all(np.isfinite(heights)) and np.all(np.isfinite(distances))):
            raise RoadChunkError("non-finite height or distance")
        steps, off = np.divmod(np.asarray(times_ns, np.int64), self.dt_ns)
        if np.any(off):
            raise RoadChunkError(f"sample times off the {self.dt_ns} ns step grid")
        if n > 1 and np.any(np.diff(steps) != 1):
            raise RoadChunkError("samples are not one per step in increasing order")
        if np.any(np.abs(heights) > HEIGHT_LIMIT):
            raise RoadChunkError(f"height beyond +-{HEIGHT_LIMIT:g} m")
        if n > 1:
            ds = np.diff(distances)
            if np.any(ds <= 0):
                raise RoadChunkError("distances do not increase")
            if np.any(np.abs(np.diff(heights)) > SLOPE_LIMIT * ds):
                raise RoadChunkError(f"slope beyond +-{SLOPE_LIMIT:g}")
        keep = steps >= self.consumed
        new = 0
        for k, z in zip(steps[keep].tolist(), heights[keep].tolist()):
            old = self.heights.get(k)
            if old is None:
                new += 1
            elif abs(old - z) > _SAME_HEIGHT:
                raise RoadChunkError(f"overlaps the buffered road at step {k} with another height "
                                     f"({z:.6g} m, buffered {old:.6g} m)")
        if new:
            self.heights.update(zip(steps[keep].tolist(), heights[keep].tolist()))
        return new

    def pop(self, step: int) -> None:
        """Step ``step`` is taken: its sample is no longer needed."""
        self.heights.pop(step, None)
        self.consumed = max(self.consumed, step + 1)

    def __contains__(self, step: int) -> bool:
        return step in self.heights

    def get(self, step: int, default: float) -> float:
        return self.heights.get(step, default)

    def __getitem__(self, step: int) -> float:
        return self.heights[step]


class WheelRoads:
    """The road under several wheels (a full car's four), one ``RoadBuffer`` each, read as
    one: a step is in when every wheel's sample is, and its heights are an array in wheel order.

    Each wheel's chunks are checked as a single wheel's (``RoadBuffer.add``)."""

    def __init__(self, dt_ns: int, wheels: int) -> None:
        if wheels < 1:
            raise ValueError(f"wheels = {wheels}: must be >= 1")
        self.dt_ns = dt_ns
        self.wheels = tuple(RoadBuffer(dt_ns) for _ in range(wheels))

    @property
    def consumed(self) -> int:
        return min(w.consumed for w in self.wheels)

    def add(self, times_ns: NDArray[np.int64], distances: NDArray[np.float64], heights: NDArray[np.float64],
            wheel: int = 0) -> int:
        """Check and buffer a chunk of one wheel's road; returns its new samples. Raises RoadChunkError."""
        if not 0 <= wheel < len(self.wheels):
            raise RoadChunkError(f"wheel {wheel}: the plant has wheels 0 to {len(self.wheels) - 1}")
        return self.wheels[wheel].add(times_ns, distances, heights)

    def pop(self, step: int) -> None:
        for w in self.wheels:
            w.pop(step)

    def __contains__(self, step: int) -> bool:
        return all(step in w for w in self.wheels)

    def get(self, step: int, default: object) -> object:
        return self[step] if step in self else default

    def __getitem__(self, step: int) -> NDArray[np.float64]:
        return np.array([w[step] for w in self.wheels])
