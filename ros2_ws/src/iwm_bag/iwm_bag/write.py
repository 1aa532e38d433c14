"""rosbag2 bags (a folder: ``metadata.yaml`` beside ``<name>_0.mcap``) written crash-safe.

rosbags' ``rosbag2.Writer`` writes the rosbag2 layout a Jazzy install's ``ros2 bag info``
and ``ros2 bag play`` open: ``metadata.yaml`` (version 9, per-topic counts, offered QoS
profiles, type hashes), the ``offered_qos_profiles`` and ``topic_type_hash`` of every MCAP
channel, the "rosbag2" metadata record. Its own MCAP storage keeps a chunk in memory until
it reaches 1 MiB, so a killed recorder would lose seconds of a 1 kHz graph; the storage here
is the same protocol on the official ``mcap`` writer, whose ``flush()`` closes the chunk
and writes it out: a killed recorder loses what came after its last flush, no more
(``recover`` turns such a file back into a complete bag). No rclpy: ``recover`` uses it too.

The file itself is written by a thread of its own (``BackgroundFile``): a disk that stalls
(dirty-page throttling while another process writes gigabytes, a slow device) then delays
only that thread, never the recorder's callbacks, which go on taking messages from DDS.
What waits for the disk is held in memory, up to ``MAX_PENDING_BYTES``; beyond that a
write waits for the disk (the readers' queues take the rest).
"""

from __future__ import annotations

import os
import threading
import time
from collections import deque
from pathlib import Path
from types import MappingProxyType
from typing import Any

from mcap.writer import CompressionType
from mcap.writer import Writer as McapFileWriter
from rosbags.interfaces import Connection, MessageDefinitionFormat
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

__all__ = ["MAX_PENDING_BYTES", "BackgroundFile", "BagWriter", "FlushingMcapStorage", "bag_file"]

MAX_PENDING_BYTES = 256 << 20  # held for a stalled disk: about 10 min of the 1 kHz graph's compressed data


def bag_file(folder: Path) -> Path:
    """The MCAP file of a bag folder, named as rosbag2 names its first file.

    Parameters
    ----------
    folder : Path
        The bag folder.

    Returns
    -------
    Path
        ``<folder>/<folder name>_0.mcap``.
    """
    return folder / f"{folder.name}_0.mcap"


class BackgroundFile:
    """A new file (``open(path, "xb")``) whose writes a thread carries out. ``write`` and
    ``tell`` are what ``mcap.writer.Writer`` needs; ``flush`` hands the bytes so far to the
    thread; ``close`` waits for everything to be on disk. The first ``OSError`` of the thread
    is raised by the next call (a full disk is reported, not lost). Times in seconds."""

    def __init__(self, path: Path, max_pending: int = MAX_PENDING_BYTES) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o644)
        self._position = 0
        self._buffer: list[bytes] = []
        self._queue: deque[bytes] = deque()
        self._pending = 0  # bytes handed to the thread, not yet written
        self._max_pending = max_pending
        self._lock = threading.Condition()
        self._closing = False
        self.error: OSError | None = None
        self.disk_seconds = 0.0  # time the thread spent in write(): where a slow disk shows
        self.longest_write = 0.0
        self._thread = threading.Thread(target=self._run, name="bag-file", daemon=True)
        self._thread.start()

    def write(self, data: bytes | bytearray | memoryview) -> int:
        """Append bytes (kept in memory until ``flush`` hands them to the writing thread).

        Parameters
        ----------
        data : bytes-like
            What mcap's writer writes.

        Returns
        -------
        int
            The bytes taken; the thread's first OSError is raised here.
        """
        self._raise()
        chunk = bytes(data)
        self._buffer.append(chunk)
        self._position += len(chunk)
        return len(chunk)

    def tell(self) -> int:
        return self._position

    @property
    def pending_bytes(self) -> int:
        return self._pending + sum(map(len, self._buffer))

    def flush(self) -> None:
        self._raise()
        if not self._buffer:
            return
        data = b"".join(self._buffer)
        self._buffer.clear()
        with self._lock:
            while self._pending + len(data) > self._max_pending and self._pending and self.error is None:
                self._lock.wait(0.1)  # the disk is this far behind: wait for it
            self._queue.append(data)
            self._pending += len(data)
            self._lock.notify_all()

    def close(self) -> None:
        """Write everything and close; raises the thread's error, if any."""
        try:
            self.flush()
        finally:
            with self._lock:
                self._closing = True
                self._lock.notify_all()
            self._thread.join()
            os.close(self._fd)
        self._raise()

    def abort(self) -> None:
        """Stop writing (a failed disk): what is queued is dropped."""
        with self._lock:
            self._queue.clear()
            self._closing = True
            self._lock.notify_all()
        self._thread.join()
        os.close(self._fd)

    def _raise(self) -> None:
        if self.error is not None:
            raise self.error

    def _run(self) -> None:
        while True:
            with self._lock:
                while not self._queue and not self._closing:
                    self._lock.wait()
                if not self._queue:
                    return
                data = self._queue.popleft()
            try:
                start = time.monotonic()
                view = memoryview(data)
                while view:
                    view = view[os.write(self._fd, view):]
                spent = time.monotonic() - start
                self.disk_seconds += spent
                self.longest_write = max(self.longest_write, spent)
            except OSError as exc:
                with self._lock:
                    self.error = exc
                    self._queue.clear()
                    self._pending = 0
                    self._lock.notify_all()
                return
            with self._lock:
                self._pending -= len(data)
                self._lock.notify_all()


