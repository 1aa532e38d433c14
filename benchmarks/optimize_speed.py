"""Optimal matching at the paper's size: wall time, naive-loop ratio, CS against DE.

Prints:
- the full run (200 nests x 100 iterations, roads B, C, D) with the spectral evaluator;
- the same with the time-domain evaluator (30 s drive per candidate, nonlinear plant),
  over --time-generations generations, scaled to 100;
- a naive per-candidate loop (one evaluate() call per candidate) over a few generations,
  as a ratio to the batched run, for both evaluators;
- cuckoo search against scipy's differential evolution on the same evaluation budget,
  over several seeds.

Usage: python benchmarks/optimize_speed.py [--seeds N] [--time-generations N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from iwm_core.optimize.baseline import run_differential_evolution
from iwm_core.optimize.cuckoo import CuckooSettings, cuckoo_search
from iwm_core.optimize.matching import MatchingProblem
from iwm_core.physics.parameters import default_parameters
from iwm_core.physics.srm import load_srm_parameters

SPEED = 60 / 3.6


def naive(problem: MatchingProblem, settings: CuckooSettings) -> float:
    """Seconds for the same search evaluating one candidate per call."""
    def one_by_one(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rows = [problem(x[i:i + 1]) for i in range(len(x))]
        return np.concatenate([r[0] for r in rows]), np.concatenate([r[1] for r in rows])
    t0 = time.perf_counter()
    cuckoo_search(one_by_one, problem.lower, problem.upper, settings)
    return time.perf_counter() - t0


def timed_search(problem: MatchingProblem, settings: CuckooSettings) -> tuple[float, float, int]:
    t0 = time.perf_counter()
    r = cuckoo_search(problem, problem.lower, problem.upper, settings)
    return time.perf_counter() - t0, r.best_objective, r.evaluations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--time-generations", type=int, default=5)
    args = parser.parse_args()
    base, srm = default_parameters("dva"), load_srm_parameters()
    spectral = MatchingProblem(base, srm, SPEED, 0.056)  # type: ignore[arg-type]
    timed = MatchingProblem(base, srm, SPEED, 0.056, evaluator="time")  # type: ignore[arg-type]
    full = CuckooSettings()
    few = CuckooSettings(iterations=args.time_generations)

    wall, best, evals = timed_search(spectral, full)
    print(f"full run, spectral evaluator: {wall:.1f} s, {evals} evaluations, best S = {best:.5f}")
    twall, _, tevals = timed_search(timed, few)
    print(f"time-domain evaluator, {few.iterations} generations: {twall:.1f} s ({tevals} evaluations, "
          f"{tevals * 30 / twall:,.0f} simulated s per wall s); 100 generations ~ "
          f"{twall / (few.iterations + 1) * 101:.0f} s")
    two = CuckooSettings(iterations=2)
    for name, problem in (("spectral", spectral), ("time", timed)):
        batched, _, n = timed_search(problem, two)
        loop = naive(problem, two)
        print(f"naive per-candidate loop, {name}, 2 generations ({n} evaluations): {loop:.1f} s vs "
              f"batched {batched:.2f} s: {loop / batched:.0f}x")
    print(f"\ncuckoo search vs differential evolution, same budget, spectral, {args.seeds} seeds")
    print("CS span: eq. 26 as printed (alpha 0.01 of the bounds);")
    print("CS best: Yang and Deb's reference step (alpha 1.0 x (X - X_best))")
    print(f"{'seed':>4} {'DE best S':>12} {'CS span - DE':>14} {'CS best - DE':>14}")
    gaps: dict[str, list[float]] = {"span": [], "best": []}
    for seed in range(1, args.seeds + 1):
        runs = {"span": cuckoo_search(spectral, spectral.lower, spectral.upper,
                                      CuckooSettings(seed=seed, step_scale="span")),
                "best": cuckoo_search(spectral, spectral.lower, spectral.upper, CuckooSettings(seed=seed))}
        de = run_differential_evolution(spectral, spectral.lower, spectral.upper,
                                        evaluations=runs["span"].evaluations, population=200, seed=seed)
        for k, r in runs.items():
            gaps[k].append(r.best_objective - de.best_score)
        print(f"{seed:>4} {de.best_score:>12.8f} {gaps['span'][-1]:>+14.2e} {gaps['best'][-1]:>+14.2e}")
    for k, g in gaps.items():
        print(f"CS {k}: at least as good as DE in {sum(d <= 0 for d in g)} of {len(g)} seeds; "
              f"largest gap {max(g):+.2e}")

if __name__ == "__main__":
    main()
