"""Scale-out on Dask: runs per second for 1 and 2 single-threaded workers, the engine's
overhead, and the time-domain optimiser's wall time with each.

Prints, for a local cluster of N = 1 and 2 worker processes (one thread each):
- a study of --runs runs (C road, --duration s each, seeds 1..runs, passive and hybrid
  alternating batches): runs per second, speed-up over one worker, and the engine's
  overhead = 1 - (sum of the tasks' own compute time) / (N x wall time), start-up excluded;
- the time-domain optimiser (roads B, C, D, 10 s each, per candidate) for --generations
  generations of --nests nests: wall time and seconds per candidate evaluation per worker;
- the ceiling of the 2-worker speed-up: the kernel's own gain from 2 threads over 1 in this
  process on one generation's candidates (two workers share the same two vCPUs), and the
  engine's round trip of empty tasks, paid once per batch of the optimiser;
- from that per-worker rate, the workers that bring the paper-size run (200 nests x 100
  iterations) under 60 s, and the serial in-process figure for comparison.

Usage: python benchmarks/sweep_scaling.py [--runs 48] [--duration 10] [--nests 40] [--generations 4]
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numba
import numpy as np

from iwm_core.optimize.cuckoo import CuckooSettings, cuckoo_search
from iwm_core.optimize.matching import MatchingProblem
from iwm_core.physics.parameters import default_parameters
from iwm_core.physics.srm import load_srm_parameters
from iwm_core.sim.simulation import run_batch
from iwm_core.study.batches import EngineBatches
from iwm_core.study.engine import Engine
from iwm_core.study.runs import batches, run_group
from iwm_core.study.spec import Group, parse_spec

PAPER_NESTS, PAPER_ITERATIONS = 200, 100


def timed_group(group: Group) -> tuple[float, int]:
    """A study task that also reports its own compute time (s)."""
    start = time.perf_counter()
    rows = run_group(group)
    return time.perf_counter() - start, len(rows)


def study(engine: Engine, runs: int, duration: float) -> dict[str, float]:
    spec = parse_spec({"road": "C", "duration": duration, "seed": {"count": runs // 2},
                       "controller": ["passive", "hybrid"]})
    groups = batches(spec.groups(), engine.workers, engine.task_overhead())  # as sweep cuts them
    engine.map(timed_group, groups[:engine.workers], label="warm-up")  # each worker loads the kernel once
    start = time.perf_counter()
    results = engine.map(timed_group, groups, label="study")
    wall = time.perf_counter() - start
    compute = sum(t for t, _ in results)
    return {"runs": len(spec.cases), "wall": wall, "rate": len(spec.cases) / wall,
            "overhead": 1 - compute / (engine.workers * wall), "per_run": compute / len(spec.cases)}


def optimiser(engine: Engine | None, nests: int, generations: int) -> dict[str, Any]:
    base = default_parameters("dva")
    kwargs: dict[str, Any] = {"evaluator": "time", "seed": 1}
    if engine is not None:
        kwargs["batches"] = EngineBatches(engine)
    problem = MatchingProblem(base, load_srm_parameters(), 60 / 3.6, 0.056, **kwargs)  # type: ignore[arg-type]
    settings = CuckooSettings(nests=nests, iterations=generations, seed=1)
    # the drive made before the clock: the first run paid for scipy.fft's import and the road's
    # FFT in this process (0.17 s), which flattered the 2-worker speed-up
    problem._drive  # noqa: B018
    start = time.perf_counter()
    result = cuckoo_search(problem, problem.lower, problem.upper, settings)
    wall = time.perf_counter() - start
    calls = kwargs["batches"].calls if engine is not None else 0
    return {"wall": wall, "evaluations": result.evaluations, "per_eval": wall / result.evaluations, "calls": calls}


def kernel_gain(nests: int, repeats: int = 3) -> float:
    """The kernel's own work per second on 2 threads over 1, in this process, on one
    generation's worth of the optimiser's candidates: the most two workers can gain."""
    problem = MatchingProblem(default_parameters("dva"), load_srm_parameters(), 60 / 3.6, 0.056,  # type: ignore[arg-type]
                              evaluator="time", seed=1)
    config, road, segments = problem._drive
    x = problem.lower + np.random.default_rng(1).random((nests, 4)) * (problem.upper - problem.lower)
    candidates = [problem.params_of(row) for row in x]
    threads = numba.get_num_threads()
    best = {}
    try:
        for n in (1, 2):
            numba.set_num_threads(n)
            run_batch(config, candidates[:2], road, duration=30.0, segments=segments)
            times = []
            for _ in range(repeats):
                start = time.perf_counter()
                run_batch(config, candidates, road, duration=30.0, segments=segments)
                times.append(time.perf_counter() - start)
            best[n] = min(times)
    finally:
        numba.set_num_threads(threads)
    return best[1] / best[2]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=48)
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--nests", type=int, default=40)
    p.add_argument("--generations", type=int, default=4)
    args = p.parse_args()
    # evaluations of the paper-size run: the same count rule as the short run, scaled
    figures: dict[int, dict[str, Any]] = {}
    for n in (1, 2):
        t0 = time.perf_counter()
        with Engine(None, n, quiet=True) as engine:
            started = time.perf_counter() - t0
            s = study(engine, args.runs, args.duration)
            o = optimiser(engine, args.nests, args.generations)
            trip = engine.task_overhead()  # measured once, before the study: the figure sweep sizes by
        figures[n] = {"start": started, "trip": trip, **{f"study_{k}": v for k, v in s.items()},
                      **{f"opt_{k}": v for k, v in o.items()}}
        print(f"{n} worker(s): cluster start {started:.1f} s; study {s['runs']} runs of {args.duration:g} s in "
              f"{s['wall']:.2f} s = {s['rate']:.2f} runs/s ({s['per_run'] * 1e3:.0f} ms of compute per run), "
              f"engine overhead {100 * s['overhead']:.1f} % of task time; optimiser {args.nests} nests x "
              f"{args.generations} generations: {o['evaluations']} evaluations in {o['wall']:.1f} s "
              f"({o['per_eval'] * 1e3:.1f} ms per evaluation)", flush=True)
    speedup = figures[2]["study_rate"] / figures[1]["study_rate"]
    opt_speedup = figures[1]["opt_wall"] / figures[2]["opt_wall"]
    print(f"speed-up with 2 workers: study {speedup:.2f}x (target >= 1.8x), optimiser {opt_speedup:.2f}x")
    print(f"the ceiling: the kernel on 2 threads does {kernel_gain(args.nests):.2f}x the work of 1 in this process "
          f"(no engine); the engine's round trip of empty tasks takes {1e3 * figures[2]['trip']:.1f} ms (2 workers), "
          f"against {1e3 * figures[2]['opt_wall'] / figures[2]['opt_calls']:.0f} ms per batch of the optimiser")
    serial = optimiser(None, args.nests, args.generations)
    print(f"in process (no engine, numba on every core): optimiser {serial['wall']:.1f} s "
          f"({serial['per_eval'] * 1e3:.1f} ms per evaluation)")
    # the paper-size run: evaluations scale with nests x iterations
    paper_evals = figures[1]["opt_evaluations"] * (PAPER_NESTS * PAPER_ITERATIONS) / (args.nests * args.generations)
    per_worker = figures[1]["opt_per_eval"]  # s per evaluation on one single-threaded worker
    need = paper_evals * per_worker / 60.0
    # each extra worker adds its share; the measured 2-worker efficiency is applied throughout
    efficiency = opt_speedup / 2
    workers = math.ceil(need / efficiency)
    print(f"paper size ({PAPER_NESTS} nests x {PAPER_ITERATIONS} iterations, ~{paper_evals:.0f} evaluations): "
          f"{paper_evals * per_worker:.0f} s of one worker's time; at the measured 2-worker efficiency "
          f"{100 * efficiency:.0f} %, {workers} single-threaded workers bring it under 60 s "
          f"(in process here: ~{paper_evals * serial['per_eval']:.0f} s)")


if __name__ == "__main__":
    main()
