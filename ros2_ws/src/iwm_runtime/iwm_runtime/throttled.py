"""A throttled warning that costs nothing when it stays silent.

rclpy's ``logger.warning(..., throttle_duration_sec=1.0)`` costs about 0.5 ms a call here
even when it prints nothing (it inspects the caller's frame first): at 1 kHz of refused
messages that alone took the plant to 99 % of a core and its fresh-command fraction to
31 % (``benchmarks/realtime.py --rogue``). This checks the clock first and says how many
it held back.
"""

from __future__ import annotations

import time
from typing import Any

__all__ = ["ThrottledByKey", "ThrottledWarning"]


class ThrottledWarning:
    """At most one warning (or ``level``: "error") per ``period`` seconds of wall time through
    ``logger``."""

    def __init__(self, logger: Any, period: float = 1.0, level: str = "warning") -> None:
        self._log = getattr(logger, level)
        self._period_ns = int(period * 1e9)
        self._next_ns = 0
        self._held = 0

    def __call__(self, text: str) -> None:
        now = time.monotonic_ns()
        if now < self._next_ns:
            self._held += 1
            return
        more = f" (and {self._held} more since the last report)" if self._held else ""
        self._log(text + more)
        self._held = 0
        self._next_ns = now + self._period_ns


class ThrottledByKey:
    """One ``ThrottledWarning`` per key (a stream, a sender): each key's first line is said at
    once, then at most one a ``period``.

    Parameters
    ----------
    logger : RcutilsLogger
        Where the lines go.
    period : float, optional
        Seconds of wall time between two lines of one key (s).
    level : str, optional
        The logger's method ("warning", "error").
    """

    def __init__(self, logger: Any, period: float = 1.0, level: str = "warning") -> None:
        self._logger, self._period, self._level = logger, period, level
        self._by_key: dict[str, ThrottledWarning] = {}

    def __call__(self, key: str, text: str) -> None:
        if key not in self._by_key:
            self._by_key[key] = ThrottledWarning(self._logger, self._period, self._level)
        self._by_key[key](text)
