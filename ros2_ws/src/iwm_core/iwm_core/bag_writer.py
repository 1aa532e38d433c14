"""rosbag2 bags (a folder: ``metadata.yaml`` beside ``<name>_0.mcap``) written crash-safe.

rosbags' ``rosbag2.Writer`` writes the rosbag2 layout a Jazzy install's ``ros2 bag info``
and ``ros2 bag play`` open: ``metadata.yaml`` (version 9, per-topic counts, offered QoS
profiles, type hashes), the ``offered_qos_profiles`` and ``topic_type_hash`` of every MCAP
channel, the "rosbag2" metadata record. Its own MCAP storage keeps a chunk in memory until
it reaches 1 MiB, so a killed recorder would lose seconds of a 1 kHz graph; the storage here
is the same protocol on the official ``mcap`` writer, whose ``flush()`` closes the chunk
and writes it out: a killed recorder loses what came after its last flush, no more
(``recover`` turns such a file back into a complete bag). No rclpy: ``recover`` uses it too.
"""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType
from typing import Any, BinaryIO

from mcap.writer import CompressionType
from mcap.writer import Writer as McapFileWriter
from rosbags.interfaces import Connection, MessageDefinitionFormat
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

__all__ = ["BagWriter", "FlushingMcapStorage", "bag_file"]


def bag_file(folder: Path) -> Path:
    """The MCAP file of a bag folder, named as rosbag2 names its first file."""
    return folder / f"{folder.name}_0.mcap"


class FlushingMcapStorage:
    """rosbags' StorageWriter protocol on ``mcap.writer.Writer`` (zstd chunks, flushable)."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        self.path = bag_file(path)
        self._stream: BinaryIO = self.path.open("xb")
        kind = CompressionType.ZSTD if compression == CompressionMode.STORAGE else CompressionType.NONE
        self.mcap = McapFileWriter(self._stream, compression=kind)
        self.mcap.start(profile="ros2", library="iwm (mcap writer, rosbags rosbag2 layout)")
        self._schemas: dict[str, int] = {}
        self._channels: dict[int, int] = {}
        self._sequence: dict[int, int] = {}

    def add_msgtype(self, connection: Connection) -> None:
        encoding = "ros2msg" if connection.msgdef.format == MessageDefinitionFormat.MSG else "ros2idl"
        self._schemas[connection.msgtype] = self.mcap.register_schema(connection.msgtype, encoding,
                                                                      connection.msgdef.data.encode())

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        ext: Any = connection.ext
        self._channels[connection.id] = self.mcap.register_channel(
            connection.topic, ext.serialization_format, self._schemas[connection.msgtype],
            metadata={"offered_qos_profiles": offered_qos_profiles, "topic_type_hash": connection.digest})
        self._sequence[connection.id] = 0

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        sequence = self._sequence[connection.id]
        self.mcap.add_message(self._channels[connection.id], log_time=timestamp, publish_time=timestamp,
                              data=bytes(data), sequence=sequence)
        self._sequence[connection.id] = sequence + 1

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        self.mcap.add_metadata(name, values)

    def flush(self) -> None:
        self.mcap.flush()

    def close(self, version: int, metadata: str) -> None:
        del version
        self.mcap.add_metadata("rosbag2", {"serialized_metadata": metadata})
        self.mcap.finish()
        self._stream.close()

    def abort(self) -> None:
        self._stream.close()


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

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        self.mcap_storage.add_metadata(name, values)
