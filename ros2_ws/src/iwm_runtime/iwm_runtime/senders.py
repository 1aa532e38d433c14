"""Who sent a message that carries no name: a stamped message's frame id names its sender,
but a rogue may leave it empty; the graph's discovery still knows which nodes publish the
topic, so the refusal names those (besides the bound peer)."""

from __future__ import annotations

from rclpy.node import Node

__all__ = ["unnamed_sender"]


def unnamed_sender(node: Node, topic: str, bound: str) -> str:
    """How to name the sender of messages without a frame id on ``topic``.

    Parameters
    ----------
    node : Node
        A node that sees the graph.
    topic : str
        The topic (resolved name).
    bound : str
        The bound peer's fully qualified name (not a suspect: it names itself).

    Returns
    -------
    str
        ``(no frame id: /a, /b)``: the topic's other publishers' nodes; ``(no frame id)`` when
        discovery knows none.
    """
    others = sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in node.get_publishers_info_by_topic(topic)}
                    - {bound})
    return f"(no frame id: {', '.join(others)})" if others else "(no frame id)"
