"""Real-time scheduling for the in-process realtime tests, as the nodes' own processes have it."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["realtime_thread"]


@contextmanager
def realtime_thread(priority: int = 50) -> Iterator[bool]:
    """The calling thread at SCHED_FIFO ``priority`` for the block, where the system allows
    (yields whether it does), restored after: a loop the block spins competes with the
    machine's other work as the plant node's process does, not at normal priority."""
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        allowed = True
    except (PermissionError, OSError):
        allowed = False
    try:
        yield allowed
    finally:
        if allowed:
            os.sched_setscheduler(0, before[0], before[1])
