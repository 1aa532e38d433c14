"""One way to run a node process: EventsExecutor spun from the main thread.

Measured here (see README): the EventsExecutor's state-to-command round trip is the
shortest, but only when spun from the main thread with ``spin_once``; ``spin()`` in a
background thread ran no callbacks. Jazzy shutdown idiom: KeyboardInterrupt or
ExternalShutdownException end the loop, ``finally`` destroys the node and shuts down.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

__all__ = ["run_node", "spin_events"]


def spin_events(executor: Executor, node: Node, done: Callable[[Node], bool] | None = None) -> None:
    """Run callbacks until shutdown or ``done(node)``."""
    while node.context.ok() and not (done is not None and done(node)):
        executor.spin_once(timeout_sec=0.1)


def run_node(make: Callable[[], Node], prog: str, args: list[str] | None = None,
             done: Callable[[Node], bool] | None = None, on_exit: Callable[[Node], int] | None = None,
             config_errors: tuple[type[Exception], ...] = (ValueError,),
             loop: Callable[[Executor, Node], None] | None = None) -> None:
    """Create the node, spin it until shutdown (or ``done(node)``) or run ``loop(executor,
    node)`` instead, clean up, exit with ``on_exit(node)`` (or 2 for a bad parameter)."""
    rclpy.init(args=args)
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
    except (ParameterException, *config_errors) as exc:  # type: ignore[misc]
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
