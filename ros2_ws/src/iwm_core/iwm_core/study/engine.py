"""Where a study's tasks run: serially in this process, on a local Dask cluster sized to the
machine, or on an existing Dask cluster by its scheduler address (``dask.distributed``).

A task is a plain function of picklable arguments; results come back in task order
whichever way they ran, so a study's results do not depend on where it ran (every run is
seeded by its own inputs, never by a worker). On a worker each task runs the kernel on one
thread (``numba.set_num_threads(1)``), its roads' FFTs too: the parallelism is the workers', and a worker with
N threads runs N tasks at once. Workers must run this project's environment (the same
``.venv``: they import ``iwm_core`` to run a task).
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from iwm_core.errors import ConfigError

__all__ = ["Engine", "single_threaded"]

T = TypeVar("T")
R = TypeVar("R")


OVERHEAD_PROBES = 5  # round trips of do-nothing tasks that measure an engine's per-task overhead


def _nothing(i: int) -> int:
    return i


def single_threaded(fn: Callable[[T], R], item: T) -> R:
    """Run ``fn(item)`` with the kernel on one thread when on a Dask worker."""
    try:
        from distributed import get_worker

        get_worker()
    except (ImportError, ValueError):
        return fn(item)
    import numba

    from iwm_core.physics.roads import fft_workers

    numba.set_num_threads(1)
    with fft_workers(1):
        return fn(item)


class Engine:
    """``scheduler``: None = a local cluster of ``workers`` processes (default: one per
    CPU), "none" = serial in this process, anything else = the address of a running
    scheduler (tcp://host:8786)."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None, quiet: bool = False) -> None:
        if workers is not None and workers < 1:
            raise ConfigError(f"--workers {workers}: must be >= 1")
        self.client: Any = None
        self.cluster: Any = None
        self.quiet = quiet
        self._overhead: float | None = None
        if scheduler == "none":
            self.where = "serial, in process"
            return
        try:
            from distributed import Client, LocalCluster
        except ImportError:  # pragma: no cover - a dependency of the project
            raise ConfigError("the distributed package is not installed: use --scheduler none") from None
        if scheduler is None:
            n = workers or os.cpu_count() or 1
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                        silence_logs=40)
            self.client = Client(self.cluster)
            self.where = f"local Dask cluster, {n} single-threaded worker process(es)"
        else:
            try:
                self.client = Client(scheduler, timeout=10)
            except (OSError, TimeoutError, ValueError) as exc:
                raise ConfigError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
            threads = sum(self.client.nthreads().values())
            self.where = f"Dask cluster at {scheduler}, {len(self.client.nthreads())} worker(s), {threads} thread(s)"

    @staticmethod
    def in_process(workers: int = 2) -> Engine:
        """A Dask cluster of threads in this process (for tests and notebooks)."""
        from distributed import Client, LocalCluster

        engine = Engine("none")
        engine.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=False,
                                      dashboard_address=None, silence_logs=40)
        engine.client = Client(engine.cluster)
        engine.where = f"in-process Dask cluster, {workers} worker thread(s)"
        return engine

    @property
    def workers(self) -> int:
        return 1 if self.client is None else max(1, sum(self.client.nthreads().values()))

    def task_overhead(self) -> float:
        """Seconds a task costs beyond its own work here: the median round trip of a
        do-nothing task per worker (``OVERHEAD_PROBES`` times, measured once; 10-29 ms on a
        local 2-worker cluster on this project's 2-core VM); 0 in process."""
        if self.client is None:
            return 0.0
        if self._overhead is None:
            times = []
            for _ in range(OVERHEAD_PROBES):
                start = time.perf_counter()
                self.client.gather(self.client.map(_nothing, range(self.workers), pure=False))
                times.append(time.perf_counter() - start)
            self._overhead = statistics.median(times)
        return self._overhead

    def map(self, fn: Callable[[T], R], items: Sequence[T], label: str = "tasks",
            on_result: Callable[[int, R], None] | None = None) -> list[R]:
        """``fn`` over ``items``, results in item order; a progress line on stderr."""
        results: list[Any] = [None] * len(items)
        start = time.perf_counter()
        done = 0

        def progress() -> None:
            if not self.quiet and (done == len(items) or done % max(1, len(items) // 20) == 0):
                print(f"{label}: {done}/{len(items)} done, {time.perf_counter() - start:.1f} s", file=sys.stderr,
                      flush=True)

        if self.client is None:
            for i, item in enumerate(items):
                results[i] = fn(item)
                done += 1
                if on_result:
                    on_result(i, results[i])
                progress()
            return results
        from distributed import as_completed

        futures = self.client.map(single_threaded, [fn] * len(items), items, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for future in as_completed(futures):
            i = index[future.key]
            results[i] = future.result()
            done += 1
            if on_result:
                on_result(i, results[i])
            progress()
        return results

    def scatter(self, data: Any) -> Any:
        """``data`` sent once to every worker (one future, to pass in tasks' arguments), or
        itself when serial."""
        if self.client is None:
            return data
        [future] = self.client.scatter([data], broadcast=True, hash=False)  # a list: each item a future
        return future

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None
        self._overhead = None

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
