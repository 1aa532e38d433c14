"""One way to run a node process: EventsExecutor spun from the main thread, stopped by a signal.

Measured here (see README): the EventsExecutor's state-to-command round trip is the
shortest, but only when spun from the main thread with ``spin_once``; ``spin()`` in a
background thread ran no callbacks.

Signals are the process's own, not rclpy's: rclpy's handler shuts the context down at once,
wherever the process is, so a Ctrl-C during start-up could be lost (the node went on to
"waiting for states" and needed SIGKILL) and one during shutdown left publishers on an
invalid context (``RCLError: publisher's context is invalid``). Here SIGINT and SIGTERM are a
``StopRequest``: during start-up they end it at once (KeyboardInterrupt, caught below);
once the node runs, its loop sees the request and ends as planned (a recorder drains what
is still in flight first); a second signal ends even that. ``finally`` destroys the node
and shuts down, and nothing is published on a context that is gone.

A stop is bounded all the same. Python runs a signal's handler only when the main thread is
back in the interpreter, so a main thread held in C (DDS, an executor's wait) would never see
it: CI once saw a road node still running 30 s after SIGINT, nothing printed. So the signals
also reach a watchdog thread through ``signal.set_wakeup_fd`` (written by the C-level
handler, whatever the main thread is doing). If the process has not ended ``stop_grace`` s
after the first signal (``StopWatchdog.CLEANUP_GRACE`` s once the node's exit work, e.g. closing a bag,
is done), the watchdog prints every thread's stack to stderr and ends the process: with
the node's exit status if its exit work finished, else 1.

That watchdog is Python: it needs the GIL, and rclpy's destroy calls keep it. Measured: a
road node of four graphs at once hung 14 min in ``executor.shutdown()`` (Fast DDS's
``ResourceEvent::unregister_timer`` waiting, destroying a service's reader) holding the GIL,
the watchdog thread waiting for it. So the cleanup is also bounded by faulthandler's
watchdog, a C thread that needs no GIL: ``CLEANUP_GRACE + GIL_BACKSTOP`` s after the exit
work (and ``stop_grace`` + that after the cleanup begins), it prints every thread's stack
and ends the process with status 1.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from .params import ParameterError, override_problem, params_file_problem
from .rclpy_private import RCLError, TakenSubscription

__all__ = ["TAKEN_WAIT", "StopRequest", "run_node", "spin_events", "spin_taken"]

TAKEN_WAIT = 0.005  # s: the longest wait on a taken reader before the executor's other events are served
IDLE_EVENTS = 10  # the executor's events served after a wait that brought no message

Loop = Callable[[Executor, Node, "StopRequest"], None]


class StopRequest:
    """SIGINT and SIGTERM as a request to stop. While ``urgent`` (start-up), a signal raises
    KeyboardInterrupt where the process is; afterwards it only sets the request, and a
    second signal raises. Calling the object tells whether a stop was requested."""

    def __init__(self) -> None:
        self.signals = 0  # received so far
        self.urgent = True
        self.watchdog: StopWatchdog | None = None

    def install(self, prog: str = "", stop_grace: float = 10.0) -> StopRequest:
        """Take SIGINT and SIGTERM: the first asks the loop to stop, a second (or ``stop_grace`` s without an
        end) ends the process with the stacks printed.

        Parameters
        ----------
        prog : str, optional
            The program's name for the messages.
        stop_grace : float, optional
            Seconds of wall time a stop may take (s).

        Returns
        -------
        StopRequest
            Itself.
        """
        from . import entry

        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)
        self.signals += entry.early_signals  # one swallowed before this handler (entry.py) still stands
        sys.unraisablehook = self._unraisable(sys.unraisablehook)
        self.watchdog = StopWatchdog(prog, stop_grace).start()
        return self

    def _handle(self, _signum: int, _frame: FrameType | None) -> None:
        self.signals += 1
        if self.urgent or self.signals > 1:
            raise KeyboardInterrupt

    def _unraisable(self, previous: Callable[[Any], object]) -> Callable[[Any], object]:
        """A hook that keeps quiet about our own KeyboardInterrupt raised where Python cannot
        take it (a signal during start-up that lands in an import lock's or the collector's
        callback: CPython prints "Exception ignored" and a traceback, and goes on). The
        request stands, ``stop()`` is true, and the node ends at its loop's first check;
        anything else goes to the previous hook."""
        def hook(unraisable: Any) -> object:
            if isinstance(unraisable.exc_value, KeyboardInterrupt) and self.signals:
                return None
            return previous(unraisable)
        return hook

    def __call__(self) -> bool:
        return self.signals > 0


class StopWatchdog:
    """Ends the process if it has not ended ``stop_grace`` s after a first SIGINT/SIGTERM
    (module docstring). ``exit_work_done(status)`` sets the deadline to ``CLEANUP_GRACE`` s
    from then, signal or not, and makes ``status`` the forced exit's status; a second signal
    moves it to ``SECOND_SIGNAL_GRACE`` s (the main thread's KeyboardInterrupt gets the
    first chance)."""

    SECOND_SIGNAL_GRACE = 2.0  # s
    CLEANUP_GRACE = 10.0  # s: destroying the node and shutting down rclpy
    GIL_BACKSTOP = 2.0  # s after the Python watchdog's deadline: faulthandler's C watchdog ends it

    def __init__(self, prog: str, stop_grace: float) -> None:
        self.prog, self.stop_grace = prog or os.path.basename(sys.argv[0]), stop_grace
        self.deadline: float | None = None  # monotonic s
        self.since: tuple[str, float] | None = None  # what the deadline counts from, and when
        self.status = 1  # of a forced exit before the exit work is done
        self._lock = threading.Lock()
        self._read, self._write = socket.socketpair()

    def start(self) -> StopWatchdog:
        self._write.setblocking(False)
        self._read.settimeout(0.5)
        signal.set_wakeup_fd(self._write.fileno(), warn_on_full_buffer=False)
        threading.Thread(target=self._watch, name="stop-watchdog", daemon=True).start()
        return self

    def exit_work_done(self, status: int) -> None:
        with self._lock:
            self.status = status
            self.since = self.since or ("the end of the run", time.monotonic())
            self.deadline = time.monotonic() + self.CLEANUP_GRACE
        self.backstop(self.CLEANUP_GRACE + self.GIL_BACKSTOP)

    @staticmethod
    def backstop(seconds: float) -> None:
        """In ``seconds``, whatever holds the GIL: every thread's stack to stderr and exit
        status 1 (faulthandler's C watchdog; a later call replaces an earlier one)."""
        faulthandler.dump_traceback_later(seconds, exit=True, file=sys.stderr)

    def _watch(self) -> None:
        while True:
            try:
                received = len(self._read.recv(64))
            except TimeoutError:
                received = 0
            except OSError:
                return
            now = time.monotonic()
            with self._lock:
                if received:
                    grace = self.stop_grace if self.deadline is None else self.SECOND_SIGNAL_GRACE
                    self.deadline = min(self.deadline or float("inf"), now + grace)
                    self.since = self.since or ("the stop signal", now)
                overdue = self.deadline is not None and now >= self.deadline
                status, since = self.status, self.since
            if overdue:
                self._force_exit(status, since)

    def _force_exit(self, status: int, since: tuple[str, float] | None) -> None:
        what, t0 = since or ("the stop", time.monotonic())
        print(f"{self.prog}: error: not ended {time.monotonic() - t0:.1f} s after {what}: leaving now "
              f"(exit status {status}); where each thread was:", file=sys.stderr, flush=True)
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        sys.stdout.flush()
        os._exit(status)


def spin_events(executor: Executor, node: Node, stop: Callable[[], bool],
                done: Callable[[Node], bool] | None = None) -> None:
    """Run callbacks until a stop request, shutdown or ``done(node)``.

    Parameters
    ----------
    executor : Executor
        The executor the node is in.
    node : Node
        The node.
    stop : callable
        True once a stop is requested.
    done : callable, optional
        True once the node's work is done.
    """
    while node.context.ok() and not stop() and not (done is not None and done(node)):
        executor.spin_once(timeout_sec=0.05)


def spin_taken(executor: Executor, node: Node, stop: Callable[[], bool], taken: TakenSubscription,
               handle: Callable[[bytes], None]) -> None:
    """Serve ``taken``'s messages before anything else, each to ``handle`` as it arrives (rcl's
    wait on that reader alone, no executor between), and the executor's other events (services,
    timers, other subscriptions) one after each message, more when none came. The
    EventsExecutor serves its events in order: 1,000 parameter requests queued at once held
    back the states behind them (fresh commands 1 point lower, 2026-12-24); here a state waits
    for one event at most.

    Parameters
    ----------
    executor : Executor
        The executor the node is in (its other entities).
    node : Node
        The node.
    stop : callable
        True once a stop is requested.
    taken : TakenSubscription
        The reader served first.
    handle : callable
        Takes each message's CDR.
    """
    while node.context.ok() and not stop():
        if taken.wait(TAKEN_WAIT):
            while (message := taken.take()) is not None:
                handle(message[0])
            executor.spin_once(timeout_sec=0.0)
        else:
            for _ in range(IDLE_EVENTS):
                executor.spin_once(timeout_sec=0.0)


def _ros_args_problem(argv: list[str], known: Callable[[], dict[str, type]] | None, node_name: str) -> str | None:
    """What is wrong with the ``--params-file`` and ``-p`` arguments, checked before rcl reads
    them (rcl's own reading accepts 0x10 as 16, a key twice, an alias bomb)."""
    types = known() if known is not None else None
    for i, arg in enumerate(argv):
        if arg == "--params-file":
            if i + 1 >= len(argv):
                return "--params-file needs a file"
            problem = params_file_problem(Path(argv[i + 1]), types, node_name)
            if problem:
                return problem
    return override_problem(argv, types)


def _help_if_asked(argv: list[str], help_text: Callable[[], str] | None) -> None:
    """``--help`` (or ``-h``) before ``--ros-args``: the help printed, exit 0, nothing touched."""
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if help_text is not None and ("--help" in own or "-h" in own):
        print(help_text())
        sys.exit(0)


def _init_rclpy(prog: str, argv: list[str], parameter_types: Callable[[], dict[str, type]] | None,
                node_name: str) -> None:
    """rclpy initialised with ``argv``, once its ``--params-file`` and ``-p`` are checked; a
    problem is one line and exit status 2."""
    problem = _ros_args_problem(argv, parameter_types, node_name)
    if problem is None:
        try:
            rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
        except RCLError as exc:
            problem = f"the ROS arguments could not be read: {str(exc).splitlines()[0]}"
    if problem is not None:
        print(f"{prog}: error: {problem}", file=sys.stderr)
        sys.exit(2)


def _clean_up(node: Node | None, executor: Executor | None, stop: StopRequest,
              on_exit: Callable[[Node, StopRequest], int] | None, status: int) -> int:
    """The node's last work (``on_exit``), then the node, the executor and rclpy shut down, in a
    bounded time; returns the exit status."""
    stop.urgent = False  # from here a first signal only asks; the cleanup below is bounded
    if stop.watchdog is not None:  # ... even when a C call keeps the GIL from the watchdog
        stop.watchdog.backstop(stop.watchdog.stop_grace + StopWatchdog.CLEANUP_GRACE + StopWatchdog.GIL_BACKSTOP)
    try:
        if node is not None and on_exit is not None:
            status = on_exit(node, stop) or status
        if stop.watchdog is not None:
            stop.watchdog.exit_work_done(status)
        if node is not None:
            if executor is not None:
                executor.remove_node(node)
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
    except KeyboardInterrupt:  # a second signal during the cleanup: leave now
        pass
    rclpy.try_shutdown()
    return status


def run_node(make: Callable[[], Node], prog: str, args: list[str] | None = None, *,
             done: Callable[[Node], bool] | None = None, on_exit: Callable[[Node, StopRequest], int] | None = None,
             config_errors: tuple[type[Exception], ...] = (ValueError,), loop: Loop | None = None,
             help_text: Callable[[], str] | None = None,
             parameter_types: Callable[[], dict[str, type]] | None = None, node_name: str = "",
             stop_grace: float = 10.0) -> None:
    """Create the node, spin it until a stop request, shutdown or ``done(node)`` (or run ``loop``),
    clean up, exit with ``on_exit(node, stop)`` (2 for a bad parameter). ``--help`` prints
    ``help_text()`` and exits 0, touching nothing; a stop still running ``stop_grace`` s after its
    signal is ended (``StopWatchdog``).

    Parameters
    ----------
    make : callable
        Makes the node (parameter errors are one line, exit 2).
    prog : str
        The executable's name.
    args : list of str, optional
        The arguments (default: ``sys.argv``).
    done : callable, optional
        True once the node's work is done.
    on_exit : callable, optional
        The node's last work after the loop; returns the exit status.
    config_errors : tuple of exception types, optional
        Raised by ``make``: reported as one line, exit 2.
    loop : callable, optional
        Runs the node instead of ``spin_events``.
    help_text : callable, optional
        What ``--help`` prints.
    parameter_types : callable, optional
        The node's parameters' types, for the checks of ``--params-file`` and ``-p``.
    node_name : str, optional
        The node's name: which sections of a parameter file apply.
    stop_grace : float, optional
        Seconds of wall time a stop may take (s).
    """
    stop = StopRequest().install(prog, stop_grace)
    argv = list(sys.argv if args is None else args)
    _help_if_asked(argv, help_text)
    status, node, executor = 0, None, None
    try:
        _init_rclpy(prog, argv, parameter_types, node_name)
        executor = EventsExecutor()
        node = make()
        executor.add_node(node)
        stop.urgent = False
        if loop is not None:
            loop(executor, node, stop)
        else:
            spin_events(executor, node, stop, done)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterException, ParameterError, *config_errors) as exc:  # type: ignore[misc]
        # a bad parameter (wrong type, out of its range, unknown value): one line, status 2
        print(f"{prog}: error: {exc}", file=sys.stderr)
        status = 2
    finally:
        status = _clean_up(node, executor, stop, on_exit, status)
    faulthandler.cancel_dump_traceback_later()
    sys.exit(status)
