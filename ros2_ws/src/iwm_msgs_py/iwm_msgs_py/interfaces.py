"""Topic names, QoS profiles and the message mappings of the IWM graph, in one place.

Standard message types only (custom .msg packages do not build against the PyPI wheels),
each stamped and self-describing through named entries:

Topic names below are those of a graph without a namespace; under ``__ns:=/fl`` the iwm/
ones become /fl/iwm/...

- /clock (rosgraph_msgs/Clock): sim time, owned by the plant (every ``clock_every`` steps).
  A relative name: under ``__ns:=/fl`` it is /fl/clock, so two graphs side by side keep
  separate time (a node under /fl on ``use_sim_time`` takes ``-r /clock:=/fl/clock``).
- /iwm/state (sensor_msgs/JointState): name = bodies + "road"; position = x (m);
  velocity = v (m/s); stamp = sim time of the state; frame_id = the plant's fully
  qualified node name (a controller answers only the plant it is bound to).
- /iwm/outputs (trajectory_msgs/JointTrajectory), a batch of ``record_every`` steps:
  joint_names = SMA, TD, SD, MGD; points[i]: one step, positions = value (m/s^2, m, m, m),
  time_from_start = i dt; header stamp = sim time of the batch's first step, frame_id = the
  plant's fully qualified node name. Batched because the graph's cost is per message
  (rclpy's take and dispatch), not per byte: 2 of the 4 messages a step.
- /iwm/damper_command (sensor_msgs/JointState): name = dampers; stamp = that of the state
  it answers; frame_id = the sending controller's fully qualified node name (the plant
  accepts only the one it is bound to). Its fields say what it commands:
  semi-active dampers: effort = damping coefficient (N s/m), position empty;
  force actuation: position = the passive damper's coefficient (N s/m), effort = the
  actuator's force (N). A plant refuses a command of the other kind, naming both.
- /iwm/road_preview (nav_msgs/Path): header.frame_id = the road node's fully qualified
  name (the plant takes its road from the one it is bound to); poses[k]: frame "road",
  stamp = sample time, position.x = distance travelled (m), position.z = road height (m).
- /iwm/applied (trajectory_msgs/JointTrajectory), batched like the outputs, a point per
  step: joint_names = dampers, then "command_age", "fail_safe", "lateness"; for a damper,
  positions = the coefficient applied
  (after clipping and the fail-safe, N s/m), velocity = its relative velocity (m/s),
  effort = its force (N, limited to f_max); for the three timing entries, positions = the
  age of the command applied (steps; 99 before any), 1.0 when the fail-safe applied the
  passive coefficients, the step's lateness against its deadline (s, 0 in lockstep).
  Point i is the step of the outputs' point i of the same stamp.
- /iwm/config (diagnostic_msgs/DiagnosticArray), latched, once per node and after each
  parameter change: the node's resolved parameters and derived values
  (``configuration.py``).
- /diagnostics (diagnostic_msgs/DiagnosticArray): each node's status at about 1 Hz (the
  plant's loop timing, the controller's and road node's counters), named by the node's
  fully qualified name.
- /parameter_events (rcl_interfaces/ParameterEvent): published by every node on a
  parameter change (the controller's law and gains at run time), recorded like the rest.

The 1 kHz topics and the batches are published as pre-serialised bytes of exactly these
messages (``wire.JointStateWire``, ``wire.TrajectoryWire``; the ``*_wire`` factories below
give each topic's layout).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from iwm_core.control.law_ids import FORCE, SEMI_ACTIVE
from iwm_msgs_py.graph import (  # the contract's names, one source for the message package and the bag tools
    APPLIED_TIMING_ENTRIES,
    NEXT_STEP_SUFFIX,
    OUTPUT_NAMES,
    ROAD_ENTRY,
    ROAD_FRAME,
    TOPIC_COMMAND,
    TOPIC_CONFIG,
    TOPIC_ROAD,
    TOPIC_ROAD_AHEAD,
    TOPIC_STATE,
)

from .wire import JointStateWire, PathWire, TrajectoryWire

__all__ = [
    "CONFIG_QOS",
    "CONTROL_QOS",
    "DIAGNOSTICS_QOS",
    "POLLED_CONTROL_QOS",
    "RECORD_DEPTH",
    "RECORD_QOS",
    "ROAD_QOS",
    "STREAM_DEPTH",
    "STREAM_QOS",
    "DamperCommand",
    "PlantState",
    "RoadChunk",
    "applied_wire",
    "command_from_msg",
    "command_to_msg",
    "command_wire",
    "from_time",
    "message_class",
    "outputs_wire",
    "record_qos_for",
    "road_ahead_qos",
    "road_entries",
    "road_from_msg",
    "road_qos",
    "road_to_msg",
    "road_wire",
    "state_from_msg",
    "state_to_msg",
    "state_wire",
    "to_time",
]

# The plant's and controller's streams (state and commands at 1 kHz; outputs and applied in
# batches of record_every = 10 steps, 100 Hz; clock), publisher side: reliable, keeping
# STREAM_DEPTH samples. A reliable writer drops for a reader whatever falls out of its
# history, so the depth is what a reader (the recorder) may fall behind by without loss:
# 1 s of state and commands (about 250 kB each), 10 s of the batches (0.6 MB of outputs,
# 1.1 MB of applied records at most).
# Measured (benchmarks/realtime.py, 21 s runs, quiet and beside 8 busy processes and a disk
# writer, alternating): with 100 (0.1 s) one run in four lost 8-7,400 messages to a recorder
# starved for 0.5-0.6 s; with 1,000 none of four lost any and the fresh-command fraction was
# the same within the runs' spread. Deeper costs the loop: acknowledgements are processed
# over the whole history under the writer's lock (publishes over 1 ms: 1 in 16 s at depth
# 100, 22 at 1,000, 157 with KEEP_ALL, whose writes also block for 100 ms and then fail once
# 5,000 samples are unacknowledged). A gap all the same is seen by the recorder (the step
# grid) and reported. Volatile, as rosbag2 expects a stream: a latched (transient local)
# reader cannot match a volatile writer, so the recorder's readers are volatile to record
# every node. 2026-12-16, the main job beside 8 busy processes: with 1,000, 2 lossy runs of
# 10 (a recorder up to 1.9 s behind, reported); with 3,000, 1 of 5 all the same (the recorder
# starved for over 3 s): depth does not cure a starved recorder, it only costs the loop.
# Part of the cure was the heartbeat (config/fastdds.xml, with its figures): a sample lost on
# the way is asked for again only after the writer's next heartbeat, Fast DDS's 3 s by
# default, by when 1 s of history no longer holds it; the project's profile says 0.25 s.
# What it does not cure is a recorder left too little of the 2 cores to keep up (the graph
# at 189-194 % of them on this VM's slow hours, quiet or not): that loss is reported.
STREAM_DEPTH = 1000
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
# The control loop's own readers (controller: states; plant: commands): volatile (a restarted
# node must not act on an old history) and shallow: a late sample is worth less than the next
# one, and a backlog must not be answered one by one (measured: with 32, an in-process graph
# that fell behind answered 25-90 steps late for the rest of the run, 6 % fresh). Another
# node's samples share the 4 places; each is dropped by its sender's name for a few us.
CONTROL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=4, reliability=ReliabilityPolicy.RELIABLE)
# The plant's commands in real time, taken at each deadline: everything that came in the period
# is there (another node's flood as well as the answer), and only the newest answer is applied.
POLLED_CONTROL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=64, reliability=ReliabilityPolicy.RELIABLE)
# The recorder's readers: deep, so a burst or a stall of the recorder loses nothing.
RECORD_DEPTH = 10000
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
# Road preview: reliable and latched, so a late-joining plant gets the chunks already sent;
# the road node keeps its whole profile (road_qos(chunks)), readers take a burst of them.
ROAD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def road_qos(depth: int) -> QoSProfile:
    """The road publisher's QoS: latched, keeping ``depth`` chunks.

    Parameters
    ----------
    depth : int
        Chunks kept for late joiners (>= 1).

    Returns
    -------
    QoSProfile
        Reliable, transient local, keep last ``depth``.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(depth, 1), reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Configuration: latched, the last sample per node is the configuration in force.
