"""The plant's peers by name: the one controller and the one road node it takes input from.

Each is a node name given as a parameter (``controller_node``, ``road_node``), resolved in
the plant's namespace. Messages carry their sender's fully qualified name (header.frame_id);
the plant takes commands and road chunks from the named peers only, whatever other nodes
publish on the same topics, and reports those others by name. Two nodes of one name (a
second controller started under the real one's name) are reported as a conflict: the
sender's name is all a message says of it here. A node that copies a peer's name and stamps
is stopped only by DDS security (SROS 2), which these wheels do not have.

Before the first step the plant also checks that its peers run what it runs: the road
node's speed and step, the controller's model, speed and design (the latched
``iwm/config`` each publishes); a disagreement stops the start, naming it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rclpy.node import Node

from iwm_runtime.node_names import named

__all__ = ["Peer", "agreement_problems"]


@dataclass
class Peer:
    """A named peer publishing on ``topic`` (and subscribed to ``listens``, for a controller)."""

    role: str  # "controller", "road node"
    name: str  # fully qualified
    topic: str  # what it publishes (resolved)
    listens: str = ""  # what it subscribes to (resolved), "" for none
    others: set[str] = field(default_factory=set)  # other publishers seen on ``topic``
    conflict: int = 0  # nodes of this name in the graph, when more than one

    def matched(self, node: Node) -> bool:
        """The peer publishes on its topic (and listens, for a controller).

        Parameters
        ----------
        node : Node
            The node that looks (the plant).

        Returns
        -------
        bool
            The peer is there.
        """
        if self.name not in named(node.get_publishers_info_by_topic(self.topic)):
            return False
        return not self.listens or self.name in named(node.get_subscriptions_info_by_topic(self.listens))

    def survey(self, node: Node) -> list[str]:
        """New findings since the last survey, each a line to log: other publishers on the
        topic, nodes sharing the peer's name.

        Parameters
        ----------
        node : Node
            The node that looks (the plant).

        Returns
        -------
        list of str
            The findings, each once.
        """
        lines = []
        others = named(node.get_publishers_info_by_topic(self.topic)) - {self.name}
        if others - self.others:
            lines.append(f"other publishers on {self.topic}: {', '.join(sorted(others))}; only {self.name} is "
                         f"taken (the {self.role} named by the plant's parameter)")
        self.others |= others
        namespace, _, base = self.name.rpartition("/")
        same = sum(1 for n, ns in node.get_node_names_and_namespaces()
                   if n == base and ns.rstrip("/") == namespace)
        if same > 1 and same != self.conflict:
            lines.append(f"{same} nodes are named {self.name}: each is taken as the {self.role}; stop the one "
                         "that should not run")
        self.conflict = same if same > 1 else 0
        return lines


def agreement_problems(own: dict[str, str], peers: dict[str, dict[str, str]],
                       keys: dict[str, tuple[str, ...]]) -> list[str]:
    """What the peers' configurations (node name -> entries) say differently from ``own``
    for the ``keys`` of each peer; a peer without a configuration yet says nothing.

    Parameters
    ----------
    own : dict of str to str
        The plant's configuration entries.
    peers : dict of str to dict of str to str
        Each peer's latched configuration, by node name.
    keys : dict of str to tuple of str
        Per peer, the entries that must agree.

    Returns
    -------
    list of str
        One line per disagreement (empty: they agree).
    """
    problems = []
    for peer, wanted in keys.items():
        theirs = peers.get(peer)
        if theirs is None:
            continue
        for key in wanted:
            if key in theirs and key in own and theirs[key] != own[key]:
                problems.append(f"{peer} runs {key} = {theirs[key]}, the plant {own[key]}")
    return problems
