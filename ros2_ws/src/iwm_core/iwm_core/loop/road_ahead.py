"""What the controller keeps of the look-ahead sensor's strips: the sensed road by step (pure).

Strips arrive in order, each the part of the sensor's window new since the last; the buffer
keeps a contiguous stretch of sensed heights by plant step and drops what the car has passed.
A window asked beyond what the sensor has seen so far is short: the part seen is given, the
last sensed height held past it (the law then sees a flat road there), and the caller counts it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["AheadBuffer"]

Array = NDArray[np.float64]


class AheadBuffer:
    """Sensed heights (m) by plant step, from strips of consecutive steps."""

    def __init__(self, dt_ns: int, keep_steps: int) -> None:
        self.dt_ns = dt_ns
        self.keep_steps = max(keep_steps, 1)  # steps behind the newest window start kept
        self.first = 0  # step of heights[0]
        self.heights = np.zeros(0)
        self.strips = 0
        self.refused = 0

    @property
    def end(self) -> int:
        """One past the last step sensed."""
        return self.first + self.heights.size

    def add(self, times_ns: NDArray[np.int64], heights: Array) -> bool:
        """Take a strip; False (and counted) when it is off the step grid or leaves a gap.

        Parameters
        ----------
        times_ns : (m,) int64
            The sample times (ns of sim time), consecutive steps.
        heights : (m,) float64
            The sensed heights (m).

        Returns
        -------
        bool
            Whether it was taken.
        """
        if times_ns.size == 0:
            return True
        start, off = divmod(int(times_ns[0]), self.dt_ns)
        consecutive = bool(np.all(np.diff(times_ns) == self.dt_ns))
        if off or not consecutive or times_ns.size != heights.size or not np.all(np.isfinite(heights)) or \
                (self.heights.size and start > self.end):
            self.refused += 1
            return False
        if self.heights.size == 0:
            self.first, self.heights = start, np.array(heights, dtype=float)
        else:
            new = heights[max(self.end - start, 0):]
            self.heights = np.concatenate([self.heights, new])
        self.strips += 1
        return True

    def window(self, step: int, length: int) -> tuple[Array, bool]:
        """The sensed heights at steps ``step`` ... ``step + length - 1``.

        Parameters
        ----------
        step : int
            The first step (the state being answered).
        length : int
            Samples wanted.

        Returns
        -------
        heights : (length,) ndarray
            What the sensor gave, the last sensed height held past it (zeros before any strip).
        whole : bool
            Every sample was sensed.
        """
        if step - self.first > 2 * self.keep_steps:  # the car has passed these: dropped (amortised)
            cut = min(step - self.first - self.keep_steps, self.heights.size)
            self.heights, self.first = self.heights[cut:], self.first + cut
        lo = step - self.first
        if self.heights.size == 0 or lo < 0:
            return np.zeros(length), False
        part = self.heights[lo:lo + length]
        if part.size == length:
            return part, True
        held = self.heights[-1]
        return np.concatenate([part, np.full(length - part.size, held)]), False