CONFIG_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
# /diagnostics as the ROS 2 diagnostics tools publish it (reliable, volatile).
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE)


def message_class(msgtype: str) -> type:
    """The Python class of "pkg/msg/Name" (rosidl_runtime_py is not among the wheels).

    Parameters
    ----------
    msgtype : str
        A ROS 2 message type, ``pkg/msg/Name``.

    Returns
    -------
    type
        Its rclpy message class (the package imported on first use).
    """
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)  # type: ignore[no-any-return]


def record_qos_for(topic: str) -> QoSProfile:
    """The recorder's QoS for a topic: latched for the road and the configurations (to get
    what was sent before it started), deep for everything else.

    Parameters
    ----------
    topic : str
        The graph's topic, relative to the namespace (``TOPIC_*``).

    Returns
    -------
    QoSProfile
        The profile the recorder subscribes with.
    """
    return ROAD_QOS if topic in (TOPIC_ROAD, TOPIC_ROAD_AHEAD, TOPIC_CONFIG) else RECORD_QOS


def to_time(nanoseconds: int) -> Time:
    """A ``builtin_interfaces/Time`` of a stamp in ns.

    Parameters
    ----------
    nanoseconds : int
        The stamp (ns of sim time, >= 0).

    Returns
    -------
    Time
        Seconds and nanoseconds.
    """
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def from_time(stamp: Time) -> int:
    """A ``builtin_interfaces/Time`` as ns.

    Parameters
    ----------
    stamp : Time
        A message's stamp.

    Returns
    -------
    int
        The stamp in ns.
    """
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


