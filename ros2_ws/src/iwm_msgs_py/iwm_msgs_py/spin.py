"""One way to run a node process: EventsExecutor spun from the main thread.

Measured here (see README): the EventsExecutor's state-to-command round trip is the
shortest, but only when spun from the main thread with ``spin_once``; ``spin()`` in a
background thread ran no callbacks. Jazzy shutdown idiom: KeyboardInterrupt or
ExternalShutdownException end the loop, ``finally`` destroys the node and shuts down.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from .params import ParameterError

__all__ = ["run_node", "spin_events"]


def spin_events(executor: Executor, node: Node, done: Callable[[Node], bool] | None = None) -> None:
    """Run callbacks until shutdown or ``done(node)``."""
    while node.context.ok() and not (done is not None and done(node)):
        executor.spin_once(timeout_sec=0.1)


MAX_PARAMS_FILE_BYTES = 1 << 20


def _ros_args_problem(argv: list[str]) -> str | None:
    """What is wrong with the ``--params-file`` arguments, checked before rcl reads them."""
    for i, arg in enumerate(argv):
        if arg == "--params-file":
            if i + 1 >= len(argv):
                return "--params-file needs a file"
            path = Path(argv[i + 1])
            if not path.is_file():
                return f"--params-file {path}: {'is not a regular file' if path.exists() else 'does not exist'}"
            if path.stat().st_size > MAX_PARAMS_FILE_BYTES:
                return f"--params-file {path}: larger than {MAX_PARAMS_FILE_BYTES} bytes"
    return None


def run_node(make: Callable[[], Node], prog: str, args: list[str] | None = None,
             done: Callable[[Node], bool] | None = None, on_exit: Callable[[Node], int] | None = None,
             config_errors: tuple[type[Exception], ...] = (ValueError,),
             loop: Callable[[Executor, Node], None] | None = None, help_text: str | None = None) -> None:
    """Create the node, spin it until shutdown (or ``done(node)``) or run ``loop(executor,
    node)`` instead, clean up, exit with ``on_exit(node)`` (or 2 for a bad parameter).
    ``--help`` (before ``--ros-args``) prints ``help_text`` and exits 0, touching nothing."""
    argv = list(sys.argv if args is None else args)
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if help_text is not None and ("--help" in own or "-h" in own):
        print(help_text)
        sys.exit(0)
    problem = _ros_args_problem(argv)
    if problem is None:
        try:
            rclpy.init(args=argv)
        except RCLError as exc:
            problem = f"the ROS arguments could not be read: {str(exc).splitlines()[0]}"
    if problem is not None:
        print(f"{prog}: error: {problem}", file=sys.stderr)
        sys.exit(2)
    node = None
    status = 0
    executor = EventsExecutor()
    try:
        node = make()
        executor.add_node(node)
        if loop is not None:
            loop(executor, node)
        else:
            spin_events(executor, node, done)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterException, ParameterError, *config_errors) as exc:  # type: ignore[misc]
        # a bad parameter (wrong type, out of its range, unknown value): one line, status 2
        print(f"{prog}: error: {exc}", file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            if on_exit is not None:
                status = on_exit(node) or status
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    sys.exit(status)
