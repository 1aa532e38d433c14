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
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable
from pathlib import Path
from types import FrameType

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from .params import ParameterError, override_problem, params_file_problem
from .rclpy_private import RCLError

__all__ = ["StopRequest", "run_node", "spin_events"]

Loop = Callable[[Executor, Node, "StopRequest"], None]


class StopRequest:
    """SIGINT and SIGTERM as a request to stop. While ``urgent`` (start-up), a signal raises
    KeyboardInterrupt where the process is; afterwards it only sets the request, and a
    second signal raises. Calling the object tells whether a stop was requested."""

    def __init__(self) -> None:
        self.signals = 0  # received so far
        self.urgent = True

    def install(self) -> StopRequest:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)
        return self

    def _handle(self, _signum: int, _frame: FrameType | None) -> None:
        self.signals += 1
        if self.urgent or self.signals > 1:
            raise KeyboardInterrupt

    def __call__(self) -> bool:
        return self.signals > 0


def spin_events(executor: Executor, node: Node, stop: Callable[[], bool],
                done: Callable[[Node], bool] | None = None) -> None:
    """Run callbacks until a stop request, shutdown or ``done(node)``."""
    while node.context.ok() and not stop() and not (done is not None and done(node)):
        executor.spin_once(timeout_sec=0.05)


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


def run_node(make: Callable[[], Node], prog: str, args: list[str] | None = None, *,
             done: Callable[[Node], bool] | None = None, on_exit: Callable[[Node, StopRequest], int] | None = None,
             config_errors: tuple[type[Exception], ...] = (ValueError,), loop: Loop | None = None,
             help_text: Callable[[], str] | None = None,
             parameter_types: Callable[[], dict[str, type]] | None = None, node_name: str = "") -> None:
    """Create the node, spin it until a stop request, shutdown or ``done(node)`` (or run
    ``loop(executor, node, stop)`` instead), clean up, exit with ``on_exit(node, stop)``
    (or 2 for a bad parameter). ``--help`` (before ``--ros-args``) prints ``help_text()``
    and exits 0, touching nothing. ``parameter_types()`` (name -> type) checks every
    ``--params-file`` section for ``node_name`` (and the wildcards) and every ``-p`` before
    rcl reads them."""
    stop = StopRequest().install()
    argv = list(sys.argv if args is None else args)
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if help_text is not None and ("--help" in own or "-h" in own):
        print(help_text())
        sys.exit(0)
    status = 0
    node = None
    executor = None
    try:
        problem = _ros_args_problem(argv, parameter_types, node_name)
        if problem is None:
            try:
                rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
            except RCLError as exc:
                problem = f"the ROS arguments could not be read: {str(exc).splitlines()[0]}"
        if problem is not None:
            print(f"{prog}: error: {problem}", file=sys.stderr)
            sys.exit(2)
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
        stop.urgent = False  # from here a first signal only asks; the cleanup below is bounded
        try:
            if node is not None:
                if on_exit is not None:
                    status = on_exit(node, stop) or status
                if executor is not None:
                    executor.remove_node(node)
                node.destroy_node()
            if executor is not None:
                executor.shutdown()
        except KeyboardInterrupt:  # a second signal during the cleanup: leave now
            pass
        rclpy.try_shutdown()
    sys.exit(status)
