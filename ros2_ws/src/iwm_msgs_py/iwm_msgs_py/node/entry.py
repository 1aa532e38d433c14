"""Console-script entry points that honour Ctrl-C from their first instant.

A node's module imports numpy, scipy, numba and rclpy: seconds under load, during which
Python's own SIGINT handler would print a KeyboardInterrupt traceback. The entry points
(``<package>/entry.py``) are this light module: they install a handler first, then import
the node's ``main`` (which installs ``spin.StopRequest`` for the run); a signal during the
imports ends the process with status 0 and no traceback.
"""

from __future__ import annotations

import importlib
import signal
import sys
from types import FrameType

from .environment import use_dds_profile

__all__ = ["launch"]


def _interrupt(_signum: int, _frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def launch(target: str) -> None:
    """Run ``module:function`` as the process's main, Ctrl-C honoured during the imports."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _interrupt)
    use_dds_profile()
    module, _, function = target.partition(":")
    try:
        main = getattr(importlib.import_module(module), function)
    except KeyboardInterrupt:
        sys.exit(0)  # stopped while starting: nothing was made yet
    main()
