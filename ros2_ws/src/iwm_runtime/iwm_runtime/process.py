"""Process settings for the 1 kHz nodes (plant and controller): scheduling, CPU, GC.

Measured on the three-process prototype behind issue 7 (2 cores, 30 s runs): freezing the
garbage collector and a 1 ns timer slack took the fresh-command fraction from 99.2 % to
99.5 %, SCHED_FIFO for plant and controller to 99.85-99.98 %. Each setting is applied
when the system allows it and reported either way; nothing here is fatal.

Scheduling is applied to every thread the process has when called (the DDS receive
threads included: they hand over the messages), and threads started later inherit it.
Call it from an executable's main only, never from a node constructor: a test process
must not turn real-time.
"""

from __future__ import annotations

import ctypes
import gc
import os
import threading
from collections.abc import Collection
from pathlib import Path

__all__ = ["apply_process_settings", "collect_young", "freeze_long_lived", "thread_ids"]

_PR_SET_TIMERSLACK = 29


def thread_ids() -> list[int]:
    """The process's threads (Linux thread ids; [0], this thread, where /proc is not there)."""
    try:
        return [int(p.name) for p in Path("/proc/self/task").iterdir()]
    except OSError:
        return [0]


def _timer_slack() -> str:
    """The process's timer slack to 1 ns (the loop's sleeps end on time); what was done."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl")
        return "timer slack 1 ns"
    except (OSError, AttributeError) as exc:
        return f"timer slack unchanged ({exc})"


def _fifo(rt_priority: int, normal_threads: Collection[int], main_above: bool) -> str:
    """Every thread but ``normal_threads`` to SCHED_FIFO ``rt_priority`` (the calling one a step
    above with ``main_above``); what was done, or why not."""
    try:
        main, above = threading.get_native_id(), main_above and rt_priority < 99
        for tid in thread_ids():
            if tid not in normal_threads:
                priority = rt_priority + 1 if above and tid == main else rt_priority
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
        return (f"SCHED_FIFO priority {rt_priority}"
                + (f" ({len(normal_threads)} server threads left normal)" if normal_threads else "")
                + (f"; the main thread at {rt_priority + 1}, above its DDS threads" if above else ""))
    except (OSError, AttributeError) as exc:
        return (f"SCHED_FIFO {rt_priority} not allowed here ({exc}): normal scheduling "
                "(needs CAP_SYS_NICE or an rtprio limit)")


def apply_process_settings(rt_priority: int, cpu: int, normal_threads: Collection[int] = (),
                           main_above: bool = False) -> list[str]:
    """SCHED_FIFO at ``rt_priority`` (1-99; 0 leaves the scheduler alone), pinned to
    ``cpu`` (-1: any), timer slack 1 ns, garbage collector frozen and manual; the threads
    in ``normal_threads`` keep normal scheduling (a server's worker pool: two FIFO threads of
    one priority share a core only when one blocks, and a busy worker stalled the recorder's
    loop 0.2-1.4 s); with ``main_above`` the calling thread goes one priority above the
    others (the recorder: its main thread empties the readers' histories, which its DDS
    receive thread pays for per sample while they fill). Returns one line per setting
    saying what was applied or why not.

    Parameters
    ----------
    rt_priority : int
        SCHED_FIFO priority (0: normal scheduling).
    cpu : int
        CPU to pin to (-1: any).
    normal_threads : collection of int, optional
        Native ids of the process's threads kept at normal priority (DDS's own).
    main_above : bool, optional
        The main thread one priority above the others.

    Returns
    -------
    list of str
        What was set, and what the system refused, a line each (for the log).
    """
    notes = [_timer_slack(), *([_fifo(rt_priority, normal_threads, main_above)] if rt_priority > 0 else [])]
    if cpu >= 0:
        try:
            for tid in thread_ids():
                if tid not in normal_threads:
                    os.sched_setaffinity(tid, {cpu})
            notes.append(f"pinned to CPU {cpu}")
        except (OSError, AttributeError) as exc:
            notes.append(f"not pinned to CPU {cpu} ({exc})")
    # Everything built so far is long-lived: freeze it out of the collector's scans, and
    # collect the young generation in the loop's slack (collect_young) instead of mid-step.
    gc.freeze()
    gc.disable()
    notes.append("garbage collector frozen, collected in the loop's slack")
    return notes


def freeze_long_lived() -> None:
    """What start-up made after ``apply_process_settings`` joins the frozen generation too
    (the plant's kernel loads in a thread meanwhile: numba's import, about 10^5 objects); the
    first young collection would otherwise walk all of it (measured: 42 ms, a stall of 40
    steps at the plant's first report). Only where the settings froze the collector (a
    node's own process, never a test's)."""
    if not gc.isenabled():
        gc.freeze()


def collect_young() -> None:
    """A young-generation collection (tens of us): call where a pause does no harm."""
    gc.collect(0)
