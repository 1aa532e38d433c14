"""A live view of a run in Foxglove: the recorder (or replay) serves the graph's streams over
Foxglove's websocket protocol with ``foxglove-sdk``, as named series with their units.

Open Foxglove, connect to ``ws://localhost:PORT`` ("Foxglove WebSocket"), and import the
layout ``share/iwm_bag/config/foxglove_layout.json``: it plots every series below. A client
of either of the protocol's names connects (``foxglove.sdk.v1``, what the SDK serves, and
``foxglove.websocket.v1``, older Foxglove and Lichtblick): ``foxglove_relay``.

What is served (JSON channels; ``t_s`` is the sim time of the step, s):

- ``/iwm/live/outputs``: SMA_m_s2, TD_mm, SD_mm, MGD_um (the paper's four indices);
- ``/iwm/live/dampers``: c_<damper>_Ns_m (coefficient applied), F_<damper>_N (force),
  command_age_steps, fail_safe (1/0), lateness_ms (the loop's start past its deadline);
- ``/iwm/live/command``: c_<damper>_Ns_m as the controller commanded them;
- a full car's (``model:=full_car``), beside them: ``/iwm/live/car`` (each corner's
  <corner>_SMA_m_s2, _TD_mm, _SD_mm, _MGD_um; the body's heave_acc_m_s2, pitch_acc_rad_s2,
  roll_acc_rad_s2; seat_acc_m_s2), ``/iwm/live/car_dampers`` and ``/iwm/live/car_command``
  (each damper as c_<corner>_<damper>_Ns_m ...); the layout
  ``share/iwm_bag/config/foxglove_layout_car.json`` plots them;
- the graph's own ROS topics, as recorded (CDR, each with its ``ros2msg`` schema, so the panels a
  user built for ROS messages read them): ``iwm/state`` and ``iwm/damper_command`` decimated
  to ``rate`` like the rest, ``iwm/outputs`` and ``iwm/applied`` (batches of steps, 100 Hz)
  and ``/diagnostics`` whole, under the names they were recorded under (``/fl/iwm/state``).

Why decimated: a plot reads well at ``rate`` (default 100 Hz of sim time per stream), and the
recorder is the graph's soft spot under load. The commands (1 kHz) are decoded only when
due; the outputs and applied batches (``record_every`` steps each) are decoded whole and
their due points served. The decimation is by sim time, so every served sample is a whole
step's. Each stream is read by offsets in its layout (``iwm_msgs_py.wire``), learnt from its
first message: a served message cost the recorder 87 us with rclpy's deserialisation, the
60 us of it gone. A bag of an older graph (a JointState a step) is served alike.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from functools import lru_cache
from typing import Any

from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from iwm_bag.decode import step_records
from iwm_core.errors import ConfigError
from iwm_core.physics.car import BODY_MODES, CORNERS
from iwm_core.physics.models import OUTPUT_DISPLAY
from iwm_msgs_py.cdr import stamp_ns
from iwm_msgs_py.graph import (
    ALL_TOPICS,
    BATCH_TYPE,
    OUTPUT_NAMES,
    TOPIC_APPLIED,
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_OUTPUTS,
    TOPIC_STATE,
    timing_entries_start,
)
from iwm_msgs_py.wire import ARRAY_FIELDS, POINT_ARRAY, JointStateWire, TrajectoryWire
from iwm_runtime.process import thread_ids

__all__ = ["CAR_CHANNELS", "CHANNELS", "LiveView", "channel_fields"]

DAMPERS = ("suspension", "absorber")  # the DVA's; a traditional model serves the first only
CAR_DAMPERS = tuple(f"{c}_{d}" for c in CORNERS for d in DAMPERS)  # a full car's, as fields name them
# output -> the field serving it, in the unit the plots draw it in (models.OUTPUT_DISPLAY)
_OUTPUT_FIELDS = {"SMA": "SMA_m_s2", "TD": "TD_mm", "SD": "SD_mm", "MGD": "MGD_um"}


def _dampers_fields(dampers: tuple[str, ...]) -> dict[str, tuple[str, str]]:
    """The applied dampers' channel of a model's dampers: coefficients, forces, the step's timing."""
    return {"t_s": ("s", "sim time of the step"),
            **{f"c_{d}_Ns_m": ("N s/m", f"{d} damper: coefficient applied") for d in dampers},
            **{f"F_{d}_N": ("N", f"{d} damper: force") for d in dampers},
            "command_age_steps": ("steps", "age of the command applied (1: the answer to the state before)"),
            "fail_safe": ("1/0", "the passive coefficients replaced the command"),
            "lateness_ms": ("ms", "the loop's start past the step's deadline")}


