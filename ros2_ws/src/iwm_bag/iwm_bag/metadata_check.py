"""A bag's ``metadata.yaml`` against its storage: a folder whose index says other than its file.

rosbag2 readers trust ``metadata.yaml``; a bag whose metadata lies (a version no reader
knows, message counts the file does not hold, a topic's type that is not the graph's) is
not a complete record of a run, whatever its file holds. What is checked, each a line naming
the field and what was found:

- ``version``: an integer from 1 to ``MAX_VERSION`` (rosbag2 Jazzy writes 9);
- the whole bag's ``message_count``, its files' and each topic's (``topics_with_message_count``) against
  the messages the file holds (a file cut short is said by the reader already: not checked);
- each graph topic's type, in the metadata and in the MCAP's schemas, against the graph's
  (``graph.ALL_TOPICS``; the per-step streams of an older graph: ``BATCHED_BEFORE``).

A bit flipped inside a value of an MCAP Metadata record is not seen: those records carry no
checksum (chunk CRCs cover the messages only).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from iwm_core.yaml_files import load_yaml
from iwm_msgs_py.graph import ALL_TOPICS, BATCH_TYPE, BATCHED_BEFORE

__all__ = ["MAX_VERSION", "metadata_problems"]

MAX_VERSION = 9  # rosbag2 Jazzy's metadata version


def _graph_type(topic: str) -> set[str] | None:
    """The types a graph topic may carry (None: not one of the graph's)."""
    for relative, msgtype in ALL_TOPICS.items():
        if topic == relative or topic.endswith("/" + relative.lstrip("/")):
            return {msgtype, BATCHED_BEFORE} if msgtype == BATCH_TYPE else {msgtype}
    return None


def metadata_problems(path: Path, messages: Mapping[str, int], channel_types: Mapping[str, str]) -> list[str]:
    """What a bag folder's ``metadata.yaml`` says differently from its file.

    Parameters
    ----------
    path : Path
        The bag (a folder with ``metadata.yaml``; anything else has nothing to check).
    messages : mapping of str to int
        The messages the file holds per topic, as read.
    channel_types : mapping of str to str
        Each topic's type in the MCAP's schemas.

    Returns
    -------
    list of str
        One line per problem (empty: the metadata agrees).
    """
    meta = path / "metadata.yaml"
    if not path.is_dir() or not meta.is_file():
        return []
    document = load_yaml(meta, "bag metadata")
    info: Any = document.get("rosbag2_bagfile_information") if isinstance(document, dict) else None
    if not isinstance(info, dict):
        return ["no rosbag2_bagfile_information"]
    problems = []
    version = info.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= MAX_VERSION:
        problems.append(f"version {version!r}, not a rosbag2 version this reads (1 to {MAX_VERSION})")
    total = info.get("message_count")
    held = sum(messages.values())
    if total != held:
        problems.append(f"message_count {total!r}, the file holds {held}")
    files = info.get("files") or []
    counted = [f.get("message_count") for f in files if isinstance(f, dict)]
    if counted and sum(c if isinstance(c, int) else 0 for c in counted) != held:
        problems.append(f"files' message_count {counted!r}, the files hold {held}")
    for entry in info.get("topics_with_message_count") or []:
        topic_meta = entry.get("topic_metadata", {}) if isinstance(entry, dict) else {}
        name, count, msgtype = topic_meta.get("name"), entry.get("message_count"), topic_meta.get("type")
        if not isinstance(name, str):
            problems.append(f"a topic entry without a name ({entry!r:.60})")
            continue
        if count != messages.get(name, 0):
            problems.append(f"{name} message_count {count!r}, the file holds {messages.get(name, 0)}")
        allowed = _graph_type(name)
        if allowed is not None and msgtype not in allowed:
            problems.append(f"{name} of type {msgtype!r}, the graph's is {' or '.join(sorted(allowed))}")
    for name, msgtype in channel_types.items():
        allowed = _graph_type(name)
        if allowed is not None and msgtype not in allowed:
            problems.append(f"the file's schema for {name} is {msgtype!r}, the graph's is "
                            f"{' or '.join(sorted(allowed))}")
    return problems
