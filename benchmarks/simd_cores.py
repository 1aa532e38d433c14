"""Do this machine's cores run SIMD work side by side? Two loops, on 1 and on 2 threads.

    python benchmarks/simd_cores.py

- a latency-bound loop (one dependent chain of scalar sines): what the old scalar kernel was like;
- a throughput-bound SIMD loop (multiply-add over an L1-resident array): what the
  structure-of-arrays kernel is like.
Each is timed as 1 block on 1 thread and as 2 blocks on 2 threads (best of 5); the printed
ratio is the work per second of 2 threads over 1 (2.0: two full cores). A VM whose two
vCPUs are hyperthreads of one host core shows ~2 for the first and much less for the second.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit, prange


@njit(parallel=True, cache=True)
def _chain(n, blocks):
    out = np.zeros(blocks)
    for c in prange(blocks):
        acc = 0.0
        for i in range(n):
            acc += np.sin(i * 1e-9)
        out[c] = acc
    return out


@njit(parallel=True, cache=True)
def _simd(a, reps, blocks):
    for c in prange(blocks):
        x = a[c]
        for _ in range(reps):
            for i in range(x.size):
                x[i] = x[i] * 0.999999 + 1e-7


def _best(f, *args) -> float:
    times = []
    for _ in range(5):
        start = time.perf_counter()
        f(*args)
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    a = np.ones((2, 2048))
    _chain(10, 2), _simd(a, 1, 2)  # compile
    for name, one, two in (("scalar dependent chain", lambda: _chain(20_000_000, 1), lambda: _chain(20_000_000, 2)),
                           ("SIMD multiply-add", lambda: _simd(a, 100_000, 1), lambda: _simd(a, 100_000, 2))):
        t1, t2 = _best(one), _best(two)
        print(f"{name:<24} 1 thread {t1:.3f} s, 2 threads (twice the work) {t2:.3f} s: "
              f"2 threads do {2 * t1 / t2:.2f}x the work of 1")


if __name__ == "__main__":
    main()
