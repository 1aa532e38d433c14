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
"""

from __future__ import annotations

from typing import Any

from rclpy._rclpy_pybind11 import InvalidHandle, RCLError
from rclpy.node import Node

__all__ = ["InvalidHandle", "RCLError", "declared_names", "overrides"]


def overrides(node: Node) -> dict[str, Any]:
    """The node's parameter overrides, by name (rclpy ``Parameter`` values)."""
    found: dict[str, Any] = getattr(node, "_parameter_overrides", {})
    return found


def declared_names(node: Node) -> list[str]:
    """The names of the parameters the node declared, sorted."""
    return sorted(getattr(node, "_parameters", {}))