@dataclass(frozen=True)
class PlantState:
    stamp_ns: int
    bodies: tuple[str, ...]
    positions: tuple[float, ...]  # m
    velocities: tuple[float, ...]  # m/s
    road_height: float  # m
    source: str = ""  # header.frame_id: the sending plant's fully qualified name


@dataclass(frozen=True)
class DamperCommand:
    stamp_ns: int  # the state this command answers
    dampers: tuple[str, ...]
    coefficients: tuple[float, ...]  # N s/m
    source: str = ""  # header.frame_id: the sending controller's fully qualified name
    forces: tuple[float, ...] | None = None  # N, the actuators' (force actuation); None: semi-active

    @property
    def actuation(self) -> str:
        return SEMI_ACTIVE if self.forces is None else FORCE


@dataclass(frozen=True)
class RoadChunk:
    first_step: int  # plant step index of the first sample
    times_ns: tuple[int, ...]
    distances: tuple[float, ...]  # m
    heights: tuple[float, ...]  # m
    source: str = ""  # the Path's header.frame_id: the sending road node's fully qualified name


def state_to_msg(state: PlantState) -> JointState:
    """The plant's state as the ``sensor_msgs/JointState`` of /iwm/state (positions in m, velocities in m/s,
    the road under each wheel last).

    Parameters
    ----------
    state : PlantState
        The state of step ``state.step``.

    Returns
    -------
    JointState
        The message, stamped with the step's sim time, ``frame_id`` the plant's name.
    """
    msg = JointState()
    msg.header.stamp = to_time(state.stamp_ns)
    msg.header.frame_id = state.source
    msg.name = [*state.bodies, ROAD_ENTRY]
    msg.position = [*map(float, state.positions), float(state.road_height)]
    msg.velocity = [*map(float, state.velocities), 0.0]
    return msg


def state_from_msg(msg: JointState) -> PlantState:
    """A /iwm/state message as the plant's state (the inverse of ``state_to_msg``).

    Parameters
    ----------
    msg : JointState
        The message.

    Returns
    -------
    PlantState
        Its stamp, bodies, positions (m), velocities (m/s), road height (m) and sender.
    """
    names = list(msg.name)
    if not names or names[-1] != ROAD_ENTRY or len(msg.position) != len(names) or len(msg.velocity) != len(names):
        raise ValueError(f"{TOPIC_STATE}: expected named bodies then '{ROAD_ENTRY}', got {names}")
    return PlantState(from_time(msg.header.stamp), tuple(names[:-1]), tuple(msg.position[:-1]),
                      tuple(msg.velocity[:-1]), float(msg.position[-1]), msg.header.frame_id)


