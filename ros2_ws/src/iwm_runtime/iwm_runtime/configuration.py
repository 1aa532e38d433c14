"""Each node's resolved configuration, published once and latched on ``iwm/config``.

A bag then says what was run (road, seed, speed, law, gains, the design's values, every
parameter) in a standard message any ROS tool shows: a ``diagnostic_msgs/DiagnosticArray``
with one status named "<node>: configuration", its values the node's parameters by name,
then the derived values the node adds (``design.k_s``, ``gains.c_sky``, ...), each as the
text of a YAML scalar. The node publishes it again once an accepted parameter change is in
force (``publish`` after applying it), so the latched sample is the configuration in
force; the change itself is on /parameter_events.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.publisher import Publisher

from iwm_msgs_py.graph import CONFIGURATION_SUFFIX
from iwm_msgs_py.interfaces import CONFIG_QOS, TOPIC_CONFIG
from iwm_msgs_py.wire import encode_diagnostic_array

from .rclpy_private import declared_names

__all__ = ["CONFIGURATION_SUFFIX", "ConfigurationPublisher", "configurations_of", "scalar_text"]



def scalar_text(value: object) -> str:
    """A parameter value as YAML scalar text that reads back to the same value (floats by
    repr, booleans as true/false, lists in flow style).

    Parameters
    ----------
    value : object
        A parameter value (bool, int, float, str or a list of them).

    Returns
    -------
    str
        Its YAML scalar text.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(scalar_text(v) for v in value) + "]"
    if isinstance(value, str):
        return repr(value) if value == "" or value.strip() != value or ":" in value or "#" in value else value
    return str(value)


class ConfigurationPublisher:
    """Publishes ``node``'s parameters and ``derived()`` on ``iwm/config`` now; the node calls
    ``publish`` again once a change is in force (rclpy runs the post-set callbacks
    newest-first, so a callback of this class's own would publish before the node applied
    the change: one change behind)."""

    def __init__(self, node: Node, derived: Callable[[], Mapping[str, object]] = dict) -> None:
        self.node = node
        self.derived = derived
        self.publisher: Publisher = node.create_publisher(DiagnosticArray, TOPIC_CONFIG, CONFIG_QOS)
        self.publish()

    def entries(self) -> list[tuple[str, str]]:
        params = self.node.get_parameters(declared_names(self.node))
        values = [(p.name, scalar_text(p.value)) for p in params]
        return values + [(k, scalar_text(v)) for k, v in self.derived().items()]

    def publish(self) -> None:
        if not self.node.context.ok():
            return
        name = self.node.get_fully_qualified_name()
        status = (0, f"{name}{CONFIGURATION_SUFFIX}", "resolved parameters", name, self.entries())
        self.publisher.publish(encode_diagnostic_array(time.time_ns(), [status]))


def configurations_of(msg: DiagnosticArray) -> dict[str, dict[str, str]]:
    """Node (fully qualified name) -> its configuration entries, of an ``iwm/config`` message.

    Parameters
    ----------
    msg : DiagnosticArray
        A message of ``iwm/config``.

    Returns
    -------
    dict of str to dict of str to str
        Each node's entries, by node name.
    """
    return {s.hardware_id: {kv.key: kv.value for kv in s.values} for s in msg.status
            if s.name.endswith(CONFIGURATION_SUFFIX)}
