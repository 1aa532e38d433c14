"""Cuckoo search (Yang and Deb 2009) as the paper defines it (eqs. 25-28), batched.

Each generation:
1. Lévy flight (eq. 26): every nest proposes ``X + alpha * L(beta) * scale`` with
   Mantegna's step ``L = phi u / |v|^(1/beta)`` (eqs. 27-28), u, v ~ N(0, 1). Eq. 26 gives
   no scale: ``step_scale="best"`` (default) takes Yang and Deb's reference code,
   scale = X - X_best (alpha 1), whose steps shrink as the nests converge; ``"span"``
   takes the width of the bounds (alpha 0.01), a fixed step as eq. 26 is printed.
2. Discovery (eq. 25): every nest proposes ``X + gamma H(p_a - eps) (X_j - X_k)`` with
   j, k random nests, gamma ~ U(0, 1) per nest and eps ~ U(0, 1) per element; only the
   nests with at least one changed element are evaluated.
Proposals are repaired by clipping to the bounds; a nest is replaced when its proposal is
better by the feasibility rule (Deb 2000): feasible beats infeasible, two feasible compare
by objective, two infeasible by constraint violation. Each step's proposals are evaluated
as one batch.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from math import gamma, pi, sin

import numpy as np
from numpy.typing import NDArray

from iwm_core.errors import ConfigError

__all__ = [
    "CuckooResult",
    "CuckooSettings",
    "Generation",
    "better",
    "cuckoo_search",
    "levy_steps",
    "mantegna_phi",
]

Array = NDArray[np.float64]
# objective(X (B, d)) -> (objective (B,), violation (B,) >= 0, 0 = feasible)
BatchObjective = Callable[[Array], tuple[Array, Array]]


@dataclass(frozen=True)
class CuckooSettings:
    nests: int = 200
    iterations: int = 100
    pa: float = 0.25  # discovery probability p_a
    alpha: float | None = None  # Lévy step factor; None: 1.0 for "best", 0.01 for "span"
    beta: float = 1.5  # Lévy exponent, in [1, 2]
    seed: int = 1
    step_scale: str = "best"  # "best": alpha L (X - X_best); "span": alpha L (upper - lower)

    def __post_init__(self) -> None:
        if self.step_scale not in ("span", "best"):
            raise ConfigError(f"cuckoo search step_scale = {self.step_scale!r}: must be span or best")
        if self.alpha is None:
            object.__setattr__(self, "alpha", 1.0 if self.step_scale == "best" else 0.01)
        checks = [("nests", self.nests >= 3, "an integer >= 3"),
                  ("iterations", self.iterations >= 1, "an integer >= 1"),
                  ("pa", 0.0 <= self.pa <= 1.0, "in [0, 1]"),
                  ("alpha", 0.0 < self.alpha <= 10.0, "in (0, 10]"),  # type: ignore[operator]
                  ("beta", 1.0 <= self.beta <= 2.0, "in [1, 2]"),
                  ("seed", self.seed >= 0, "an integer >= 0")]
        for name, ok, allowed in checks:
            value = getattr(self, name)
            if not ok or not np.isfinite(value):
                raise ConfigError(f"cuckoo search {name} = {value!r}: must be {allowed}")


@dataclass(frozen=True)
class Generation:
    index: int
    best_objective: float
    best_violation: float
    mean_objective: float
    evaluations: int  # cumulative


@dataclass
class CuckooResult:
    best_x: Array
    best_objective: float
    best_violation: float
    history: list[Generation] = field(default_factory=list)
    evaluations: int = 0


def mantegna_phi(beta: float) -> float:
    """Eq. 28: the scale of Mantegna's u, so that u / |v|^(1/beta) is Lévy-stable.

    Parameters
    ----------
    beta : float
        The Lévy exponent, in [1, 2].

    Returns
    -------
    float
        sigma_u.
    """
    return float((gamma(1 + beta) * sin(pi * beta / 2)
                  / (gamma((1 + beta) / 2) * beta * 2 ** ((beta - 1) / 2))) ** (1 / beta))


def levy_steps(rng: np.random.Generator, shape: tuple[int, ...], beta: float) -> Array:
    """Eq. 27: Mantegna's Lévy-distributed steps.

    Parameters
    ----------
    rng : numpy.random.Generator
        The search's generator.
    shape : tuple of int
        The steps' shape (nests, d).
    beta : float
        The Lévy exponent, in [1, 2].

    Returns
    -------
    ndarray
        u / |v|^(1/beta), u ~ N(0, sigma_u^2), v ~ N(0, 1).
    """
    u = rng.standard_normal(shape) * mantegna_phi(beta)
    v = rng.standard_normal(shape)
    return np.asarray(u / np.abs(v) ** (1 / beta))


def better(f_new: Array, v_new: Array, f_old: Array, v_old: Array) -> NDArray[np.bool_]:
    """The feasibility rule (Deb's): which new points replace the old.

    Parameters
    ----------
    f_new, v_new : ndarray
        Objective and constraint violation (0 = feasible) of the new points.
    f_old, v_old : ndarray
        The same of the points they compete with.

    Returns
    -------
    ndarray of bool
        Feasible beats infeasible; two feasible compare objectives, two infeasible violations.
    """
    both_feasible = (v_new <= 0) & (v_old <= 0)
    return np.where(both_feasible, f_new < f_old,
                    np.where((v_new <= 0) | (v_old <= 0), v_new <= 0, v_new < v_old))


def _best_index(f: Array, v: Array) -> int:
    feasible = v <= 0
    if feasible.any():
        return int(np.flatnonzero(feasible)[np.argmin(f[feasible])])
    return int(np.argmin(v))


def _keep_better(objective: BatchObjective, proposal: Array, rows: NDArray[np.intp], nests: Array, f: Array,
                 v: Array) -> int:
    """The proposals for nests ``rows`` evaluated; each better one replaces its nest (in place).
    Returns the evaluations made."""
    f_new, v_new = objective(proposal)
    take = better(f_new, v_new, f[rows], v[rows])
    nests[rows[take]], f[rows[take]], v[rows[take]] = proposal[take], f_new[take], v_new[take]
    return len(rows)


def cuckoo_search(objective: BatchObjective, lower: Array, upper: Array,
                  settings: CuckooSettings = CuckooSettings(),
                  progress: Callable[[Generation], None] | None = None) -> CuckooResult:
    """Cuckoo search (paper sec. 3, eqs. 25-28; Yang and Deb): minimise a batch objective over a box.

    Parameters
    ----------
    objective : callable
        Maps candidates (B, d) to (objective (B,), violation (B,)), one call per generation's batch.
    lower, upper : (d,) array_like
        The search box.
    settings : CuckooSettings, optional
        Nests, iterations, discovery rate pa, step scale alpha, Lévy beta, seed.
    progress : callable, optional
        Called with each ``Generation`` as it ends.

    Returns
    -------
    CuckooResult
        The best point, its objective and violation, and the history per generation;
        reproducible for a seed.
    """
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    if lo.shape != hi.shape or lo.ndim != 1 or not np.all(hi > lo):
        raise ConfigError("cuckoo search bounds: need 1-D lower < upper of one length")
    rng = np.random.default_rng(settings.seed)
    span = hi - lo
    n, d = settings.nests, lo.size
    nests = lo + rng.random((n, d)) * span
    f, v = objective(nests)
    evaluations = n
    result = CuckooResult(nests[0].copy(), float("inf"), float("inf"))

    def record(index: int) -> None:
        b = _best_index(f, v)
        result.best_x, result.best_objective, result.best_violation = nests[b].copy(), float(f[b]), float(v[b])
        finite = f[np.isfinite(f)]
        gen = Generation(index, float(f[b]), float(v[b]),
                         float(finite.mean()) if finite.size else float("inf"), evaluations)
        result.history.append(gen)
        if progress is not None:
            progress(gen)

    record(0)
    for it in range(1, settings.iterations + 1):
        # 1. Lévy flights (eq. 26)
        scale = span if settings.step_scale == "span" else nests - result.best_x
        alpha = float(settings.alpha)  # type: ignore[arg-type]
        proposal = np.clip(nests + alpha * levy_steps(rng, (n, d), settings.beta) * scale, lo, hi)
        evaluations += _keep_better(objective, proposal, np.arange(n), nests, f, v)
        # 2. discovery of a fraction p_a of the eggs (eq. 25)
        mask = rng.random((n, d)) < settings.pa
        step = rng.random((n, 1)) * (nests[rng.permutation(n)] - nests[rng.permutation(n)])
        changed = mask.any(axis=1)
        if changed.any():
            proposal = np.clip(nests[changed] + (step * mask)[changed], lo, hi)
            evaluations += _keep_better(objective, proposal, np.flatnonzero(changed), nests, f, v)
        record(it)
    result.evaluations = evaluations
    return result
