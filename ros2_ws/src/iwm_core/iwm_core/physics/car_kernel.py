"""Numba kernel of a ``car.Mechanism``'s physics: one RK4 step and the outputs.

The same sampled-data conventions as ``kernel`` (the quarter car's): the damper commands held
over a step (zero-order hold), a slot's force c v + u limited to |F| <= f_max, the road
inputs linear between the step's ends, the SRM's pull on each corner's gap following the
rotor angle at every RK4 stage (every corner's motor at the same angle: the four run at one
speed; their relative phase is not modelled). The rows are dense: a full car's 20 springs on
19 coordinates are 380 products a pass, a few microseconds a step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from iwm_core.physics.kernel import GAP_CLOSED, NOT_FINITE

__all__ = ["CarPhysics", "car_outputs", "car_step"]

class CarPhysics(NamedTuple):
    """A mechanism's arrays as the step reads them (SI); see ``car.Mechanism``."""

    inv_inertia: np.ndarray  # (n,)
    spring_rows: np.ndarray  # (springs, n)
    spring_road: np.ndarray  # (springs, roads)
    spring_k: np.ndarray  # (springs,)
    damper_rows: np.ndarray  # (dampers, n)
    force_limit: np.ndarray  # (dampers,) N
    gap_rows: np.ndarray  # (gaps, n)
    radial_weights: np.ndarray  # (groups, samples), see ``srm.radial_force_tables``; (0, 0): off
    radial_c2: np.ndarray  # (groups,)
    gap: float  # l_g (m)
    tab_rate: float  # table samples per second
    out_acc: np.ndarray  # (outputs, n): outputs = out_acc @ a + out_pos @ x + out_road @ z
    out_pos: np.ndarray  # (outputs, n)
    out_road: np.ndarray  # (outputs, roads)


@njit(cache=True, error_model="numpy")
def _accelerations(p, x, v, z, t, coeff, push, acc, status):
    n = x.shape[0]
    for i in range(n):
        acc[i] = 0.0
    for s in range(p.spring_k.shape[0]):
        q = 0.0
        for j in range(n):
            q += p.spring_rows[s, j] * x[j]
        for r in range(z.shape[0]):
            q -= p.spring_road[s, r] * z[r]
        f = p.spring_k[s] * q
        for j in range(n):
            acc[j] -= p.spring_rows[s, j] * f
    forced = push.shape[0] > 0
    for d in range(p.damper_rows.shape[0]):
        rate = 0.0
        for j in range(n):
            rate += p.damper_rows[d, j] * v[j]
        f = coeff[d] * rate + (push[d] if forced else 0.0)
        f = min(max(f, -p.force_limit[d]), p.force_limit[d])
        for j in range(n):
            acc[j] -= p.damper_rows[d, j] * f
    samples = p.radial_weights.shape[1]
    if samples > 0:
        gap2 = p.gap * p.gap
        k_tab = int(p.tab_rate * t) % samples
        for g in range(p.gap_rows.shape[0]):
            eps = 0.0
            for j in range(n):
                eps += p.gap_rows[g, j] * x[j]
            pull = 0.0
            for m in range(p.radial_c2.shape[0]):
                room = gap2 - eps * eps * p.radial_c2[m]
                if room <= 0.0:
                    status[0] |= GAP_CLOSED
                    room = 1e-3 * gap2
                pull += p.radial_weights[m, k_tab] * eps / room
            for j in range(n):
                acc[j] += p.gap_rows[g, j] * pull
    for i in range(n):
        acc[i] *= p.inv_inertia[i]


@njit(cache=True, error_model="numpy")
def car_step(p, x, v, z0, z1, t, dt, coeff, push, work, status):
    """Advance ``x``, ``v`` (n,) in place by ``dt`` (s) from ``t`` (classic RK4).

    Parameters
    ----------
    p : CarPhysics
        The mechanism.
    x, v : (n,) float64
        Generalised positions (m, rad) and velocities, updated in place.
    z0, z1 : (roads,) float64
        Road heights (m) at t and t + dt, linear in between.
    t, dt : float
        Time and step (s).
    coeff, push : (dampers,), (dampers,) or (0,) float64
        Coefficients (N s/m) and actuator forces (N), held over the step.
    work : (9, n) float64
        Scratch; on return row 0 holds the accelerations and row 8 the positions at t.
    status : (1,) int64
        OR'ed with GAP_CLOSED, set to NOT_FINITE where it applies.
    """
    n = x.shape[0]
    half = 0.5 * dt
    zm = 0.5 * (z0 + z1)
    work[8] = x
    _accelerations(p, x, v, z0, t, coeff, push, work[0], status)
    work[4] = x + half * v
    work[5] = v + half * work[0]
    _accelerations(p, work[4], work[5], zm, t + half, coeff, push, work[1], status)
    work[4] = x + half * work[5]
    work[6] = v + half * work[1]
    _accelerations(p, work[4], work[6], zm, t + half, coeff, push, work[2], status)
    work[4] = x + dt * work[6]
    work[7] = v + dt * work[2]
    _accelerations(p, work[4], work[7], z1, t + dt, coeff, push, work[3], status)
    total = 0.0
    for i in range(n):
        x[i] += dt / 6.0 * (v[i] + 2.0 * (work[5, i] + work[6, i]) + work[7, i])
        v[i] += dt / 6.0 * (work[0, i] + 2.0 * (work[1, i] + work[2, i]) + work[3, i])
        total += x[i] + v[i]
    if not np.isfinite(total):
        status[0] = NOT_FINITE


@njit(cache=True, error_model="numpy")
def car_outputs(p, work, z0, out):
    """The outputs at the start of the step ``car_step`` just took.

    Parameters
    ----------
    p : CarPhysics
        The mechanism and its output rows.
    work : (9, n) float64
        ``car_step``'s scratch after the step.
    z0 : (roads,) float64
        Road heights (m) at the step's start.
    out : (outputs,) float64
        Receives the outputs (SI).
    """
    for o in range(out.shape[0]):
        y = 0.0
        for j in range(work.shape[1]):
            y += p.out_acc[o, j] * work[0, j] + p.out_pos[o, j] * work[8, j]
        for r in range(z0.shape[0]):
            y += p.out_road[o, r] * z0[r]
        out[o] = y