def _command_fields(dampers: tuple[str, ...]) -> dict[str, tuple[str, str]]:
    """The commands' channel of a model's dampers."""
    return {"t_s": ("s", "sim time of the state answered"),
            **{f"c_{d}_Ns_m": ("N s/m", f"{d} damper: coefficient commanded") for d in dampers}}


# channel -> {field: (unit, meaning)}; the layout file plots "<channel>.<field>"
CHANNELS: dict[str, dict[str, tuple[str, str]]] = {
    "/iwm/live/outputs": {
        "t_s": ("s", "sim time of the step"),
        **{_OUTPUT_FIELDS[k]: (unit, long) for k, (long, _, unit) in OUTPUT_DISPLAY.items()},
    },
    "/iwm/live/dampers": _dampers_fields(DAMPERS),
    "/iwm/live/command": _command_fields(DAMPERS),
    "/iwm/live/car": {
        "t_s": ("s", "sim time of the step"),
        **{f"{c}_{_OUTPUT_FIELDS[k]}": (unit, f"{c} corner: {long}") for c in CORNERS
           for k, (long, _, unit) in OUTPUT_DISPLAY.items()},
        **{f"{m}_acc_{'m_s2' if m == 'heave' else 'rad_s2'}": ("m/s²" if m == "heave" else "rad/s²",
                                                              f"the body's {m} acceleration") for m in BODY_MODES},
        "seat_acc_m_s2": ("m/s²", "the driver's seat's vertical acceleration"),
    },
    "/iwm/live/car_dampers": _dampers_fields(CAR_DAMPERS),
    "/iwm/live/car_command": _command_fields(CAR_DAMPERS),
}
# a full car's streams go to channels of their own (their fields are the car's)
CAR_CHANNELS = {"/iwm/live/outputs": "/iwm/live/car", "/iwm/live/dampers": "/iwm/live/car_dampers",
                "/iwm/live/command": "/iwm/live/car_command"}
_CAR_UNITS = {"heave_acc": "m_s2", "pitch_acc": "rad_s2", "roll_acc": "rad_s2", "seat_acc": "m_s2"}


def channel_fields() -> set[str]:
    """Every ``<channel>.<field>`` served: what a layout may plot."""
    return {f"{channel}.{name}" for channel, fields in CHANNELS.items() for name in fields}


def _schema(channel: str) -> dict[str, Any]:
    return {"type": "object", "title": channel,
            "properties": {name: {"type": "number", "description": f"{meaning} ({unit})"}
                           for name, (unit, meaning) in CHANNELS[channel].items()}}


# a message as the converters read it: its names, and its array fields by name
Fields = tuple[tuple[str, ...], dict[str, Any]]


def _is_car(msg: Fields) -> bool:
    """A full car's message: its names are a corner's (``fl.SMA``, ``fl.suspension``)."""
    return bool(msg[0]) and "." in msg[0][0]


