"""A minimal Foxglove websocket client (Foxglove's websocket protocol, websocket-client):
what the live-view test and the realtime benchmark connect with. It speaks the protocol's own
frames: advertise (JSON), subscribe (JSON), message data (binary: opcode 1, subscription id,
log time, payload)."""

from __future__ import annotations

import json
import socket
import struct
import threading
import time
from typing import Any

__all__ = ["Client", "free_port"]

MESSAGE_DATA = 0x01  # server -> client binary opcode
# foxglove-sdk 0.30 serves the protocol as "foxglove.sdk.v1" (the older servers' name was
# "foxglove.websocket.v1"); the frames are the same
SUBPROTOCOL = "foxglove.sdk.v1"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Client(threading.Thread):
    """Connects (retrying while the recorder starts), subscribes to every advertised channel,
    keeps each channel's decoded JSON messages (a CDR channel's: the raw bytes)."""

    def __init__(self, port: int, connect_within: float = 60.0, subprotocol: str = SUBPROTOCOL) -> None:
        super().__init__(daemon=True)
        self.port, self.connect_within, self.subprotocol = port, connect_within, subprotocol
        self.stop = threading.Event()
        self.channels: dict[int, dict[str, Any]] = {}
        self.messages: dict[str, list[dict[str, Any]]] = {}
        self.error: Exception | None = None

    def run(self) -> None:
        import websocket

        deadline = time.monotonic() + self.connect_within
        try:
            while True:
                try:
                    ws = websocket.create_connection(f"ws://127.0.0.1:{self.port}",
                                                     subprotocols=[self.subprotocol], timeout=0.5)
                    break
                except OSError:
                    if time.monotonic() > deadline or self.stop.is_set():
                        raise
                    time.sleep(0.05)
            topics: dict[int, str] = {}
            while not self.stop.is_set():
                try:
                    frame = ws.recv()
                except websocket.WebSocketTimeoutException:
                    continue
                except websocket.WebSocketConnectionClosedException:
                    return
                if not frame:  # a close frame: the server stopped
                    return
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg.get("op") == "advertise":
                        new = {c["id"]: c for c in msg["channels"]}
                        self.channels.update(new)
                        subs = [{"id": cid, "channelId": cid} for cid in new]
                        topics.update({cid: c["topic"] for cid, c in new.items()})
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif frame and frame[0] == MESSAGE_DATA:
                    sub, _ = struct.unpack_from("<IQ", frame, 1)
                    cdr = self.channels[sub].get("encoding") == "cdr"
                    self.messages.setdefault(topics[sub], []).append(
                        {"cdr": bytes(frame[13:])} if cdr else json.loads(frame[13:]))
            ws.close()
        except Exception as exc:  # reported by the test, not lost in a thread
            self.error = exc
