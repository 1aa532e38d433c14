"""The environment a graph is started in by the project's scripts, tests and benchmarks.

Every process of the graph uses the project's Fast DDS profile (``config/fastdds.xml``: a
3 s participant lease, so a process killed with -9 is dropped in 3 s, not 20) unless
``FASTRTPS_DEFAULT_PROFILES_FILE`` names the user's own; the node entry points set it
(``use_dds_profile``) before rclpy is loaded.

Discovery stays on this machine: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (Jazzy's way;
the deprecated ``ROS_LOCALHOST_ONLY`` warns twice per process and overrides the range, so it
is dropped) unless the user chose a range. The user's ``ROS_DOMAIN_ID`` is kept where given;
otherwise each graph gets a domain of its own within 1-101 (ROS documents 0-101 on Linux;
0, the default, is left to the user's own nodes), from the process id and a per-caller
offset, so that two graphs started one after the other, or two clones' test suites on one
machine, do not see each other's nodes (a killed process's endpoints linger for the DDS lease,
20 s).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

__all__ = ["CHOSEN", "DDS_PROFILE", "DOMAIN_IDS", "graph_environment", "use_dds_profile"]

DDS_PROFILE = Path(__file__).parent / "config" / "fastdds.xml"
PROFILE_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"

DOMAIN_IDS = range(1, 102)
CHOSEN = "IWM_DOMAIN_CHOSEN"  # set when the domain is ours, not the user's: the next graph may take another


def graph_environment(offset: int = 0, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """A copy of ``base`` (default: this process's environment) for starting a graph.

    Parameters
    ----------
    offset : int, optional
        Added to the ROS domain id (graphs side by side).
    base : mapping of str to str, optional
        The environment to start from (default: this process's).

    Returns
    -------
    dict of str to str
        The environment, the project's DDS profile in it.
    """
    env = dict(os.environ if base is None else base)
    env.setdefault(PROFILE_VARIABLE, str(DDS_PROFILE))
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if not env.get("ROS_DOMAIN_ID") or env.get(CHOSEN):
        env["ROS_DOMAIN_ID"] = str(DOMAIN_IDS[(os.getpid() * 7 + offset) % len(DOMAIN_IDS)])
        env[CHOSEN] = "1"
    return env


def use_dds_profile() -> None:
    """This process's DDS participants take the project's profile, unless the user named one
    (call before rclpy is imported)."""
    os.environ.setdefault(PROFILE_VARIABLE, str(DDS_PROFILE))