class FlushingMcapStorage:
    """rosbags' StorageWriter protocol on ``mcap.writer.Writer`` (zstd chunks, flushable)."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        self.path = bag_file(path)
        self._stream = BackgroundFile(self.path)
        kind = CompressionType.ZSTD if compression == CompressionMode.STORAGE else CompressionType.NONE
        self.mcap = McapFileWriter(self._stream, compression=kind)  # type: ignore[arg-type]  # write/tell/flush
        self.mcap.start(profile="ros2", library="iwm (mcap writer, rosbags rosbag2 layout)")
        self._schemas: dict[str, int] = {}
        self._channels: dict[int, int] = {}
        self._sequence: dict[int, int] = {}

    def add_msgtype(self, connection: Connection) -> None:
        """rosbags' storage interface: register a connection's message definition as an MCAP schema.

        Parameters
        ----------
        connection : Connection
            The connection whose type is new to the file.
        """
        encoding = "ros2msg" if connection.msgdef.format == MessageDefinitionFormat.MSG else "ros2idl"
        self._schemas[connection.msgtype] = self.mcap.register_schema(connection.msgtype, encoding,
                                                                      connection.msgdef.data.encode())

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        """rosbags' storage interface: an MCAP channel for a connection.

        Parameters
        ----------
        connection : Connection
            Topic, type and serialisation.
        offered_qos_profiles : str
            The publishers' QoS as rosbag2 records them (YAML).
        """
        ext: Any = connection.ext
        self._channels[connection.id] = self.mcap.register_channel(
            connection.topic, ext.serialization_format, self._schemas[connection.msgtype],
            metadata={"offered_qos_profiles": offered_qos_profiles, "topic_type_hash": connection.digest})
        self._sequence[connection.id] = 0

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """rosbags' storage interface: one message.

        Parameters
        ----------
        connection : Connection
            Its connection.
        timestamp : int
            Log (and publish) time, ns.
        data : bytes-like
            The serialised message (CDR).
        """
        sequence = self._sequence[connection.id]
        self.mcap.add_message(self._channels[connection.id], log_time=timestamp, publish_time=timestamp,
                              data=bytes(data), sequence=sequence)
        self._sequence[connection.id] = sequence + 1

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        """An MCAP metadata record.

        Parameters
        ----------
        name : str
            The record's name.
        values : dict of str to str
            Its entries.
        """
        self.mcap.add_metadata(name, values)

    def flush(self) -> None:
        self.mcap.flush()

    @property
    def file(self) -> BackgroundFile:
        return self._stream

    def close(self, version: int, metadata: str) -> None:
        """rosbags' storage interface: the rosbag2 metadata record, the MCAP summary and footer, and
        everything on disk.

        Parameters
        ----------
        version : int
            The rosbag2 bag version (the metadata text carries it).
        metadata : str
            rosbag2's metadata.yaml text, recorded with the distribution named.
        """
        del version
        self.mcap.add_metadata("rosbag2", {"serialized_metadata": jazzy(metadata)})
        self.mcap.finish()
        self._stream.close()

    def abort(self) -> None:
        self._stream.abort()


ROS_DISTRO = "jazzy"  # the distribution the graph runs; rosbags' writer puts its own name here


def jazzy(metadata: str) -> str:
    """rosbag2 metadata text naming the ROS distribution the bag was recorded on."""
    return metadata.replace("ros_distro: rosbags", f"ros_distro: {ROS_DISTRO}")


class BagWriter(Writer):
    """A rosbag2 bag (version 9, MCAP storage, zstd chunks) that can be flushed and carry
    MCAP metadata records. Raises rosbags' WriterError when the folder exists."""

    STORAGE_PLUGINS = MappingProxyType({StoragePlugin.MCAP: FlushingMcapStorage})  # type: ignore[misc,dict-item]

    def __init__(self, folder: Path) -> None:
        super().__init__(folder, version=9, storage_plugin=StoragePlugin.MCAP)
        self.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)

    @property
    def mcap_storage(self) -> FlushingMcapStorage:
        if not isinstance(self.storage, FlushingMcapStorage):
            raise RuntimeError("bag not open")
        return self.storage

    def flush(self) -> None:
        self.mcap_storage.flush()

    def close(self) -> None:
        super().close()
        self.metapath.write_text(jazzy(self.metapath.read_text("utf8")), "utf8")

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        """An MCAP metadata record in the bag's file (a node's configuration, the recording's check).

        Parameters
        ----------
        name, values
            The record's name and entries (str to str), handed to the storage's ``add_metadata``.
        """
        self.mcap_storage.add_metadata(name, values)
