"""The semi-active ceiling: what any dissipative damper pair can reach on one known road.

A semi-active law, however clever, ends up commanding a coefficient trajectory c(t) within
[c_min, c_max] for each damper. Optimising the trajectory itself on a road known in advance
(non-causal, full preview) therefore bounds every semi-active law on that road: none can
do better than the best c(t). The bound here is that optimum, found by L-BFGS-B over the
2 N coefficients of N steps with the gradient of a discrete adjoint (scipy's optimiser; the
forward and adjoint passes compiled with numba).

The plant is the linearised one of ``bounds.ActiveModel`` (the radial force as its mean
negative stiffness), discretised exactly for a force held over each step (zero-order
hold, ``scipy.linalg.expm``) with the road velocity constant over a step (the road is linear
between its samples, as in the kernel): s_{k+1} = A s_k + B u_k + G zdot_k, y_k = C s_k +
D u_k, u_k = c_k * (L s_k), L s the dampers' relative velocities. A damper's force is
sampled at the step's start, so a step of 0.25 ms keeps the discretisation's own error
below 1 % (the passive run in this model against the exact stationary RMS: tested).
Two relaxations, each only enlarging what the trajectory may do, keep it a bound: no force
limit f_max, and no limit on how fast c changes.

The objective is the worst of the four mean squares relative to a target's (the paper's
Table 5 point by default), smoothed as a p-norm (p = 16): below 1, the target is inside
what a semi-active pair can do on this road. The optimiser is local; the trajectory starts
from a given one (the best known law's), so the ceiling is at least that law.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from iwm_core.control.bounds import ActiveModel
from iwm_core.control.preview import sampled_model

__all__ = ["CeilingModel", "CeilingResult", "ceiling_model", "optimise_ceiling"]

Array = NDArray[np.float64]
P_NORM = 16.0  # the smooth maximum's exponent


@dataclass(frozen=True)
class CeilingModel:
    """The discretised linear plant with damper-force inputs, on one road."""

    a: Array  # (m, m)
    b: Array  # (m, nd)
    g: Array  # (m,)
    c: Array  # (4, m)
    d: Array  # (4, nd)
    rel: Array  # (nd, m): relative velocity across each damper
    road_velocity: Array  # (N,) m/s, over each step
    dt: float  # s

    @property
    def steps(self) -> int:
        return int(self.road_velocity.size)


def ceiling_model(active: ActiveModel, heights: Array, dt: float) -> CeilingModel:
    """The plant of ``active`` discretised at ``dt`` on a road of heights at the steps' ends.

    Parameters
    ----------
    active : ActiveModel
        The linearised plant with force inputs.
    heights : (N + 1,) ndarray
        Road heights (m), spacing ``dt``.
    dt : float
        Step (s).

    Returns
    -------
    CeilingModel
        The exact zero-order-hold discretisation for the forces and the road velocity.
    """
    sampled = sampled_model(active, dt)  # the preview law's exact discretisation, the same one
    m, nd = sampled.bd.shape
    rel = np.zeros((nd, m))
    rel[:, active.n:] = active.incidence
    return CeilingModel(np.ascontiguousarray(sampled.ad), np.ascontiguousarray(sampled.bd),
                        np.ascontiguousarray(sampled.gd), active.c.copy(), active.d.copy(), rel,
                        np.diff(np.asarray(heights, float)) / dt, dt)


@njit(cache=True)
def _forward(a, b, g, c, d, rel, w, coeff, states, outputs):
    n_steps, m = w.shape[0], a.shape[0]
    s = np.zeros(m)
    for k in range(n_steps):
        states[k] = s
        u = coeff[k] * (rel @ s)
        outputs[k] = c @ s + d @ u
        s = a @ s + b @ u + g * w[k]


@njit(cache=True)
def _backward(a, b, c, d, rel, coeff, states, out_grad, grad):
    n_steps, m = states.shape[0], a.shape[0]
    lam = np.zeros(m)  # dF/ds_{k+1}
    for k in range(n_steps - 1, -1, -1):
        v_rel = rel @ states[k]
        du = d.T @ out_grad[k] + b.T @ lam  # dF/du_k
        grad[k] = du * v_rel
        lam = c.T @ out_grad[k] + a.T @ lam + rel.T @ (coeff[k] * du)


def mean_squares(model: CeilingModel, coeff: Array) -> Array:
    """Mean squares of SMA, TD, SD, MGD under a coefficient trajectory.

    Parameters
    ----------
    model : CeilingModel
        Plant and road.
    coeff : (N, nd) ndarray
        Each damper's coefficient over each step (N s/m).

    Returns
    -------
    (4,) ndarray
        (m/s^2)^2, m^2, m^2, m^2.
    """
    states = np.zeros((model.steps, model.a.shape[0]))
    outputs = np.zeros((model.steps, 4))
    _forward(model.a, model.b, model.g, model.c, model.d, model.rel, model.road_velocity,
             np.ascontiguousarray(coeff, dtype=np.float64), states, outputs)
    return np.asarray(np.mean(outputs ** 2, axis=0))


@dataclass(frozen=True)
class CeilingResult:
    coefficients: Array  # (N, nd) the optimal trajectory (N s/m)
    mean_squares: Array  # (4,) under it
    start_mean_squares: Array  # (4,) under the starting trajectory
    iterations: int
    objective: float  # worst mean square relative to the target's (smoothed); < 1: target inside


def _objective(model: CeilingModel, target: Array, scale: Array, last: list[float]
               ) -> Callable[[Array], tuple[float, Array]]:
    """The p-norm of the mean squares over ``target`` and its adjoint gradient, of the scaled
    coefficients (the last value kept in ``last[0]``)."""
    n_steps, nd = model.steps, model.b.shape[1]
    states, outputs = np.zeros((n_steps, model.a.shape[0])), np.zeros((n_steps, 4))
    out_grad, grad = np.zeros((n_steps, 4)), np.zeros((n_steps, nd))

    def objective(scaled: Array) -> tuple[float, Array]:
        coeff = (scaled * scale).reshape(n_steps, nd)
        _forward(model.a, model.b, model.g, model.c, model.d, model.rel, model.road_velocity, coeff, states,
                 outputs)
        ratio = np.mean(outputs ** 2, axis=0) / target
        total = float(np.sum(ratio ** P_NORM))
        value = total ** (1.0 / P_NORM)
        # d value / d ratio_i = value^(1-p) ratio_i^(p-1); d ratio_i / d y_ik = 2 y_ik / (N target_i)
        weight = value ** (1.0 - P_NORM) * ratio ** (P_NORM - 1.0) * 2.0 / (n_steps * target)
        out_grad[:] = outputs * weight[None, :]
        _backward(model.a, model.b, model.c, model.d, model.rel, coeff, states, out_grad, grad)
        last[0] = value
        return value, grad.ravel() * scale
    return objective


def optimise_ceiling(model: CeilingModel, start: Array, c_min: Array, c_max: Array, target_ms: Array, *,
                     iterations: int = 300, progress: Callable[[int, float], None] | None = None) -> CeilingResult:
    """The best coefficient trajectory on the model's road for a target of mean squares.

    Parameters
    ----------
    model : CeilingModel
        Plant and road.
    start : (N, nd) ndarray
        The trajectory to start from (N s/m), e.g. the best known law's; clipped to the range.
    c_min, c_max : (nd,) ndarray
        The dampers' coefficient range (N s/m).
    target_ms : (4,) ndarray
        Mean squares of SMA, TD, SD, MGD the objective is relative to.
    iterations : int, default 300
        L-BFGS-B's iteration budget.
    progress : callable, optional
        Called with (iteration, objective) after each iteration.

    Returns
    -------
    CeilingResult
        The trajectory, its mean squares and the objective.
    """
    from scipy.optimize import Bounds, minimize

    n_steps, nd = model.steps, model.b.shape[1]
    lo, hi = np.broadcast_to(c_min, (n_steps, nd)), np.broadcast_to(c_max, (n_steps, nd))
    x0 = np.clip(np.asarray(start, float), lo, hi)
    # the optimiser's variables: coefficients over c_max, of order 1 (L-BFGS-B's tolerances
    # are absolute; in N s/m a gradient of 1e-5 per variable would already stop it)
    scale = np.broadcast_to(np.asarray(c_max, float), (n_steps, nd)).ravel()
    count, last = [0], [np.nan]
    objective = _objective(model, np.asarray(target_ms, float), scale, last)

    def callback(xk: Array) -> None:  # after an iteration, whose last evaluation was at xk
        count[0] += 1
        if progress is not None:
            progress(count[0], last[0])

    result = minimize(objective, x0.ravel() / scale, jac=True, method="L-BFGS-B",
                      bounds=Bounds(lo.ravel() / scale, hi.ravel() / scale),
                      options={"maxiter": iterations, "ftol": 1e-12, "gtol": 1e-10}, callback=callback)
    best = (result.x * scale).reshape(n_steps, nd)
    return CeilingResult(best, mean_squares(model, best), mean_squares(model, x0), int(result.nit), float(result.fun))
