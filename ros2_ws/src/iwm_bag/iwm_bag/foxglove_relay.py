"""Foxglove's websocket protocol under both of its names, on one port.

foxglove-sdk 0.30 serves the protocol as ``foxglove.sdk.v1``; Foxglove before 2.x, Lichtblick
and the other clients of the open protocol offer only ``foxglove.websocket.v1`` and fail the
handshake. The frames are the same under both names, so this relay (``websockets``) accepts
either on the user's port and passes every frame, unchanged, to and from the SDK's server on a
loopback port of its own: nothing of the protocol is written here, only the name is bridged.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
from typing import Any

__all__ = ["SUBPROTOCOLS", "FoxgloveRelay"]

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")  # the SDK's name first: the one it serves
_MAX_FRAME = 64 << 20  # bytes: a frame as large as the SDK sends (a replayed road preview is about 60 kB)


class FoxgloveRelay:
    """Serves ``host:port`` for clients of either subprotocol, each relayed to ``upstream``
    (the SDK's server, ``ws://127.0.0.1:<its port>``), in a thread of its own.

    Parameters
    ----------
    host, port : str, int
        Where clients connect (port 0: a free one, see ``port``).
    upstream_port : int
        The SDK server's loopback port.
    """

    def __init__(self, host: str, port: int, upstream_port: int) -> None:
        self.upstream = f"ws://127.0.0.1:{upstream_port}"
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._stop: asyncio.Event | None = None
        self._error: BaseException | None = None
        self.port = 0
        self._thread = threading.Thread(target=self._run, args=(host, port), name="foxglove-relay", daemon=True)
        self._thread.start()
        self._ready.wait(timeout=10.0)
        if self._error is not None:
            raise self._error
        if not self._ready.is_set():
            raise RuntimeError("the Foxglove relay did not start within 10 s")

    def _run(self, host: str, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._serve(host, port))
        except BaseException as exc:  # reported by the constructor when it is the start that failed
            self._error = exc
            self._ready.set()

    async def _serve(self, host: str, port: int) -> None:
        from websockets.asyncio.server import serve

        self._stop = asyncio.Event()
        async with serve(self._relay, host, port, subprotocols=list(SUBPROTOCOLS),  # type: ignore[arg-type]
                         max_size=_MAX_FRAME, compression=None) as server:
            self.port = int(next(iter(server.sockets)).getsockname()[1])
            self._ready.set()
            await self._stop.wait()

    async def _relay(self, client: Any) -> None:
        from websockets.asyncio.client import connect
        from websockets.exceptions import ConnectionClosed

        try:
            async with connect(self.upstream, subprotocols=[SUBPROTOCOLS[0]],  # type: ignore[list-item]
                               max_size=_MAX_FRAME, compression=None) as server:
                async def pump(source: Any, sink: Any) -> None:
                    with contextlib.suppress(ConnectionClosed):
                        async for frame in source:
                            await sink.send(frame)

                tasks = [asyncio.create_task(pump(client, server)), asyncio.create_task(pump(server, client))]
                _, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
                for task in pending:
                    task.cancel()
        except (OSError, ConnectionClosed):
            return  # the SDK's server stopped, or the client left: the connection ends

    def close(self) -> None:
        """Stop accepting and end every relayed connection."""
        if self._stop is not None and self._loop.is_running():
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(timeout=5.0)