def command_to_msg(command: DamperCommand, source: str = "") -> JointState:
    """A damper command as the ``sensor_msgs/JointState`` of /iwm/damper_command (coefficients in N s/m as ``effort``).

    Parameters
    ----------
    command : DamperCommand
        The answer to the state stamped ``command.stamp_ns``.
    source : str, optional
        The sender's fully qualified node name (``frame_id``).

    Returns
    -------
    JointState
        The message.
    """
    msg = JointState()
    msg.header.stamp = to_time(command.stamp_ns)
    msg.header.frame_id = source
    msg.name = list(command.dampers)
    if command.forces is None:
        msg.effort = [float(c) for c in command.coefficients]
    else:
        msg.position = [float(c) for c in command.coefficients]
        msg.effort = [float(f) for f in command.forces]
    return msg


def command_from_msg(msg: JointState) -> DamperCommand:
    """A /iwm/damper_command message as a damper command (the inverse of ``command_to_msg``).

    Parameters
    ----------
    msg : JointState
        The message.

    Returns
    -------
    DamperCommand
        Its stamp, dampers and coefficients (N s/m).
    """
    n = len(msg.name)
    stamp, names = from_time(msg.header.stamp), tuple(msg.name)
    if len(msg.effort) != n or len(msg.position) not in (0, n) or len(msg.velocity):
        raise ValueError(f"{TOPIC_COMMAND}: for {list(names)}, one effort per damper (and one position each for a "
                         f"force command, no velocity); got {len(msg.position)} positions, {len(msg.velocity)} "
                         f"velocities, {len(msg.effort)} efforts")
    if len(msg.position) == 0:
        return DamperCommand(stamp, names, tuple(float(c) for c in msg.effort), msg.header.frame_id)
    return DamperCommand(stamp, names, tuple(float(c) for c in msg.position), msg.header.frame_id,
                         tuple(float(f) for f in msg.effort))



def state_wire(bodies: tuple[str, ...], source: str = "", wheels: tuple[str, ...] = ()) -> JointStateWire:
    """The pre-serialised layout of /iwm/state for these bodies (see ``state_to_msg``);
    ``source`` names the plant that sends it, its fully qualified node name. After the bodies
    the road height under the wheel, ``road``; a full car's ``wheels`` each their own,
    ``road.<wheel>`` (``road_entries``).

    Parameters
    ----------
    bodies : tuple of str
        The model's bodies, in state order.
    source : str, optional
        The sending plant's fully qualified name (``frame_id``).
    wheels : tuple of str, optional
        A full car's wheels (one road entry each); empty: one road entry.

    Returns
    -------
    JointStateWire
        The layout; ``encode`` writes a step's state into it.
    """
    return JointStateWire((*bodies, *road_entries(wheels)), ("position", "velocity"), frame_id=source)


