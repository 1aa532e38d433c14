"""The two header fields of a stamped message's CDR, read without deserialising: the stamp
(which step it is) and the frame id (who sent it; the graph's nodes put their full name
there). A few microseconds each, so the 1 kHz paths and the bag reader use them on every
message. No imports: the nodes load this without the bag reader's libraries."""

from __future__ import annotations

__all__ = ["frame_id_of", "stamp_ns"]


def stamp_ns(data: bytes) -> int:
    """The header stamp of a stamped message's CDR.

    Parameters
    ----------
    data : bytes
        The serialised message (its first field, after the 4-byte encapsulation header, is the
        header's stamp).

    Returns
    -------
    int
        ns.
    """
    return int.from_bytes(data[4:8], "little", signed=True) * 1_000_000_000 + int.from_bytes(data[8:12], "little")


def frame_id_of(data: bytes, limit: int = 256) -> str | None:
    """The ``header.frame_id`` of a stamped message's CDR.

    Parameters
    ----------
    data : bytes
        The serialised message (the frame id is its second field, after the 4-byte
        encapsulation header and the 8-byte stamp).
    limit : int, optional
        The longest frame id read (bytes, its terminating NUL included).

    Returns
    -------
    str or None
        The frame id; None when the bytes cannot hold one.
    """
    if len(data) < 16:
        return None
    n = int.from_bytes(data[12:16], "little")
    if not 1 <= n <= limit or len(data) < 16 + n or data[15 + n] != 0:
        return None
    try:
        return data[16:15 + n].decode()
    except UnicodeDecodeError:
        return None
