"""The plant's compiled kernel loaded in a thread (``Plant.warm_up``: numba's import and its cached
machine code, about 1.5 s here) while the node is already discoverable and waits for its peers,
and the machine's timer probe (``TimerProbe``) beside a real-time run."""

from __future__ import annotations

import threading
import time
from typing import Protocol

from iwm_core.errors import SimulationError
from iwm_core.loop.timer_probe import TimerProbe

__all__ = ["KernelLoad"]


class _WarmsUp(Protocol):
    def warm_up(self) -> None: ...


class _Logger(Protocol):
    def info(self, message: str) -> object: ...

    def warning(self, message: str) -> object: ...


class KernelLoad:
    """The load, started at once; ``ready`` says when it is done, ``wait`` joins it.

    Parameters
    ----------
    plant : Plant or CarPlant
        What to warm up.
    probe_share : float
        The timer probe's share of the wall time (0: no probe; its kernel is compiled here too).
    logger : RcutilsLogger
        The node's logger.
    """

    def __init__(self, plant: _WarmsUp, probe_share: float, logger: _Logger) -> None:
        self.error: str | None = None  # the load failed: the start is refused (status 2)
        self.probe: TimerProbe | None = None  # the machine's timer floor beside the run (real time)
        self._plant, self._probe_share, self._logger = plant, probe_share, logger
        self._probe_error: str | None = None
        self._thread = threading.Thread(target=self._load, name="kernel-load", daemon=True)
        self._thread.start()

    def _load(self) -> None:
        start = time.monotonic()
        try:
            self._plant.warm_up()
        except Exception as exc:  # a broken install or numba cache: said at the start, never raised in a thread
            self.error = f"the compiled kernel did not load ({type(exc).__name__}: {exc})"
            return
        if self._probe_share > 0:
            self._probe_error = TimerProbe.load()  # compiled now: in the loop it would hold the GIL
        self._logger.info(f"kernel loaded in {time.monotonic() - start:.2f} s")

    def ready(self) -> bool:
        """The compiled kernel is loaded (or failed to: ``error``)."""
        return not self._thread.is_alive()

    def wait(self) -> None:
        """Join the load; SimulationError when it failed."""
        self._thread.join()
        if self.error:
            raise SimulationError(self.error)

    def start_probe(self) -> None:
        """The timer probe starts with the run's clock (a thread: the process's scheduling)."""
        if self._probe_share <= 0:
            return
        if self._probe_error:
            self._logger.warning(f"{self._probe_error}: the report has no timer floor")
        else:
            self.probe = TimerProbe(self._probe_share).start()

    def stop_probe(self) -> None:
        """The timer probe ends (within a burst); its counts stay for the last report."""
        if self.probe is not None:
            self.probe.stop()
