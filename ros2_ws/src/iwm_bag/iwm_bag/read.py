"""Finding a bag and iterating it: its files, its channels, its messages in one pass.

A bag is a rosbag2 folder (``metadata.yaml`` beside ``<name>_0.mcap``, as the recorder and
``ros2 bag record`` write it) or a bare ``.mcap`` file; a folder without ``metadata.yaml``
(a recorder killed before closing) is read from its one ``.mcap`` file. Files are read
sequentially with ``mcap`` (chunk CRCs checked), so a file cut short still gives everything
up to its last complete chunk. What a run's messages say is ``decode``'s; its RMS is
``scoring``'s. No rclpy: bags are analysed on machines without ROS.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import BinaryIO

from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from iwm_core.errors import ConfigError
from iwm_core.yaml_files import load_yaml
from iwm_msgs_py.graph import (
    graph_name,
)

__all__ = ["MCAP_MAGIC", "bag_channels", "bag_files", "graph_topic", "iter_messages", "topic_matches"]

MCAP_MAGIC = b"\x89MCAP0\r\n"

def bag_files(path: str | Path) -> list[Path]:
    """The MCAP files of a bag.

    Parameters
    ----------
    path : str or Path
        A bag folder (its files as metadata.yaml lists them, or its one .mcap) or an .mcap file.

    Returns
    -------
    list of Path
        In order; ConfigError naming the path when there are none.
    """
    path = Path(path)  # a str too, as a user's script gives it
    if path.is_dir():
        meta = path / "metadata.yaml"
        if meta.is_file():
            info = load_yaml(meta, "bag metadata")
            files = (info or {}).get("rosbag2_bagfile_information", {}).get("relative_file_paths") \
                if isinstance(info, dict) else None
            if not isinstance(files, list) or not files:
                raise ConfigError(f"bag {path}: metadata.yaml lists no files (rosbag2_bagfile_information."
                                  "relative_file_paths)")
            found = [path / str(f) for f in files]
            missing = [str(f) for f in found if not f.is_file()]
            if missing:
                raise ConfigError(f"bag {path}: metadata.yaml lists {', '.join(missing)}, which do not exist")
            return found
        mcaps = sorted(path.glob("*.mcap"))
        if len(mcaps) != 1:
            raise ConfigError(f"bag {path}: a folder without metadata.yaml must hold one .mcap file, it holds "
                              f"{len(mcaps)}")
        return mcaps
    if not path.is_file():
        raise ConfigError(f"bag {path}: {'is not a regular file or folder' if path.exists() else 'does not exist'}")
    return [path]


def bag_channels(path: Path) -> dict[str, tuple[str, str]]:
    """What each topic of a bag carries, from the file's summary (or, for a file without one, from
    the records as they come).

    Parameters
    ----------
    path : str or Path
        A bag folder or an .mcap file.

    Returns
    -------
    dict of str to (str, str)
        Topic -> (message type, offered_qos_profiles YAML as recorded, "" when none).
    """
    found: dict[str, tuple[str, str]] = {}
    for file in bag_files(path):
        schemas: dict[int, str] = {}
        with _open(file) as stream:
            _magic(stream, file)
            try:
                summary = make_reader(stream).get_summary()
            except Exception:  # no summary, or a damaged one: read the records
                summary = None
            if summary is not None:
                for channel in summary.channels.values():
                    schema = summary.schemas.get(channel.schema_id)
                    found.setdefault(channel.topic, (schema.name if schema else "",
                                                     channel.metadata.get("offered_qos_profiles", "")))
                continue
            stream.seek(0)
            try:
                for record in StreamReader(stream, validate_crcs=True).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record.name
                    elif isinstance(record, Channel) and record.topic not in found:
                        found[record.topic] = (schemas.get(record.schema_id, ""),
                                               record.metadata.get("offered_qos_profiles", ""))
            except Exception:  # a damaged tail: the channels before it are what can be replayed
                pass
    return found


def graph_topic(topics: Iterable[str], relative: str, namespace: str | None, path: Path) -> str | None:
    """The one topic of a bag that is a graph's relative topic under a namespace.

    Parameters
    ----------
    topics : iterable of str
        The bag's topics.
    relative : str
        The graph's name for it (``iwm/outputs``).
    namespace : str or None
        The graph's namespace; None: any, when only one graph's topics match.
    path : str or Path
        The bag, for the error.

    Returns
    -------
    str or None
        The topic; None when none matches; ConfigError when several graphs' topics match.
    """
    found = sorted(t for t in topics if topic_matches(t, relative, namespace))
    if len(found) > 1:
        raise ConfigError(f"bag {path}: several graphs recorded ({', '.join(found)}): choose one with --namespace")
    return found[0] if found else None


def _open(file: Path) -> BinaryIO:
    """``file`` opened for reading, or ConfigError naming it (a device, /proc, no permission)."""
    try:
        stream = open(file, "rb")
        stream.read(0)
        return stream
    except OSError as exc:
        raise ConfigError(f"bag {file}: cannot be read ({exc.strerror or exc})") from None


def _magic(stream: BinaryIO, file: Path) -> None:
    try:
        head = stream.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise ConfigError(f"bag {file}: cannot be read ({exc.strerror or exc})") from None
    if head != MCAP_MAGIC:
        raise ConfigError(f"bag {file}: not an MCAP file")
    stream.seek(0)


def iter_messages(path: str | Path) -> Iterator[tuple[str, str, Message] | Metadata | str]:
    """Every record of a bag in file order, chunk CRCs checked.

    A killed recorder's bag reads up to its last flush: the reason it ends is yielded last.

    Parameters
    ----------
    path : str or Path
        A bag folder or an .mcap file.

    Yields
    ------
    (str, str, Message) or Metadata or str
        (topic, type, message) for each message, the MCAP metadata records, and last, when a
        file ended early or is damaged, the reason as a string.
    """
    for file in bag_files(path):
        schemas: dict[int, str] = {}
        channels: dict[int, tuple[str, str]] = {}
        with _open(file) as stream:
            _magic(stream, file)
            try:
                for record in StreamReader(stream, validate_crcs=True).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record.name
                    elif isinstance(record, Channel):
                        channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
                    elif isinstance(record, Message) and record.channel_id in channels:
                        yield (*channels[record.channel_id], record)
                    elif isinstance(record, Metadata):
                        yield record
            except Exception as exc:
                # a truncated or damaged file (McapError, a CRC mismatch, zstd or lz4 errors, short
                # reads, bad lengths: the readers raise all of these): what came before is
                # kept and the run is marked incomplete
                yield f"{type(exc).__name__} at byte {stream.tell()} of {file.name}"
                return


def topic_matches(topic: str, relative: str, namespace: str | None) -> bool:
    """``topic`` is the graph's ``relative`` topic under ``namespace`` (any namespace: None).

    Parameters
    ----------
    topic : str
        A topic as the bag names it.
    relative : str
        The graph's topic, relative (``TOPIC_*``).
    namespace : str, optional
        The namespace to read; None: any.

    Returns
    -------
    bool
        It is.
    """
    if namespace is None:
        return topic == f"/{relative}" or topic.endswith(f"/{relative}")
    return topic == graph_name(namespace, relative)
