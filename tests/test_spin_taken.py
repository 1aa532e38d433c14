"""``spin_taken``: a node's taken reader served before its executor's other events, so a burst
of those (1,000 parameter requests at once) no longer holds back the messages behind it."""

from __future__ import annotations

import itertools
from typing import Any

from iwm_runtime.spin import IDLE_EVENTS, spin_taken


class _Reader:
    """A taken reader whose messages arrive one per wait, ``count`` of them."""

    def __init__(self, count: int, log: list[str]) -> None:
        self.left, self.ready, self.log = count, [], log

    def wait(self, _timeout: float) -> bool:
        if self.left:
            self.left -= 1
            self.ready.append(b"state")
        return bool(self.ready)

    def take(self) -> tuple[bytes, int] | None:
        return (self.ready.pop(0), 0) if self.ready else None


class _Executor:
    """An executor with ``pending`` events queued at once (a burst of service requests)."""

    def __init__(self, pending: int, log: list[str]) -> None:
        self.pending, self.log = pending, log

    def spin_once(self, timeout_sec: float) -> None:
        assert timeout_sec == 0.0  # never blocks while a message may be waiting
        if self.pending:
            self.pending -= 1
            self.log.append("event")


class _Node:
    class context:  # noqa: N801 (rclpy's attribute)
        @staticmethod
        def ok() -> bool:
            return True


def test_each_message_waits_for_one_queued_event_at_most_and_the_burst_drains_between_them() -> None:
    log: list[str] = []
    reader, executor = _Reader(50, log), _Executor(1000, log)
    handled = []

    def handle(data: bytes) -> None:
        handled.append(data)
        log.append("message")

    rounds = [0]

    def stop() -> bool:  # as long as it takes: the 50 messages, then the rest of the burst while idle
        rounds[0] += 1
        return (executor.pending == 0 and reader.left == 0) or rounds[0] > 10_000

    spin_taken(executor, _Node(), stop, reader, handle)  # type: ignore[arg-type]
    assert len(handled) == 50 and executor.pending == 0
    at = [i for i, e in enumerate(log) if e == "message"]
    # between two messages at most one of the 1,000 queued events ran: none waited for the burst
    gaps = [b - a - 1 for a, b in itertools.pairwise(at)]
    assert max(gaps) <= 1, gaps
    # idle (no message in a wait), up to IDLE_EVENTS events a round: the burst drained after
    assert log.count("event") == 1000 and IDLE_EVENTS > 1


def test_it_ends_when_the_stop_is_asked_even_while_messages_flow() -> None:
    log: list[Any] = []
    reader, executor = _Reader(10**6, log), _Executor(0, log)
    calls = [0]

    def stop() -> bool:
        calls[0] += 1
        return calls[0] > 5

    spin_taken(executor, _Node(), stop, reader, lambda _data: None)  # type: ignore[arg-type]
    assert reader.left == 10**6 - 5
