"""The machine's own timer floor, measured beside the loop: a bare 1 kHz sleep loop's late wake-ups.

A stale step of the graph is the graph's fault or the machine's: on this VM a bare
SCHED_FIFO 1 kHz sleep loop missed 617 of 5,000 wake-ups by over 1 ms at one hour and a few
dozen at another. ``sleep_loop`` is that loop and nothing else: absolute 1 ms deadlines on
the steady clock (``clock_nanosleep``, ``TIMER_ABSTIME``), compiled with numba and run
without the GIL, so a thread of a busy Python process measures the machine's timer, not the
interpreter's lock (a Python loop in the plant's process would wait for the main thread's
GIL up to its 5 ms switch interval). It costs about 11 us of CPU a wake-up here.

``TimerProbe`` runs it in a thread in bursts (``burst_s`` every ``burst_s / duty``), so a
run's report can say, for the same minutes and the same scheduling, how many of its stale
steps the machine alone would have caused. A thread inherits its creator's scheduling
(SCHED_FIFO, timer slack; it takes one priority below): start it after the process settings. Linux only (libc's
``clock_nanosleep``); elsewhere ``TimerProbe.error`` says why it does not run.
"""

from __future__ import annotations

import ctypes
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["PERIOD_NS", "ProbeCounts", "TimerProbe", "sleep_loop"]

PERIOD_NS = 1_000_000  # the loop's period: the plant's step
LATE_NS = 1_000_000  # a wake-up this late would have made a stale step
HALF_LATE_NS = 500_000
_CLOCK_MONOTONIC, _TIMER_ABSTIME = 1, 1
_compiled: Callable[..., int] | None = None


def _compile() -> Callable[..., int]:
    """The compiled loop (numba imported here, not with this module: the plant node imports
    the loop package at construction and loads numba in a thread)."""
    global _compiled
    if _compiled is not None:
        return _compiled
    from numba import njit

    libc = ctypes.CDLL(None, use_errno=True)
    sleep = libc.clock_nanosleep
    sleep.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    sleep.restype = ctypes.c_int
    now = libc.clock_gettime
    now.argtypes = [ctypes.c_int, ctypes.c_void_p]
    now.restype = ctypes.c_int

    @njit(nogil=True)  # type: ignore[misc]
    def loop(wakeups: int, period_ns: int, timespec: Any, late: Any) -> int:
        now(_CLOCK_MONOTONIC, timespec.ctypes.data)
        start = timespec[0] * 1_000_000_000 + timespec[1]
        for k in range(wakeups):
            due = start + (k + 1) * period_ns
            timespec[0] = due // 1_000_000_000
            timespec[1] = due % 1_000_000_000
            sleep(_CLOCK_MONOTONIC, _TIMER_ABSTIME, timespec.ctypes.data, 0)
            now(_CLOCK_MONOTONIC, timespec.ctypes.data)
            late[k] = timespec[0] * 1_000_000_000 + timespec[1] - due
        return wakeups

    _compiled = loop
    return loop


def sleep_loop(wakeups: int, period_ns: int = PERIOD_NS) -> NDArray[np.int64]:
    """Sleep to ``wakeups`` absolute deadlines ``period_ns`` apart on the steady clock.

    Parameters
    ----------
    wakeups : int
        Deadlines, from one period after the call.
    period_ns : int, default PERIOD_NS
        Their spacing (ns).

    Returns
    -------
    ndarray of int64
        Each wake-up's lateness past its deadline (ns).
    """
    if wakeups < 1 or period_ns < 1:
        raise ValueError(f"sleep_loop: wakeups {wakeups} and period_ns {period_ns} must be >= 1")
    late = np.zeros(wakeups, np.int64)
    _compile()(wakeups, period_ns, np.zeros(2, np.int64), late)
    return late


@dataclass
class ProbeCounts:
    """Wake-ups probed and how many were late, over a window or a whole run."""

    wakeups: int = 0
    late_half_ms: int = 0  # more than 0.5 ms past the deadline
    late_1ms: int = 0  # more than 1 ms: a step that would have gone stale

    def add(self, late_ns: NDArray[np.int64]) -> None:
        self.wakeups += int(late_ns.size)
        self.late_half_ms += int((late_ns > HALF_LATE_NS).sum())
        self.late_1ms += int((late_ns > LATE_NS).sum())

    @property
    def late_share(self) -> float:
        """The share of wake-ups over 1 ms late (NaN before any)."""
        return self.late_1ms / self.wakeups if self.wakeups else float("nan")


def _below_creator() -> None:
    """This thread one SCHED_FIFO priority below what it inherited, so the loop it measures
    beside never waits for one of its wake-ups (measured with the probe off and on,
    alternating, the same hour: no difference in the plant's latency or CPU beyond this VM's
    spread either way); a wake-up over 1 ms late is still the machine's. Nothing under normal
    scheduling."""
    try:
        tid = threading.get_native_id()
        if os.sched_getscheduler(tid) == os.SCHED_FIFO:
            priority = os.sched_getparam(tid).sched_priority
            if priority > 1:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority - 1))
    except (OSError, AttributeError):
        pass


class TimerProbe:
    """``sleep_loop`` in a thread of its own, ``burst_s`` at a time, a share ``duty`` of the
    wall time (0.2: 0.25 s in every 1.25 s); ``counts`` so far (the whole run), ``stop`` ends it within
    one burst.

    Parameters
    ----------
    duty : float
        Share of the wall time probed, in (0, 1].
    burst_s : float, default 0.25
        s of 1 kHz wake-ups per burst.
    """

    def __init__(self, duty: float, burst_s: float = 0.25) -> None:
        if not 0.0 < duty <= 1.0 or burst_s <= 0.0:
            raise ValueError(f"TimerProbe: duty {duty} must be in (0, 1], burst_s {burst_s} > 0")
        self.duty, self.burst = duty, max(1, int(round(burst_s * 1e9 / PERIOD_NS)))
        self.counts = ProbeCounts()
        self.error: str | None = None  # why it does not run, when it cannot
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @staticmethod
    def load() -> str | None:
        """Compile the loop now (no wake-up: it reads the clock once), before a real-time
        loop needs the GIL; the reason when it cannot run here, else None."""
        try:
            _compile()(0, PERIOD_NS, np.zeros(2, np.int64), np.zeros(0, np.int64))
        except (OSError, AttributeError, ImportError) as exc:
            return f"the timer probe cannot run here ({type(exc).__name__}: {exc})"
        return None

    def start(self) -> TimerProbe:
        """The thread started (the loop compiled first when it is not yet: ``load``)."""
        self.error = self.load()
        if self.error is None:
            self._thread = threading.Thread(target=self._run, name="timer-probe", daemon=True)
            self._thread.start()
        return self

    def _run(self) -> None:
        _below_creator()
        rest = self.burst * PERIOD_NS * 1e-9 * (1.0 / self.duty - 1.0)
        while not self._stop.is_set():
            self.counts.add(sleep_loop(self.burst))
            if rest > 0 and self._stop.wait(rest):
                return

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
