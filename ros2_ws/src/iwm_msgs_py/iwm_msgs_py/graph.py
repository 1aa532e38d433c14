"""The node graph's contract, without the middleware: the names both sides use.

The message package (``iwm_msgs_py.interfaces``: QoS, message mappings) and the bag tools
(``iwm_bag``: score, replay, recover, which run where ROS is not installed) import these
names from here; nothing is copied. Topic names are relative (``iwm/state`` is
``/fl/iwm/state`` under ``__ns:=/fl``), as are the sim time (``clock``: ``/clock`` in the root
namespace); diagnostics and parameter events are global, as ROS 2 tools expect them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from iwm_core.loop.policy import APPLIED_TIMING_ENTRIES  # after the dampers on iwm/applied: the policy's
from iwm_core.physics.models import OUTPUT_NAMES

__all__ = [
    "ALL_TOPICS",
    "APPLIED_TIMING_ENTRIES",
    "BATCHED_BEFORE",
    "BATCH_TYPE",
    "CONFIGURATION_SUFFIX",
    "CONTROLLER_REPORT",
    "FLOOD_PER_S",
    "NEXT_STEP_SUFFIX",
    "OUTPUT_NAMES",
    "RECORDING_REPORT",
    "ROAD_ENTRY",
    "ROAD_FRAME",
    "ROAD_REPORT",
    "TOPICS_RECORD",
    "TOPIC_APPLIED",
    "TOPIC_CLOCK",
    "TOPIC_COMMAND",
    "TOPIC_CONFIG",
    "TOPIC_DIAGNOSTICS",
    "TOPIC_OUTPUTS",
    "TOPIC_PARAMETER_EVENTS",
    "TOPIC_ROAD",
    "TOPIC_ROAD_AHEAD",
    "TOPIC_STATE",
    "WHOLE_RUN_REPORT",
    "WINDOW_REPORT",
    "final_report_finished",
    "graph_name",
    "timing_entries_start",
]

TOPIC_CLOCK = "clock"
TOPIC_STATE = "iwm/state"
TOPIC_OUTPUTS = "iwm/outputs"
TOPIC_COMMAND = "iwm/damper_command"
TOPIC_ROAD = "iwm/road_preview"
# what a look-ahead sensor sees of the road (beyond the paper): nav_msgs/Path strips of the
# sensed heights as they come into its window, for the preview law (recorded: 10 poses a
# strip at 100 Hz, what the law saw)
TOPIC_ROAD_AHEAD = "iwm/road_ahead"
TOPIC_APPLIED = "iwm/applied"
TOPIC_CONFIG = "iwm/config"
TOPIC_DIAGNOSTICS = "/diagnostics"
TOPIC_PARAMETER_EVENTS = "/parameter_events"
# the recorded per-step streams go as batches of steps, one point a step (a bag of an older
# graph, one JointState a step, still reads: BATCHED_BEFORE)
BATCH_TYPE = "trajectory_msgs/msg/JointTrajectory"
BATCHED_BEFORE = "sensor_msgs/msg/JointState"
ALL_TOPICS = {TOPIC_CLOCK: "rosgraph_msgs/msg/Clock", TOPIC_STATE: "sensor_msgs/msg/JointState",
              TOPIC_OUTPUTS: BATCH_TYPE, TOPIC_COMMAND: "sensor_msgs/msg/JointState",
              TOPIC_ROAD: "nav_msgs/msg/Path", TOPIC_ROAD_AHEAD: "nav_msgs/msg/Path", TOPIC_APPLIED: BATCH_TYPE,
              TOPIC_CONFIG: "diagnostic_msgs/msg/DiagnosticArray",
              TOPIC_DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
              TOPIC_PARAMETER_EVENTS: "rcl_interfaces/msg/ParameterEvent"}

# MCAP metadata record a recorder writes first: each topic's name in its namespace with no
# remapping (graph_name) -> the name it subscribed, so a reader finds remapped streams
TOPICS_RECORD = "topics"

ROAD_ENTRY = "road"  # the last entry of a state: the road height under the wheel
# a full-state law's command also names the next step's coefficients, entries "<damper>@next"
# after the dampers': what the plant applies when the next answer is late
NEXT_STEP_SUFFIX = "@next"
ROAD_FRAME = "road"  # frame_id of the road preview's poses

# the names of the statuses each node publishes, after its fully qualified name
CONFIGURATION_SUFFIX = ": configuration"  # on iwm/config
WHOLE_RUN_REPORT = ": timing (whole run)"  # the plant's, on /diagnostics
WINDOW_REPORT = ": timing (last report period)"
CONTROLLER_REPORT = ": commands"
ROAD_REPORT = ": preview"
FLOOD_PER_S = 100.0  # refused messages a second from one sender: reported as a flood (plant and controller)
RECORDING_REPORT = ": recording"


def graph_name(namespace: str, topic: str) -> str:
    """A graph topic's full name under ``namespace`` with no remapping.

    Parameters
    ----------
    namespace : str
        The nodes' namespace (``/fl``; ``/`` or "" for the root).
    topic : str
        One of the graph's topic names (relative, or global like ``/diagnostics``).

    Returns
    -------
    str
        E.g. ``/fl/iwm/outputs``; a global name as it is.
    """
    return topic if topic.startswith("/") else f"{namespace.rstrip('/')}/{topic}"


def timing_entries_start(names: Sequence[str]) -> int:
    """Where the dampers end and the timing entries begin in an iwm/applied message's names
    (``len(names)`` when it has none): the entries are found by name, not by count.

    Parameters
    ----------
    names : sequence of str
        The message's ``name`` field.

    Returns
    -------
    int
        The index of the first of ``APPLIED_TIMING_ENTRIES`` there.
    """
    return next((i for i, name in enumerate(names) if name in APPLIED_TIMING_ENTRIES), len(names))


def final_report_finished(report: Mapping[str, str] | None) -> bool | None:
    """What the plant's whole-run report (``WHOLE_RUN_REPORT``) says of the run's end.

    Parameters
    ----------
    report : mapping of str to str, optional
        The report's values, as the last one received or recorded.

    Returns
    -------
    bool or None
        Its ``finished``; None when there is no report, or when it is one made while the run
        went on (``final`` False: the final one was lost or not yet sent).
    """
    if report is None or report.get("final") == "False":
        return None
    return report.get("finished") == "True"
