"""Turn a bag cut short (a recorder killed, a disk full) or damaged into a complete one.

Everything the file holds up to its first unreadable byte is kept: every chunk that was
flushed (the recorder flushes every ``flush_period``, 0.5 s by default), with its log times,
each channel's offered QoS and the MCAP metadata records (the nodes' configurations). The
new bag is written by the same rosbag2 writer as the recorder's, so it has its summary,
index and ``metadata.yaml``. A damaged chunk (a flipped byte fails its CRC) ends what is
kept, and the report says where: nothing after it is guessed at.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Metadata
from rosbags.rosbag2 import WriterError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_typestore

from iwm_bag.read import bag_channels, iter_messages
from iwm_bag.write import BagWriter
from iwm_core.errors import ConfigError

__all__ = ["Recovery", "default_output", "recover"]


@dataclass
class Recovery:
    source: Path
    output: Path
    messages: dict[str, int] = field(default_factory=dict)
    log_span_ns: tuple[int, int] = (0, 0)
    damage: str = ""  # where reading stopped ("" : the file was whole)
    skipped_topics: list[str] = field(default_factory=list)  # types this machine cannot describe

    @property
    def seconds(self) -> float:
        return max(0, self.log_span_ns[1] - self.log_span_ns[0]) * 1e-9


def default_output(bag: Path) -> Path:
    """Where ``recover`` writes by default.

    Parameters
    ----------
    bag : str or Path
        The damaged bag (folder or .mcap file).

    Returns
    -------
    Path
        ``<name>_recovered`` beside it.
    """
    name = bag.stem if bag.suffix == ".mcap" else bag.name
    return bag.parent / f"{name}_recovered"


def recover(bag: str | Path, output: str | Path | None = None) -> Recovery:
    """Rewrite a damaged bag, up to its damage, into a new, whole bag folder.

    Parameters
    ----------
    bag : str or Path
        A bag folder or an .mcap file.
    output : str or Path, optional
        The new bag folder; default ``default_output(bag)``.

    Returns
    -------
    Recovery
        Messages per topic kept, their log-time span, where reading stopped and the topics
        skipped; ConfigError when the input is no bag or the output exists.
    """
    bag, output = Path(bag), Path(output) if output is not None else default_output(Path(bag))  # str too
    channels = bag_channels(bag)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    result = Recovery(bag, output)
    try:
        writer = BagWriter(output)
        output.parent.mkdir(parents=True, exist_ok=True)
        writer.open()
    except (WriterError, OSError) as exc:
        raise ConfigError(f"output {output}: {exc}") from None
    connections = {}
    first = last = None
    try:
        for item in iter_messages(bag):
            if isinstance(item, str):
                result.damage = item
                break
            if isinstance(item, Metadata):
                if item.name != "rosbag2":  # the writer writes its own
                    writer.add_metadata(item.name, dict(item.metadata))
                continue
            topic, msgtype, record = item
            if topic not in connections:
                if msgtype not in typestore.types:
                    if topic not in result.skipped_topics:
                        result.skipped_topics.append(topic)
                    continue
                qos_text = channels.get(topic, ("", ""))[1]
                try:
                    qos = parse_qos(qos_text) if qos_text else []
                except Exception:
                    qos = []
                connections[topic] = writer.add_connection(topic, msgtype, typestore=typestore,
                                                           offered_qos_profiles=qos)
            writer.write(connections[topic], record.log_time, record.data)
            result.messages[topic] = result.messages.get(topic, 0) + 1
            first = record.log_time if first is None else min(first, record.log_time)
            last = record.log_time if last is None else max(last, record.log_time)
        writer.close()
    except OSError as exc:
        writer.abort()
        raise ConfigError(f"output {output}: cannot write: {exc.strerror or exc}") from None
    result.log_span_ns = (first or 0, last or 0)
    return result
