"""Kernel batches split over an engine's workers: the optimiser's time-domain evaluator on Dask.

Each generation's candidates are cut into one contiguous chunk per worker; every chunk is
one ``run_batch`` on a worker; the RMS come back in candidate order. A candidate's result
does not depend on the chunk it ran in (the kernel advances candidates independently), so
the optimiser follows the same path as the serial one for the same seed (tested).
"""

from __future__ import annotations

from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import NDArray

from iwm_core.physics.parameters import DvaParameters
from iwm_core.physics.plant import PlantConfig
from iwm_core.sim.simulation import Segment, run_batch
from iwm_core.study.engine import Engine

__all__ = ["EngineBatches"]

Array = NDArray[np.float64]


Drive = tuple[PlantConfig, Array, float, tuple[Segment, ...]]  # plant, road samples (m), duration (s), segments


def _chunk_rms(task: tuple[Drive, list[DvaParameters]]) -> Array:
    (config, road, duration, segments), candidates = task
    return run_batch(config, candidates, road, duration=duration, segments=segments).segment_rms


class EngineBatches:
    """A ``MatchingProblem.batches`` runner on ``engine``, ``chunks_per_worker`` chunks each.
    The drive (its plant, road and segments, the same every generation) is sent to the
    workers once (``Engine.scatter``), and again only when it changes; a task carries its
    candidates. A 30 s drive's road is 240 KB, which each task carried before."""

    def __init__(self, engine: Engine, chunks_per_worker: int = 1) -> None:
        self.engine = engine
        self.chunks_per_worker = chunks_per_worker
        self.calls = 0
        self.scattered = 0  # drives sent to the workers
        # the last drive, the client it was sent with, and its handle there: a closed engine
        # runs serially, where a handle of the closed cluster means nothing
        self._drive: tuple[Drive, Any, Any] | None = None

    def _shared(self, drive: Drive) -> Any:
        last = self._drive
        if last is not None:
            (config, road, duration, segments), client, handle = last
            if (client is self.engine.client and config is drive[0] and road is drive[1] and duration == drive[2]
                    and segments is drive[3]):
                return handle
        self._drive = (drive, self.engine.client, self.engine.scatter(drive))
        self.scattered += 1
        return self._drive[2]

    def __call__(self, config: PlantConfig, candidates: list[DvaParameters], road: Array, duration: float,
                 segments: tuple[Segment, ...]) -> Array:
        n = max(1, min(len(candidates), self.engine.workers * self.chunks_per_worker))
        bounds = np.linspace(0, len(candidates), n + 1).astype(int)
        shared = self._shared((config, road, duration, segments))
        tasks: list[Any] = [(shared, candidates[a:b]) for a, b in pairwise(bounds.tolist()) if b > a]
        self.calls += 1
        parts = self.engine.map(_chunk_rms, tasks, label="optimize: batches")
        return np.concatenate(parts, axis=0)