def road_entries(wheels: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The state's road entries: ``road`` for one wheel, ``road.<wheel>`` for each of several.

    Parameters
    ----------
    wheels : tuple of str, optional
        A full car's wheels; empty for the quarter car.

    Returns
    -------
    tuple of str
        The entries' names, in state order.
    """
    return tuple(f"{ROAD_ENTRY}.{w}" for w in wheels) if wheels else (ROAD_ENTRY,)


def command_wire(dampers: tuple[str, ...], source: str = "", actuation: str = SEMI_ACTIVE,
                 sequence: bool = False) -> JointStateWire:
    """The pre-serialised layout of /iwm/damper_command for these dampers.

    Parameters
    ----------
    dampers : tuple of str
        The damper names.
    source : str, default ""
        The header's frame_id: the sending controller's fully qualified node name.
    actuation : str, default semi-active
        The kind (semi-active: effort only; force: position and effort).
    sequence : bool, default False
        Semi-active only: the next step's coefficients too, as entries ``<damper>@next``
        (``NEXT_STEP_SUFFIX``) after the dampers, what a full-state law commands.

    Returns
    -------
    JointStateWire
        The layout.
    """
    if sequence:
        names = (*dampers, *(f"{d}{NEXT_STEP_SUFFIX}" for d in dampers))
        return JointStateWire(names, ("effort",), frame_id=source)
    return JointStateWire(dampers, ("effort",) if actuation == SEMI_ACTIVE else ("position", "effort"), frame_id=source)


def outputs_wire(dt_ns: int, source: str = "", names: tuple[str, ...] = OUTPUT_NAMES) -> TrajectoryWire:
    """The pre-serialised layout of /iwm/outputs (a full car's: ``car_output_names``).

    Parameters
    ----------
    dt_ns : int
        The plant's step (ns): the points' spacing in time.
    source : str, optional
        The sending plant's fully qualified name.
    names : tuple of str, optional
        The outputs' names (SMA, TD, SD, MGD for the quarter car).

    Returns
    -------
    TrajectoryWire
        The layout of a batch of steps.
    """
    return TrajectoryWire(names, ("position",), dt_ns, frame_id=source)


def applied_wire(dampers: tuple[str, ...], dt_ns: int, source: str = "") -> TrajectoryWire:
    """The pre-serialised layout of /iwm/applied for these dampers.

    Parameters
    ----------
    dampers : tuple of str
        The model's dampers (then the step's timing entries follow).
    dt_ns : int
        The plant's step (ns).
    source : str, optional
        The sending plant's fully qualified name.

    Returns
    -------
    TrajectoryWire
        The layout of a batch of steps.
    """
    return TrajectoryWire((*dampers, *APPLIED_TIMING_ENTRIES), ("position", "velocity", "effort"), dt_ns,
                          frame_id=source)


def road_ahead_qos(depth: int) -> QoSProfile:
    """The look-ahead sensor's strips: reliable and latched, ``depth`` of them kept (a
    controller that joins gets the window).

    Parameters
    ----------
    depth : int
        Strips kept (>= 1).

    Returns
    -------
    QoSProfile
        Reliable, transient local, keep last ``depth``.
    """
    return road_qos(depth)


def road_wire(source: str = "", wheel: str = "") -> PathWire:
    """The pre-serialised layout of /iwm/road_preview sent by the road node ``source`` (see
    ``road_to_msg``): the poses in frame ``road``, or for a full car's ``wheel`` (``fl`` ...) in
    ``road/<wheel>``, each wheel's road a chunk of its own.

    Parameters
    ----------
    source : str, optional
        The road node's fully qualified name (``frame_id`` of the Path).
    wheel : str, optional
        A full car's wheel (poses in frame ``road/<wheel>``); empty: frame ``road``.

    Returns
    -------
    PathWire
        The layout of a chunk.
    """
    return PathWire(f"{ROAD_FRAME}/{wheel}" if wheel else ROAD_FRAME, source=source)


def road_to_msg(chunk: RoadChunk, frame_id: str = ROAD_FRAME) -> Path:
    """A road chunk as the ``nav_msgs/Path`` of /iwm/road_preview: a pose per sample, x the distance along the
    road (m), z the height (m), stamped with its sim time.

    Parameters
    ----------
    chunk : RoadChunk
        The samples (times in ns, distances and heights in m).
    frame_id : str, optional
        The poses' frame (``road``, or ``road/<wheel>``).

    Returns
    -------
    Path
        The message.
    """
    msg = Path()
    msg.header.frame_id = chunk.source
    msg.header.stamp = to_time(chunk.times_ns[0])
    for t, s, z in zip(chunk.times_ns, chunk.distances, chunk.heights):
        pose = PoseStamped()
        pose.header.stamp = to_time(t)
        pose.header.frame_id = frame_id
        pose.pose.position.x = float(s)
        pose.pose.position.z = float(z)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def road_from_msg(msg: Path, dt_ns: int) -> RoadChunk:
    """Samples of a preview chunk; ``dt_ns`` (the plant step) turns stamps into step indices.

    Parameters
    ----------
    msg : Path
        A chunk of /iwm/road_preview.
    dt_ns : int
        The plant's step (ns).

    Returns
    -------
    RoadChunk
        Its samples.
    """
    if not msg.poses:
        raise ValueError(f"{TOPIC_ROAD}: empty chunk")
    times = tuple(from_time(p.header.stamp) for p in msg.poses)
    first = times[0] // dt_ns
    return RoadChunk(int(first), times, tuple(p.pose.position.x for p in msg.poses),
                     tuple(p.pose.position.z for p in msg.poses), msg.header.frame_id)
