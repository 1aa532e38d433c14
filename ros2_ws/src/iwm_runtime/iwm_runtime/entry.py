"""Console-script entry points that honour Ctrl-C from their first instant.

A node's module imports numpy, scipy, numba and rclpy: seconds under load, during which
Python's own SIGINT handler would print a KeyboardInterrupt traceback. The entry points
(``<package>/entry.py``) are this light module: they install a handler first, then import
the node's ``main`` (which installs ``spin.StopRequest`` for the run); a signal during the
imports ends the process with status 0 and no traceback. A signal whose KeyboardInterrupt
lands where Python cannot raise it (an import lock's weakref callback: CPython prints
"Exception ignored" and goes on) is remembered, ``early_signals``, and honoured after the
imports or by the run's ``StopRequest`` (beside 8 busy processes a plant so interrupted once
went on starting and waited for its peers).

The process says at once that it is starting (``NAME: starting (pid N)`` on stdout, before the
imports, which took 13-23 s beside a loaded machine's campaign, so that a restarted node is not
silent); stdout, so that a refused start stays one line on stderr. The node then logs what it
runs and what it waits for as soon as it is made.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
from types import FrameType
from typing import Any

from .environment import use_dds_profile

__all__ = ["early_signals", "launch"]

early_signals = 0  # SIGINT/SIGTERM received before the run's own handler took over


def _interrupt(_signum: int, _frame: FrameType | None) -> None:
    global early_signals
    early_signals += 1
    raise KeyboardInterrupt


def _quiet_about_our_interrupt(previous: Any) -> Any:
    def hook(unraisable: Any) -> object:
        if isinstance(unraisable.exc_value, KeyboardInterrupt) and early_signals:
            return None  # ours, swallowed by Python where it landed: remembered instead
        return previous(unraisable)
    return hook


def _say_starting(argv: list[str]) -> None:
    """``NAME: starting (pid N)`` on stdout, at once (not for ``--help``, which prints only its text)."""
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if "--help" in own or "-h" in own:
        return
    try:
        print(f"{os.path.basename(argv[0]) if argv else 'node'}: starting (pid {os.getpid()})", flush=True)
    except (BrokenPipeError, OSError):  # no stdout to say it on: nothing lost
        pass


def launch(target: str) -> None:
    """Run ``module:function`` as the process's main, Ctrl-C honoured during the imports.

    Parameters
    ----------
    target : str
        ``module:function`` of the node's main.
    """
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _interrupt)
    _say_starting(sys.argv)
    sys.unraisablehook = _quiet_about_our_interrupt(sys.unraisablehook)
    use_dds_profile()
    module, _, function = target.partition(":")
    try:
        main = getattr(importlib.import_module(module), function)
    except KeyboardInterrupt:
        sys.exit(0)  # stopped while starting: nothing was made yet
    if early_signals:
        sys.exit(0)  # a stop swallowed during the imports (see above): nothing was made yet
    try:
        main()
    except KeyboardInterrupt:  # before the run's handler was installed
        sys.exit(0)