def _outputs(msg: Fields) -> dict[str, float]:
    names, arrays = msg
    named = dict(zip(names, arrays["position"]))
    if _is_car(msg):
        out = {f"{c}_{_OUTPUT_FIELDS[k]}": float(named[f"{c}.{k}"]) * OUTPUT_DISPLAY[k][1] for c in CORNERS
               for k in OUTPUT_NAMES}
        return out | {f"{k}_{unit}": float(named[k]) for k, unit in _CAR_UNITS.items()}
    return {_OUTPUT_FIELDS[k]: float(named[k]) * OUTPUT_DISPLAY[k][1] for k in OUTPUT_NAMES}


def _dampers(msg: Fields) -> dict[str, float]:
    names, arrays = msg
    first = timing_entries_start(names)
    position, effort = arrays["position"], arrays["effort"]
    out: dict[str, float] = {}
    for i, damper in enumerate(names[:first]):
        damper = damper.replace(".", "_")  # a full car's fl.suspension: a field name without a path's dot
        out[f"c_{damper}_Ns_m"] = float(position[i])
        out[f"F_{damper}_N"] = float(effort[i])
    timing = {n: float(position[first + j]) for j, n in enumerate(names[first:])}
    out.update(command_age_steps=timing["command_age"], fail_safe=timing["fail_safe"],
               lateness_ms=timing["lateness"] * 1e3)
    return out


def _command(msg: Fields) -> dict[str, float]:
    names, arrays = msg
    return {f"c_{d.replace('.', '_')}_Ns_m": float(c) for d, c in zip(names, arrays["effort"])}


_SERVED: dict[str, tuple[str, Callable[[Fields], dict[str, float]]]] = {
    TOPIC_OUTPUTS: ("/iwm/live/outputs", _outputs), TOPIC_APPLIED: ("/iwm/live/dampers", _dampers),
    TOPIC_COMMAND: ("/iwm/live/command", _command)}


def _batch_layout_of(msg: JointTrajectory) -> TrajectoryWire | None:
    """The fixed layout of a batched stream, learnt from its first message (None: one point
    only, so no step to learn, or arrays not one value per name)."""
    names, points = tuple(msg.joint_names), msg.points
    if not names or len(points) < 2:
        return None
    lengths = {f: len(getattr(points[0], a)) for f, a in POINT_ARRAY.items()}
    step = points[1].time_from_start
    dt_ns = step.sec * 1_000_000_000 + step.nanosec
    if any(n not in (0, len(names)) for n in lengths.values()) or dt_ns <= 0:
        return None
    try:
        return TrajectoryWire(names, tuple(f for f, n in lengths.items() if n), dt_ns, msg.header.frame_id)
    except (ValueError, RuntimeError):
        return None


def _layout_of(msg: JointState) -> JointStateWire | None:
    """The fixed layout of a stream, learnt from its first message (None: not one the wire
    decoder reads, e.g. an array field neither empty nor one value per name)."""
    names = tuple(msg.name)
    lengths = {f: len(getattr(msg, f)) for f in ARRAY_FIELDS}
    if not names or any(n not in (0, len(names)) for n in lengths.values()):
        return None
    try:
        return JointStateWire(names, tuple(f for f, n in lengths.items() if n), msg.header.frame_id)
    except (ValueError, RuntimeError):
        return None


# the graph's ROS topics served as they are (CDR with their schemas): topic -> decimated to ``rate``
RAW_TOPICS = {TOPIC_STATE: True, TOPIC_COMMAND: True, TOPIC_OUTPUTS: False, TOPIC_APPLIED: False,
              TOPIC_DIAGNOSTICS: False}


@lru_cache(maxsize=64)
def _raw_topic(topic: str) -> str | None:
    """The graph's name of ``topic`` when it is served as it is (``RAW_TOPICS``), else None."""
    return next((k for k in RAW_TOPICS if topic == k or topic.lstrip("/") == k or topic.endswith("/" + k)), None)


