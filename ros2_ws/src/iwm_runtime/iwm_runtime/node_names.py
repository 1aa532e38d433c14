"""Node names as the graph's nodes compare them: a peer's name resolved in a namespace, the
fully qualified names of a topic's endpoints, whether a name is a namespace's own, and who
sent a message that carries no name (a stamped message's frame id names its sender, but a
rogue may leave it empty; discovery still knows which nodes publish the topic)."""

from __future__ import annotations

from rclpy.node import Node
from rclpy.topic_endpoint_info import TopicEndpointInfo

__all__ = ["in_namespace", "named", "qualified_name", "unnamed_sender"]


def qualified_name(node: Node, name: str) -> str:
    """``name`` resolved in ``node``'s namespace (an absolute name stays as it is).

    Parameters
    ----------
    node : Node
        The node whose namespace resolves ``name``.
    name : str
        A node name, relative or absolute.

    Returns
    -------
    str
        The fully qualified name.
    """
    if name.startswith("/"):
        return name
    namespace = node.get_namespace().rstrip("/")
    return f"{namespace}/{name}"


def named(endpoints: list[TopicEndpointInfo]) -> set[str]:
    """Fully qualified node names of ``endpoints``; an endpoint discovered before its node's
    name ("_NODE_NAME_UNKNOWN_") is left out until the name is known.

    Parameters
    ----------
    endpoints : list of TopicEndpointInfo
        A topic's publishers or subscriptions, as discovery gives them.

    Returns
    -------
    set of str
        Their nodes' names.
    """
    return {f"{e.node_namespace.rstrip('/')}/{e.node_name}" for e in endpoints
            if "_UNKNOWN_" not in e.node_name and "_UNKNOWN_" not in e.node_namespace}


def in_namespace(name: str, namespace: str) -> bool:
    """A fully qualified node name ``name`` is a node of ``namespace`` itself (not of one below it).

    Parameters
    ----------
    name : str
        A fully qualified node name.
    namespace : str
        A namespace (``/`` or ``/fl``, with or without the trailing slash).

    Returns
    -------
    bool
        It is.
    """
    return name.rsplit("/", 1)[0] == namespace.rstrip("/")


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
    others = sorted(named(node.get_publishers_info_by_topic(topic)) - {bound})
    return f"(no frame id: {', '.join(others)})" if others else "(no frame id)"
