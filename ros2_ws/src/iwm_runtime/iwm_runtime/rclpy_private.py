"""The two things of rclpy's that its public API does not offer in Jazzy, in one place.

- ``RCLError``: what ``rclpy.init`` raises for ROS arguments rcl cannot read; it lives in the
  private ``rclpy._rclpy_pybind11`` (there is no public alias in 7.1).
- ``InvalidHandle``: what a publisher of a destroyed node raises; the EventsExecutor may still
  deliver a message to such a node.
- ``overrides(node)``: the node's parameter overrides (command line and parameter files),
  kept by rclpy in ``Node._parameter_overrides`` with no accessor: the only way to refuse an
  override of a parameter the node does not declare (rclpy ignores those silently) and to
  take an integer for a declared double.
- ``declared_names(node)``: the names the node declared, in ``Node._parameters``.
- ``TakenSubscription``: a subscription no executor sees, taken from by hand in batches
  (``rclpy._rclpy_pybind11.Subscription``, what ``Node.create_subscription`` wraps): rclpy
  offers no subscription outside its executors. Measured (``benchmarks/take_speed.py``):
  a 1 kHz stream costs its reader's main thread ~50 us a message through the
  EventsExecutor (a wake-up and a callback each), ~12 us taken 10 at a time.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy._rclpy_pybind11 import InvalidHandle, RCLError
from rclpy._rclpy_pybind11 import Subscription as _Subscription
from rclpy._rclpy_pybind11 import WaitSet as _WaitSet
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.type_support import check_for_type_support

__all__ = ["InvalidHandle", "RCLError", "TakenSubscription", "declared_names", "overrides"]


def overrides(node: Node) -> dict[str, Any]:
    """The node's parameter overrides, by name (rclpy ``Parameter`` values).

    Parameters
    ----------
    node : Node
        The node.

    Returns
    -------
    dict of str to Parameter
        The overrides given on the command line or in a parameter file.
    """
    found: dict[str, Any] = getattr(node, "_parameter_overrides", {})
    return found


def declared_names(node: Node) -> list[str]:
    """The names of the parameters the node declared, sorted.

    Parameters
    ----------
    node : Node
        The node.

    Returns
    -------
    list of str
        The declared parameters' names.
    """
    return sorted(getattr(node, "_parameters", {}))


class TakenSubscription:
    """A raw subscription of ``node`` that no executor sees: messages wait in its reader's
    history (``qos``'s depth) until ``take`` takes them, one per call. Its name is expanded
    and remapped as any of the node's; ``destroy`` it before the node.

    Parameters
    ----------
    node : rclpy.node.Node
        The node it belongs to (its name, namespace and remappings).
    msg_type : type
        The message class (its type support is loaded here).
    topic : str
        The topic, relative or absolute.
    qos : rclpy.qos.QoSProfile
        Its QoS; the depth is what can wait between two takes.
    """

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile) -> None:
        check_for_type_support(msg_type)
        with node.handle:
            self.handle = _Subscription(node.handle, msg_type, topic, qos.get_c_qos_profile())
        self.msg_type = msg_type
        self.topic_name: str = self.handle.get_topic_name()
        self._wait_set: Any = None
        self._context = node.context

    def wait(self, timeout_s: float) -> bool:
        """Block until a message waits or ``timeout_s`` s passed (rcl's own wait on this
        subscription alone: no executor, no callback; the GIL released meanwhile).

        Parameters
        ----------
        timeout_s : float
            The longest wait (s).

        Returns
        -------
        bool
            A message waits.
        """
        if self._wait_set is None:
            context = self._context.handle
            if context is None:
                raise RuntimeError("TakenSubscription.wait: the node's context is shut down")
            with context:
                self._wait_set = _WaitSet(1, 0, 0, 0, 0, 0, context)
        ws = self._wait_set
        ws.clear_entities()
        ws.add_subscription(self.handle)
        ws.wait(max(0, int(timeout_s * 1e9)))
        return bool(ws.is_ready("subscription", 0))

    def take(self) -> tuple[bytes, int] | None:
        """The oldest message waiting, raw, and when its reader received it (ns, the system
        clock; now, when the middleware does not say); None when none waits."""
        taken = self.handle.take_message(self.msg_type, True)
        if taken is None:
            return None
        data, info = taken
        return data, int(info.get("received_timestamp") or time.time_ns())

    def get_publisher_count(self) -> int:
        """The publishers matched (as ``Subscription.get_publisher_count``)."""
        return int(self.handle.get_publisher_count())

    def destroy(self) -> None:
        """Ends the subscription (before its node is destroyed)."""
        if self._wait_set is not None:
            self._wait_set.destroy_when_not_in_use()
            self._wait_set = None
        self.handle.destroy_when_not_in_use()