@lru_cache(maxsize=16)
def _ros_schema(msgtype: str) -> tuple[str, bytes]:
    """A message type's ``ros2msg`` definition (its dependencies appended, as rosbag2 writes it)."""
    from rosbags.typesys import Stores, get_typestore

    text, _ = get_typestore(Stores.ROS2_JAZZY).generate_msgdef(msgtype, ros_version=2)
    return msgtype, text.encode()


@lru_cache(maxsize=64)
def _served_topic(topic: str) -> str | None:
    """The graph's relative name of ``topic`` (relative, or as a bag names it: ``/fl/iwm/outputs``)
    when it is served; None when it is not."""
    return next((k for k in _SERVED if topic.lstrip("/") == k or topic.endswith("/" + k)), None)


class LiveView:
    """A Foxglove websocket server on ``host:port`` (port 0: a free one, see ``port``) fed with
    the graph's raw messages through ``offer``; each stream decimated to ``rate`` Hz of sim time.
    ConfigError naming the port when it cannot serve (the port taken)."""

    def __init__(self, port: int, host: str = "127.0.0.1", rate: float = 100.0, name: str = "iwm graph") -> None:
        import foxglove  # only when a live view is asked for: the recorder starts without it

        subscribed = self.subscribed = threading.Event()  # a client subscribed to a channel

        class Listener(foxglove.ServerListener):  # type: ignore[misc]
            def on_subscribe(self, client: Any, channel: Any) -> None:
                subscribed.set()

        self._context = foxglove.Context()
        before = set(thread_ids())
        try:  # the SDK's server on a loopback port of its own; clients connect through the relay
            self._server = foxglove.start_server(name=name, host="127.0.0.1", port=0, context=self._context,
                                                 server_listener=Listener())
        except (OSError, RuntimeError) as exc:
            raise ConfigError(f"foxglove = {port}: no live view ({exc})") from None
        from .foxglove_relay import FoxgloveRelay

        try:  # both of the protocol's names on the user's port (foxglove.sdk.v1, foxglove.websocket.v1)
            self._relay = FoxgloveRelay(host, port, int(self._server.port))
        except (OSError, RuntimeError) as exc:  # e.g. the port taken
            self._server.stop()
            raise ConfigError(f"foxglove = {port}: no live view on {host}:{port} ({exc})") from None
        # the server's and the relay's threads: to be left at normal scheduling (apply_process_settings)
        self.threads = frozenset(set(thread_ids()) - before)
        self._channels = {channel: foxglove.Channel(channel, schema=_schema(channel), message_encoding="json",
                                                    context=self._context) for channel in CHANNELS}
        self._period_ns = int(round(1e9 / rate))
        self._next_ns: dict[str, int] = {}
        self.refused = 0  # messages that would not decode (counted, never raised into the recorder)
        self._layouts: dict[str, JointStateWire | None] = {}  # per stream, learnt from its first message
        self._batch_layouts: dict[str, TrajectoryWire | None] = {}
        self._foxglove = foxglove
        self._raw_channels: dict[str, Any] = {}  # full topic name -> its CDR channel, made at its first message
        self._raw_next_ns: dict[str, int] = {}

    @property
    def port(self) -> int:
        """Where clients connect (the relay's port)."""
        return int(self._relay.port)

    def offer(self, topic: str, data: bytes, msgtype: str | None = None, full_name: str | None = None) -> None:
        """A raw CDR message of the graph's ``topic`` (relative, or as a bag names it:
        ``/fl/iwm/outputs``) of type ``msgtype`` (default the graph's: ``ALL_TOPICS``); each
        step it holds served when its sim stamp is due, and the message itself on its ROS
        channel (``full_name``: the topic's full name, default ``topic``).

        Parameters
        ----------
        topic : str
            The topic, relative or as the bag names it.
        data : bytes
            The message's CDR.
        msgtype : str, optional
            Its type (default: the graph's for ``topic``).
        full_name : str, optional
            The topic's name as recorded, for the raw channels.
        """
        self._offer_raw(topic, full_name or topic, data, msgtype)
        relative = _served_topic(topic)
        if relative is None:
            return
        channel, convert = _SERVED[relative]
        try:
            if (msgtype or ALL_TOPICS[relative]) == BATCH_TYPE:
                points = self._batch_points(relative, data)
            else:
                stamp = stamp_ns(data)
                if stamp < self._next_ns.get(relative, 0):
                    return  # decoded only when due
                points = [(stamp, self._fields(relative, data))]
            for stamp, fields in points:
                if stamp >= self._next_ns.get(relative, 0):
                    self._next_ns[relative] = stamp - stamp % self._period_ns + self._period_ns
                    target = CAR_CHANNELS[channel] if _is_car(fields) else channel
                    self._channels[target].log({"t_s": stamp * 1e-9, **convert(fields)})
        except (KeyError, IndexError, ValueError, TypeError, AttributeError):
            self.refused += 1

    def _offer_raw(self, topic: str, name: str, data: bytes, msgtype: str | None) -> None:
        """The message as it is, on its ROS channel (made at its first message)."""
        key = _raw_topic(topic)
        if key is None:
            return
        try:
            if RAW_TOPICS[key]:  # 1 kHz: served at ``rate`` by its sim stamp
                stamp = stamp_ns(data)
                if stamp < self._raw_next_ns.get(name, 0):
                    return
                self._raw_next_ns[name] = stamp - stamp % self._period_ns + self._period_ns
            channel = self._raw_channels.get(name)
            if channel is None:
                schema_name, definition = _ros_schema(msgtype or ALL_TOPICS[key])
                channel = self._raw_channels[name] = self._foxglove.Channel(
                    name if name.startswith("/") else f"/{name}", message_encoding="cdr", context=self._context,
                    schema=self._foxglove.Schema(name=schema_name, encoding="ros2msg", data=definition))
            channel.log(data)
        except (KeyError, IndexError, ValueError, TypeError, AttributeError):
            self.refused += 1

    def _fields(self, relative: str, data: bytes) -> Fields:
        """Names and arrays of a message: read by offsets in the stream's layout (a few us),
        rclpy's deserialisation (60 us here) only for a first message or another layout."""
        wire = self._layouts.get(relative)
        decoded = wire.decode(data) if wire is not None else None
        if wire is not None and decoded is not None:
            return wire.names, decoded.arrays
        msg = deserialize_message(data, JointState)
        self._layouts[relative] = _layout_of(msg)
        return tuple(msg.name), {f: getattr(msg, f) for f in ARRAY_FIELDS}

    def _batch_points(self, relative: str, data: bytes) -> list[tuple[int, Fields]]:
        """Each point of a batch as (stamp ns, fields), read like ``_fields``."""
        wire = self._batch_layouts.get(relative)
        decoded = wire.decode(data) if wire is not None else None
        if wire is not None and decoded is not None:
            return [(int(stamp), (wire.names, {f: a[i] for f, a in decoded.arrays.items()}))
                    for i, stamp in enumerate(decoded.stamps_ns)]
        msg = deserialize_message(data, JointTrajectory)
        self._batch_layouts[relative] = _batch_layout_of(msg)
        return [(stamp, (tuple(names), dict(zip(ARRAY_FIELDS, arrays))))
                for stamp, names, *arrays in step_records(msg, BATCH_TYPE)]

    def close(self, drain_s: float = 1.0) -> None:
        """Stop serving. With a client subscribed, first ``drain_s`` s for the server's threads
        to send what is queued: ``stop`` drops a client's queue, so the last samples of a replay
        were lost now and then (99 of 100 in a CI run).

        Parameters
        ----------
        drain_s : float, optional
            Seconds of wall time for the queues to drain (s).
        """
        if self.subscribed.is_set():
            time.sleep(drain_s)
        self._relay.close()
        self._server.stop()
