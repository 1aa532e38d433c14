"""The recorder's bag on disk: each topic's connection made at its first message with the QoS
profiles its publishers offer, messages written with their log times, the nodes'
configurations as MCAP metadata records, flushes, and the first failed write, after which
nothing more is written (the recorder stops, status 3). No rclpy: the publishers' profiles
come in as ``to_bag_qos`` takes them."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from rosbags.interfaces import Connection
from rosbags.typesys import Stores, get_typestore

from iwm_bag.qos import OfferedProfile, to_bag_qos
from iwm_bag.write import BagWriter

__all__ = ["BagSink"]


class BagSink:
    """Writes into an open bag until a write fails.

    Parameters
    ----------
    path : Path
        The bag folder (for the error's wording).
    writer : BagWriter
        The open writer.
    offered : callable
        A topic's publishers' offered QoS profiles (read at its first message).
    on_error : callable
        Called once with the first failed write's line.
    """

    def __init__(self, path: Path, writer: BagWriter, offered: Callable[[str], Iterable[OfferedProfile]],
                 on_error: Callable[[str], None]) -> None:
        self.path, self.writer = path, writer
        self.error: str | None = None  # the first failed write
        self.flush_seconds = 0.0  # time spent closing chunks (compression) and handing them to the disk
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._connections: dict[str, Connection] = {}  # made at a topic's first message
        self._offered, self._on_error = offered, on_error

    def failed(self, exc: OSError) -> None:
        """A write failed: said once, nothing more is written.

        Parameters
        ----------
        exc : OSError
            What the disk said.
        """
        if self.error is None:
            self.error = f"cannot write {self.path}: {exc.strerror or exc}"
            self._on_error(self.error)

    def write(self, topic: str, msgtype: str, log_time_ns: int, data: bytes) -> bool:
        """One message into the bag.

        Parameters
        ----------
        topic : str
            Its topic as subscribed.
        msgtype : str
            Its type (``pkg/msg/Name``).
        log_time_ns : int
            Its log time (ns).
        data : bytes
            Its CDR.

        Returns
        -------
        bool
            It was written (False once a write has failed).
        """
        if self.error is not None:
            return False
        try:
            connection = self._connections.get(topic) or self._connection(topic, msgtype)
            self.writer.write(connection, log_time_ns, data)
        except OSError as exc:
            self.failed(exc)
            return False
        return True

    def _connection(self, topic: str, msgtype: str) -> Connection:
        offered = [to_bag_qos(profile) for profile in self._offered(topic)]  # one per publisher, as rosbag2
        connection = self.writer.add_connection(topic, msgtype, typestore=self._typestore,
                                                offered_qos_profiles=offered)
        self._connections[topic] = connection
        return connection

    def add_metadata(self, name: str, values: Mapping[str, str]) -> None:
        """An MCAP metadata record (a failure is ``failed``).

        Parameters
        ----------
        name : str
            The record's name.
        values : mapping of str to str
            Its entries.
        """
        if self.error is not None:
            return
        try:
            self.writer.add_metadata(name, dict(values))
        except OSError as exc:
            self.failed(exc)

    def flush(self) -> None:
        """What is buffered to the disk (timed: ``flush_seconds``)."""
        if self.error is None:
            start = time.monotonic()
            try:
                self.writer.flush()
            except OSError as exc:
                self.failed(exc)
            self.flush_seconds += time.monotonic() - start

    def written_through(self, timeout: float = 1.0) -> bool:
        """Flush, then wait until the file's thread has written everything to the file: what was
        written so far survives the process (a kill -9 as much as a stop).

        Parameters
        ----------
        timeout : float, optional
            Seconds of wall time to wait at most (s).

        Returns
        -------
        bool
            Everything is in the file (False after a failed write, or when the disk is slower).
        """
        self.flush()
        file = self.writer.mcap_storage.file
        end = time.monotonic() + timeout
        while self.error is None and file.pending_bytes > 0 and time.monotonic() < end:
            time.sleep(0.001)
        return self.error is None and file.pending_bytes == 0

    def close(self, recording: Mapping[str, str]) -> None:
        """The bag finished with the ``recording`` record (or abandoned after a failed write).

        Parameters
        ----------
        recording : mapping of str to str
            What was received and what is missing.
        """
        try:
            if self.error is None:
                self.writer.add_metadata("recording", dict(recording))
                self.writer.close()
            else:
                self.writer.abort()
        except OSError as exc:
            self.failed(exc)
