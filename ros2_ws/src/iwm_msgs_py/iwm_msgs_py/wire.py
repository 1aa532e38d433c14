"""Pre-serialised messages of a fixed layout, for the 1 kHz topics and the road chunks.

Building a message object and letting rclpy serialise it costs about 25 us a message here,
deserialising a 100-pose nav_msgs/Path about 4 ms (longer than a plant step). Writing a
stamp and a few doubles into a CDR buffer laid out once, and reading them back by offsets,
costs a few microseconds (``python benchmarks/wire_speed.py``). The bytes are those of
ordinary, self-describing messages (tests deserialise them with rclpy and rosbags), so
every subscriber, the recorder and any MCAP tool see a plain JointState or Path.

The layout is computed from the CDR rules (little endian; each primitive aligned to its
size, counted from the end of the 4-byte encapsulation header), and checked by
deserialising it with rclpy. Decoding compares every significant byte outside the stamp and the
values (frame id, names, sequence lengths, the fixed pose fields) with the layout's; the
padding is skipped, as rclpy leaves it uninitialised. Anything else returns None and the
caller falls back to full deserialisation and the ordinary checks, so the fast path never
accepts what the slow one would refuse.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from numpy.typing import NDArray
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

__all__ = ["ARRAY_FIELDS", "POINT_ARRAY", "Decoded", "DecodedBatch", "DecodedPath", "JointStateWire", "PathWire",
           "TrajectoryWire", "batch_span", "encode_diagnostic_array"]

Array = NDArray[np.float64]
ARRAY_FIELDS = ("position", "velocity", "effort")
_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time: int32 sec, uint32 nanosec
# rclpy's serialisation ends with up to 8 bytes beyond the last field (its size estimate);
# they carry nothing and are tolerated on decoding
_TRAILING_MAX = 8


class _Layout:
    """Byte layout of a CDR message built item by item; records named positions and the
    significant (non-padding) byte ranges."""

    def __init__(self) -> None:
        self.buffer = bytearray(_ENCAPSULATION)
        self.fixed: list[tuple[int, int]] = [(0, 4)]
        self.marks: dict[str, int] = {}

    def _align(self, size: int) -> None:
        self.buffer.extend(b"\x00" * (-(len(self.buffer) - 4) % size))

    def _put(self, data: bytes, fixed: bool) -> None:
        start = len(self.buffer)
        self.buffer.extend(data)
        if fixed:
            self.fixed.append((start, len(self.buffer)))

    def stamp(self, mark: str) -> None:
        self._align(4)
        self.marks[mark] = len(self.buffer)
        self._put(_STAMP.pack(0, 0), fixed=False)

    def string(self, text: str) -> None:
        raw = text.encode() + b"\x00"
        self._align(4)
        self._put(struct.pack("<I", len(raw)) + raw, fixed=True)

    def count(self, n: int) -> None:
        self._align(4)
        self._put(struct.pack("<I", n), fixed=True)

    def doubles(self, values: list[float], mark: str | None = None) -> None:
        self._align(8)
        if mark is not None:
            self.marks[mark] = len(self.buffer)
        self._put(struct.pack(f"<{len(values)}d", *values), fixed=mark is None)

    def merged_fixed(self) -> list[tuple[int, int]]:
        out: list[tuple[int, int]] = []
        for lo, hi in self.fixed:
            if out and out[-1][1] == lo:
                out[-1] = (out[-1][0], hi)
            else:
                out.append((lo, hi))
        return out


@dataclass(frozen=True)
class Decoded:
    stamp_ns: int
    arrays: dict[str, Array]  # field name -> values (a read-only view of the received bytes)


class JointStateWire:
    """Encoder and decoder for JointStates with ``names`` and, per array field listed in
    ``fields``, one value per name (the other array fields empty)."""

    def __init__(self, names: tuple[str, ...], fields: tuple[str, ...], frame_id: str = "") -> None:
        if set(fields) - set(ARRAY_FIELDS) or not names:
            raise ValueError(f"JointStateWire: names {names} must be non-empty, fields within {ARRAY_FIELDS}")
        self.names = names
        self.fields = tuple(f for f in ARRAY_FIELDS if f in fields)
        layout = _Layout()
        layout.stamp("stamp")
        layout.string(frame_id)
        layout.count(len(names))
        for name in names:
            layout.string(name)
        for f in ARRAY_FIELDS:
            n = len(names) if f in self.fields else 0
            layout.count(n)
            if n:
                layout.doubles([0.0] * n, mark=f)
        reference = JointState(name=list(names))
        reference.header.frame_id = frame_id
        for f in self.fields:
            setattr(reference, f, [0.0] * len(names))
        if deserialize_message(bytes(layout.buffer), JointState) != reference:
            raise RuntimeError("JointStateWire: layout disagrees with rclpy's deserialisation")
        self._buffer = layout.buffer
        self._stamp_at = layout.marks["stamp"]
        self.offsets = {f: layout.marks[f] for f in self.fields}
        self._views = {f: np.frombuffer(self._buffer, np.float64, len(names), off) for f, off in self.offsets.items()}
        self.template = bytes(self._buffer)
        self.size = len(self.template)
        self._fixed = [(lo, hi, self.template[lo:hi]) for lo, hi in layout.merged_fixed()]

    def encode(self, stamp_ns: int, **arrays: Array | list[float] | tuple[float, ...]) -> bytes:
        """CDR bytes of the message stamped ``stamp_ns`` (ns) with the given arrays (one
        value per name each; a field not given keeps the values of the last encode).

        Parameters
        ----------
        stamp_ns : int
            The header stamp (ns).
        **arrays : array_like
            ``position``, ``velocity`` or ``effort``: one value per name.

        Returns
        -------
        bytes
            The message's CDR, ready for a raw publish.
        """
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        _STAMP.pack_into(self._buffer, self._stamp_at, sec, nanosec)
        for f, values in arrays.items():
            self._views[f][:] = values
        return bytes(self._buffer)

    def decode(self, data: bytes) -> Decoded | None:
        """The stamp and arrays of ``data``, or None when it is not of this layout.

        Parameters
        ----------
        data : bytes
            A JointState's CDR.

        Returns
        -------
        Decoded or None
            Stamp (ns), the arrays and the frame id; None for another layout.
        """
        if not self.size <= len(data) <= self.size + _TRAILING_MAX:
            return None
        for lo, hi, expected in self._fixed:
            if data[lo:hi] != expected:
                return None
        sec, nanosec = _STAMP.unpack_from(data, self._stamp_at)
        n = len(self.names)
        return Decoded(sec * 1_000_000_000 + nanosec,
                       {f: np.frombuffer(data, np.float64, n, off) for f, off in self.offsets.items()})

    @staticmethod
    def to_message(data: bytes) -> JointState:
        """Full deserialisation, for bytes of another layout (the slow path)."""
        return deserialize_message(data, JointState)  # type: ignore[no-any-return]


POINT_ARRAY = {"position": "positions", "velocity": "velocities", "effort": "effort"}  # JointState's field -> a point's
# what fills each of a JointTrajectoryPoint's arrays, in their order (positions, velocities,
# accelerations, effort): accelerations nothing
_POINT_SOURCES = ("position", "velocity", None, "effort")
_BATCH_MAX = 10_000  # points in a batch a decoder reads (a layout is made per size: foreign sizes are bounded)


def _skip_string(data: bytes, at: int) -> int:
    """The offset after the CDR string at ``at`` (aligned to 4 from the payload's start)."""
    at += -(at - 4) % 4
    return at + 4 + int.from_bytes(data[at:at + 4], "little")


def batch_span(data: bytes) -> tuple[int, int] | None:
    """The header stamp (ns) and the number of points of a trajectory_msgs/JointTrajectory's
    CDR, read without deserialising (how the recorder checks a batched stream's step grid);
    None when the bytes cannot hold one.

    Parameters
    ----------
    data : bytes
        A JointTrajectory's CDR.

    Returns
    -------
    (int, int) or None
        Stamp (ns) and points; None when ``data`` is not one.
    """
    try:
        at = _skip_string(data, 12)  # header.frame_id, after the stamp
        at += -(at - 4) % 4
        names = int.from_bytes(data[at:at + 4], "little")
        at += 4
        if names > len(data):
            return None
        for _ in range(names):
            at = _skip_string(data, at)
        at += -(at - 4) % 4
        if at + 4 > len(data):
            return None
        points = int.from_bytes(data[at:at + 4], "little")
    except (IndexError, ValueError):
        return None
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec, points


@dataclass(frozen=True)
class DecodedBatch:
    stamps_ns: NDArray[np.int64]  # of each point: the header's stamp + its time_from_start
    arrays: dict[str, Array]  # JointState field name -> values, one row per point


class TrajectoryWire:
    """Encoder and decoder for trajectory_msgs/JointTrajectory batches of a stream's steps:
    ``names`` as joint_names, one point per step, point i at ``time_from_start`` i dt after
    the header's stamp, and per array field listed in ``fields`` (JointState's names:
    position, velocity, effort) one value per name in each point (the other arrays empty).

    A batch of n points has a layout of its own, made once per n (a run's batches are all
    of one size but its last)."""

    def __init__(self, names: tuple[str, ...], fields: tuple[str, ...], dt_ns: int, frame_id: str = "") -> None:
        if set(fields) - set(ARRAY_FIELDS) or not names or dt_ns <= 0:
            raise ValueError(f"TrajectoryWire: names {names} must be non-empty, fields within {ARRAY_FIELDS}, "
                             f"dt_ns > 0 (is {dt_ns})")
        self.names, self.dt_ns, self.frame_id = names, int(dt_ns), frame_id
        self.fields = tuple(f for f in ARRAY_FIELDS if f in fields)
        self._layouts: dict[int, tuple[bytearray, int, dict[str, list[int]], list[tuple[int, int, bytes]]]] = {}
        self._count_at = self._point_count_offset()

    def _header_layout(self) -> _Layout:
        """The bytes before the point count: stamp, frame id, joint names."""
        layout = _Layout()
        layout.stamp("stamp")
        layout.string(self.frame_id)
        layout.count(len(self.names))
        for name in self.names:
            layout.string(name)
        return layout

    def _point_count_offset(self) -> int:
        layout = self._header_layout()
        layout._align(4)
        return len(layout.buffer)

    def _reference(self, n: int) -> JointTrajectory:
        msg = JointTrajectory(joint_names=list(self.names))
        msg.header.frame_id = self.frame_id
        for i in range(n):
            point = JointTrajectoryPoint(**{POINT_ARRAY[f]: [0.0] * len(self.names) for f in self.fields})
            point.time_from_start.sec, point.time_from_start.nanosec = divmod(i * self.dt_ns, 1_000_000_000)
            msg.points.append(point)
        return msg

    def _layout(self, n: int) -> tuple[bytearray, int, dict[str, list[int]], list[tuple[int, int, bytes]]]:
        """Buffer, stamp offset, per field each point's offset, significant bytes: for n points."""
        cached = self._layouts.get(n)
        if cached is not None:
            return cached
        layout = self._header_layout()
        layout.count(n)
        offsets: dict[str, list[int]] = {f: [] for f in self.fields}
        for i in range(n):
            for f in _POINT_SOURCES:
                k = len(self.names) if f is not None and f in self.fields else 0
                layout.count(k)
                if f is not None and k:
                    layout.doubles([0.0] * k, mark=f"{f}{i}")
                    offsets[f].append(layout.marks[f"{f}{i}"])
            layout._align(4)
            layout._put(_STAMP.pack(*divmod(i * self.dt_ns, 1_000_000_000)), fixed=True)  # time_from_start
        if deserialize_message(bytes(layout.buffer), JointTrajectory) != self._reference(n):
            raise RuntimeError("TrajectoryWire: layout disagrees with rclpy's deserialisation")
        template = bytes(layout.buffer)
        fixed = [(lo, hi, template[lo:hi]) for lo, hi in layout.merged_fixed()]
        made = (layout.buffer, layout.marks["stamp"], offsets, fixed)
        self._layouts[n] = made
        return made

    def encode(self, stamp_ns: int, **arrays: Array) -> bytes:
        """CDR bytes of a batch stamped ``stamp_ns`` (ns, its first point's time), one point
        per row of the given arrays (each of shape (n, len(names)); every field of the wire given).

        Parameters
        ----------
        stamp_ns : int
            The first point's time (ns).
        **arrays : ndarray
            ``position``, ``velocity`` or ``effort``, each (n, len(names)).

        Returns
        -------
        bytes
            The message's CDR.
        """
        n = len(next(iter(arrays.values())))
        buffer, stamp_at, offsets, _ = self._layout(n)
        _STAMP.pack_into(buffer, stamp_at, *divmod(int(stamp_ns), 1_000_000_000))
        k = len(self.names)
        for f in self.fields:
            rows = np.ascontiguousarray(arrays[f], dtype="<f8")
            for i, at in enumerate(offsets[f]):
                buffer[at:at + 8 * k] = rows[i].tobytes()
        return bytes(buffer)

    def decode(self, data: bytes) -> DecodedBatch | None:
        """The points' stamps and arrays of ``data``, or None when it is not of this layout.

        Parameters
        ----------
        data : bytes
            A JointTrajectory's CDR.

        Returns
        -------
        DecodedBatch or None
            The points' stamps (ns) and arrays; None for another layout.
        """
        if len(data) < self._count_at + 4:
            return None
        n = int.from_bytes(data[self._count_at:self._count_at + 4], "little")
        if not 0 < n <= min(len(data) // 8, _BATCH_MAX):
            return None
        if n not in self._layouts and len(self._layouts) >= 8:
            self._layouts.clear()  # a run has two sizes; more come from another sender
        buffer, stamp_at, offsets, fixed = self._layout(n)
        # rclpy's size estimate grows by up to 16 bytes a point (measured: 8 for applied, 16 for outputs)
        if not len(buffer) <= len(data) <= len(buffer) + _TRAILING_MAX + 16 * n:
            return None
        for lo, hi, expected in fixed:
            if data[lo:hi] != expected:
                return None
        sec, nanosec = _STAMP.unpack_from(data, stamp_at)
        k = len(self.names)
        stamps = sec * 1_000_000_000 + nanosec + self.dt_ns * np.arange(n, dtype=np.int64)
        return DecodedBatch(stamps, {f: np.stack([np.frombuffer(data, np.float64, k, at) for at in offsets[f]])
                                     for f in self.fields})


@dataclass(frozen=True)
class DecodedPath:
    times_ns: NDArray[np.int64]
    distances: Array  # position.x of each pose (m)
    heights: Array  # position.z of each pose (m)


def _path_layout(source: str, frame_id: str, n: int) -> _Layout:
    layout = _Layout()
    layout.stamp("stamp")
    layout.string(source)
    layout.count(n)
    for i in range(n):
        layout.stamp(f"stamp{i}")
        layout.string(frame_id)
        layout.doubles([0.0], mark=f"x{i}")
        layout.doubles([0.0])  # position.y
        layout.doubles([0.0], mark=f"z{i}")
        layout.doubles([0.0, 0.0, 0.0, 1.0])  # identity orientation
    return layout


class _PoseLayout:
    """One pose's bytes in a Path at a given alignment: template, significant bytes, the
    offsets of its stamp, position.x and position.z."""

    def __init__(self, buffer: bytes, significant: NDArray[np.bool_], start: int, end: int, x_at: int,
                 z_at: int) -> None:
        self.size = end - start
        self.template = np.frombuffer(buffer, np.uint8, self.size, start).copy()
        self.fixed = np.flatnonzero(significant[start:end])
        self.x_at, self.z_at = x_at - start, z_at - start


class PathWire:
    """Encoder and decoder for nav_msgs/Path road chunks: the Path's ``header.frame_id`` is
    ``source`` (the sending node's name), every pose is in ``frame_id`` with a stamp,
    position.x and position.z, the rest of the pose fixed (y = 0, identity orientation).

    The poses after the first repeat with a fixed stride; the first may differ in its
    padding (the header's length decides its alignment), so it has a layout of its own."""

    def __init__(self, frame_id: str = "road", source: str | None = None) -> None:
        self.frame_id = frame_id
        self.source = frame_id if source is None else source
        one, two, three = (_path_layout(self.source, frame_id, n) for n in (1, 2, 3))
        p0, p1, p2 = one.marks["stamp0"], two.marks["stamp1"], three.marks["stamp2"]
        self.stride = p2 - p1
        if self.stride % 8 or len(three.buffer) != len(two.buffer) + self.stride \
                or len(two.buffer) != len(one.buffer) + (p2 - p1) \
                or deserialize_message(bytes(three.buffer), Path) != self._reference(3):
            raise RuntimeError("PathWire: poses of this frame id do not repeat with a fixed stride")
        significant = np.zeros(len(three.buffer), dtype=bool)
        for lo, hi in three.fixed:
            significant[lo:hi] = True
        buffer = bytes(three.buffer)
        self._first = _PoseLayout(buffer, significant, p0, p1, three.marks["x0"], three.marks["z0"])
        self._rest = _PoseLayout(buffer, significant, p1, p2, three.marks["x1"], three.marks["z1"])
        self.prefix = p0
        self._count_at = p0 - 4
        self._header = bytes(one.buffer[:self._count_at])
        # every significant header byte up to the pose count (the sender's name with its length)
        self._header_fixed = [(lo, min(hi, self._count_at)) for lo, hi in one.merged_fixed() if lo < self._count_at]

    def _reference(self, n: int) -> Path:
        msg = Path()
        msg.header.frame_id = self.source
        for _ in range(n):
            pose = PoseStamped()
            pose.header.frame_id = self.frame_id
            pose.pose.orientation.w = 1.0
            msg.poses.append(pose)
        return msg

    @staticmethod
    def _fill(poses: NDArray[np.uint8], layout: _PoseLayout, times_ns: NDArray[np.int64], distances: Array,
              heights: Array) -> None:
        n = len(times_ns)
        sec, nanosec = np.divmod(np.asarray(times_ns, np.int64), 1_000_000_000)
        poses[:, 0:4] = sec.astype("<i4").view(np.uint8).reshape(n, 4)
        poses[:, 4:8] = nanosec.astype("<u4").view(np.uint8).reshape(n, 4)
        poses[:, layout.x_at:layout.x_at + 8] = np.asarray(distances, "<f8").view(np.uint8).reshape(n, 8)
        poses[:, layout.z_at:layout.z_at + 8] = np.asarray(heights, "<f8").view(np.uint8).reshape(n, 8)

    def encode(self, times_ns: NDArray[np.int64], distances: Array, heights: Array) -> bytes:
        """CDR bytes of a Path with one pose per sample; the Path is stamped with the first.

        Parameters
        ----------
        times_ns : (n,) int64
            The samples' sim times (ns).
        distances : (n,) float64
            Distances along the road (m).
        heights : (n,) float64
            Road heights (m).

        Returns
        -------
        bytes
            The message's CDR.
        """
        n = len(times_ns)
        if n == 0:
            raise ValueError("PathWire: a chunk needs at least one sample")
        first = self._first.template.reshape(1, -1).copy()
        self._fill(first, self._first, times_ns[:1], distances[:1], heights[:1])
        rest = np.tile(self._rest.template, (n - 1, 1))
        if n > 1:
            self._fill(rest, self._rest, times_ns[1:], distances[1:], heights[1:])
        header = bytearray(self._header)
        sec, nanosec = divmod(int(times_ns[0]), 1_000_000_000)
        _STAMP.pack_into(header, 4, sec, nanosec)
        return bytes(header) + struct.pack("<I", n) + first.tobytes() + rest.tobytes()

    @staticmethod
    def _read(poses: NDArray[np.uint8], layout: _PoseLayout) -> tuple[NDArray[np.int64], Array, Array] | None:
        n = len(poses)
        if not np.array_equal(poses[:, layout.fixed], np.broadcast_to(layout.template[layout.fixed],
                                                                      (n, layout.fixed.size))):
            return None
        sec = poses[:, 0:4].copy().view("<i4").ravel().astype(np.int64)
        nanosec = poses[:, 4:8].copy().view("<u4").ravel().astype(np.int64)
        x = poses[:, layout.x_at:layout.x_at + 8].copy().view("<f8").ravel()
        z = poses[:, layout.z_at:layout.z_at + 8].copy().view("<f8").ravel()
        return sec * 1_000_000_000 + nanosec, x, z

    def decode(self, data: bytes) -> DecodedPath | None:
        """Times (ns), distances and heights of ``data``, or None when it is not of this layout.

        Parameters
        ----------
        data : bytes
            A Path's CDR.

        Returns
        -------
        DecodedPath or None
            Times (ns), distances (m), heights (m); None for another layout.
        """
        if len(data) <= self.prefix:
            return None
        n = struct.unpack_from("<I", data, self._count_at)[0]
        size = self._first.size + (n - 1) * self.stride
        if not 0 < n or not size <= len(data) - self.prefix <= size + _TRAILING_MAX:
            return None
        for lo, hi in self._header_fixed:
            if data[lo:hi] != self._header[lo:hi]:
                return None
        first = self._read(np.frombuffer(data, np.uint8, self._first.size, self.prefix).reshape(1, -1), self._first)
        rest = self._read(np.frombuffer(data, np.uint8, (n - 1) * self.stride, self.prefix + self._first.size)
                          .reshape(n - 1, self.stride), self._rest)
        if first is None or rest is None:
            return None
        return DecodedPath(*(np.concatenate(pair) for pair in zip(first, rest)))


def encode_diagnostic_array(stamp_ns: int,
                            statuses: list[tuple[int, str, str, str, list[tuple[str, str]]]]) -> bytes:
    """CDR bytes of a diagnostic_msgs/DiagnosticArray: per status (level, name, message,
    hardware_id, [(key, value), ...]). Building the message objects costs about 0.3 ms for
    the plant's two statuses, packing them here under 0.1 ms: the report fits in a
    period's slack. Only strings, one octet and sequence lengths: 4-byte alignment at most.

    Parameters
    ----------
    stamp_ns : int
        The header stamp (ns).
    statuses : list of (int, str, str, str, list of (str, str))
        Per status its level, name, message, hardware id and key-value entries.

    Returns
    -------
    bytes
        The message's CDR.
    """
    parts = [_ENCAPSULATION, _STAMP.pack(*divmod(int(stamp_ns), 1_000_000_000))]
    size = 8  # payload bytes so far (after the encapsulation header)

    def put_string(text: str) -> None:
        nonlocal size
        raw = text.encode() + b"\x00"
        pad = -size % 4
        parts.append(b"\x00" * pad + struct.pack("<I", len(raw)) + raw)
        size += pad + 4 + len(raw)

    def put_count(n: int) -> None:
        nonlocal size
        pad = -size % 4
        parts.append(b"\x00" * pad + struct.pack("<I", n))
        size += pad + 4

    put_string("")  # header.frame_id
    put_count(len(statuses))
    for level, name, message, hardware_id, values in statuses:
        parts.append(bytes([level]))
        size += 1
        put_string(name)
        put_string(message)
        put_string(hardware_id)
        put_count(len(values))
        for key, value in values:
            put_string(key)
            put_string(value)
    return b"".join(parts)
