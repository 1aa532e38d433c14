"""scipy's differential evolution on the same objective and evaluation budget as cuckoo search.

The feasibility rule is given to DE as an equivalent ranking: an infeasible point scores
``INFEASIBLE + violation``, above every feasible objective (the normalised objective of a
feasible design is far below ``INFEASIBLE``), so both optimisers rank points identically.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import differential_evolution

__all__ = ["INFEASIBLE", "DeResult", "run_differential_evolution"]

Array = NDArray[np.float64]
INFEASIBLE = 1e6


@dataclass
class DeResult:
    best_x: Array
    best_score: float
    evaluations: int
    population: int  # evaluations per generation
    history: list[float] = field(default_factory=list)  # best score after each generation


def run_differential_evolution(objective: Callable[[Array], tuple[Array, Array]], lower: Array,
                               upper: Array, *, evaluations: int, population: int, seed: int,
                               progress: Callable[[int, int, float], None] | None = None) -> DeResult:
    """Differential evolution (scipy's best1bin, deferred updating, vectorised) as the cuckoo
    search's baseline, stopped at an evaluation budget.

    Parameters
    ----------
    objective : callable
        Maps candidates (B, d) to (objective (B,), constraint violation (B,)); a violation
        above 0 ranks the point INFEASIBLE plus its violation.
    lower, upper : (d,) ndarray
        The search box.
    evaluations : int
        Budget of objective evaluations.
    population : int
        Evaluations per generation (scipy's popsize is this over d).
    seed : int
        The search's seed.
    progress : callable, optional
        Called after each generation with (evaluations so far, the budget, best score).

    Returns
    -------
    DeResult
        The best point and score, the evaluations used and the best score per generation.
    """
    d = lower.size
    popsize = max(1, population // d)
    total = popsize * d
    maxiter = max(1, evaluations // total - 1)
    count = [0]
    history: list[float] = []

    def score(x_columns: Array) -> Array:
        x = np.atleast_2d(x_columns.T)
        f, v = objective(x)
        count[0] += x.shape[0]
        return np.where(v > 0, INFEASIBLE + v, f)

    def callback(intermediate_result: object) -> None:  # scipy passes the result by this name
        history.append(float(intermediate_result.fun))  # type: ignore[attr-defined]
        if progress is not None:
            progress(count[0], total * (maxiter + 1), history[-1])

    result = differential_evolution(score, list(zip(lower, upper)), popsize=popsize,
                                    maxiter=maxiter, tol=0.0, atol=0.0, seed=seed, polish=False,
                                    vectorized=True, updating="deferred", callback=callback)
    return DeResult(np.asarray(result.x), float(result.fun), count[0], total, history)
