"""Numba kernels of the quarter car's physics: one fixed-step RK4 step over a block of lanes.

The state is laid out as structure of arrays: ``x[i, lane]`` is body i of that lane, so every
loop over lanes is contiguous and compiles to SIMD. The plant node steps one lane;
``sim.batch_kernel.run_batch`` cuts B candidates into blocks of lanes and calls the same step,
so a node's step and a batch's are one piece of code.

Sampled-data conventions, shared by every caller:
- the damper commands are held over a step (zero-order hold, as a real semi-active
  damper driven by a 1 kHz controller): a slot's force is c * relative velocity + u, with
  c the coefficient and u the actuator force (0 for a semi-active damper), limited to
  |F| <= f_max;
- the road height is linear between the samples at the step's ends (first-order hold);
- the radial force follows the rotor angle continuously (evaluated at every RK4 stage).

Floating point is strict IEEE (no fast-math): each lane's arithmetic is then the same
whether it is compiled scalar or as SIMD, so a run's bits do not depend on its batch, its
block size or its lane (tested).

Status codes: OK, GAP_CLOSED (|epsilon cos beta_k| reached l_g), NOT_FINITE.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from iwm_core.physics.indices import AXLE, BODY, ROTOR, STATOR, TYRE

__all__ = ["GAP_CLOSED", "NOT_FINITE", "N_OUTPUTS", "OK", "WORK_ROWS", "BatchPhysics", "Physics", "plant_step",
           "rk4_step", "step_outputs"]

OK = 0
GAP_CLOSED = 1
NOT_FINITE = 2
N_OUTPUTS = 4  # SMA, TD, SD, MGD
WORK_ROWS = 10  # rk4_step's scratch: 4 stage accelerations, stage positions, 3 stage velocities, x(t), radial pull


class Physics(NamedTuple):
    """A block of L parameter sets of one model as the step reads them (SI): the
    per-candidate arrays carry a trailing lane axis, the topology and motor are shared. A new
    force adds its arrays here and its term in ``_accelerations``."""

    inv_mass: np.ndarray  # (n, L) 1 / mass (1/kg)
    spring_k: np.ndarray  # (springs, L) stiffness (N/m)
    spring_ends: np.ndarray  # (springs, 2) int64: upper and lower body, lower -1 for the road
    damper_ends: np.ndarray  # (dampers, 2) int64: upper and lower body
    force_limit: np.ndarray  # (dampers, L) |force| limit (N)
    idx: np.ndarray  # (5,) int64 body positions, read with ``indices.BODY`` ... ``STATOR``
    radial_weights: np.ndarray  # (groups, samples) SRM table, see ``srm.radial_force_tables``
    radial_c2: np.ndarray  # (groups,) cos^2 of each phase group's angle
    gap: float  # nominal air gap l_g (m)
    tab_rate: np.ndarray  # (L,) table samples per second (the rotor's electrical speed)


class BatchPhysics(NamedTuple):
    """``Physics`` of B parameter sets with the candidate axis first: ``inv_mass`` (B, n),
    ``spring_k`` (B, springs), ``force_limit`` (B, dampers), ``tab_rate`` (B,)."""

    inv_mass: np.ndarray
    spring_k: np.ndarray
    spring_ends: np.ndarray
    damper_ends: np.ndarray
    force_limit: np.ndarray
    idx: np.ndarray
    radial_weights: np.ndarray
    radial_c2: np.ndarray
    gap: float
    tab_rate: np.ndarray


@njit(cache=True, inline="always", error_model="numpy")
def _accelerations(w, pos, vel, acc, z0, z1, where, t, coeff, push, p, lanes, status):
    """Accelerations (m/s^2) into row ``acc`` of ``w`` from positions/velocities in rows
    ``pos``/``vel``, road at ``z0`` (where 0), the mean of ``z0`` and ``z1`` (1) or ``z1``
    (2). Element lists, not matrices: a 5-DOF chain has 5 springs, not 25 stiffness
    entries. The SRM's net radial pull on the rotor (eqs. 17-18), summed over phases:
    2 delta eps sum_k T_k c_k^2 / (lane^2 - eps^2 c_k^2), c_k = cos(beta_k), phases grouped by
    c_k^2 (the table holds 2 delta sum T_k c_k^2 per group); where |eps c_k| reaches l_g the
    lane's status gets GAP_CLOSED and the force is capped."""
    n = p.inv_mass.shape[0]
    for i in range(n):
        for lane in range(lanes):
            w[acc, i, lane] = 0.0
    for s in range(p.spring_k.shape[0]):
        upper = p.spring_ends[s, 0]
        lower = p.spring_ends[s, 1]
        if lower >= 0:
            for lane in range(lanes):
                force = p.spring_k[s, lane] * (w[pos, upper, lane] - w[pos, lower, lane])
                w[acc, upper, lane] -= force
                w[acc, lower, lane] += force
        else:  # the tyre on the road
            for lane in range(lanes):
                z = z0[lane] if where == 0 else (z1[lane] if where == 2 else 0.5 * (z0[lane] + z1[lane]))
                w[acc, upper, lane] -= p.spring_k[s, lane] * (w[pos, upper, lane] - z)
    forced = push.shape[0] > 0
    for d in range(p.damper_ends.shape[0]):
        upper = p.damper_ends[d, 0]
        lower = p.damper_ends[d, 1]
        for lane in range(lanes):
            force = coeff[d, lane] * (w[vel, upper, lane] - w[vel, lower, lane])
            if forced:
                force += push[d, lane]
            limit = p.force_limit[d, lane]
            force = min(max(force, -limit), limit)
            w[acc, upper, lane] -= force
            w[acc, lower, lane] += force
    samples = p.radial_weights.shape[1]
    if samples > 0:
        rotor = p.idx[ROTOR]
        stator = p.idx[STATOR]
        gap2 = p.gap * p.gap
        wrap = samples - 1 if samples & (samples - 1) == 0 else -1  # a power of two: a mask, not a division
        for lane in range(lanes):
            w[9, 0, lane] = 0.0
        for m in range(p.radial_c2.shape[0]):
            c2 = p.radial_c2[m]
            for lane in range(lanes):
                turns = int(p.tab_rate[lane] * t)  # t >= 0: a non-negative sample count
                k_tab = turns & wrap if wrap >= 0 else turns % samples
                eps = w[pos, rotor, lane] - w[pos, stator, lane]
                room = gap2 - eps * eps * c2
                if room <= 0.0:
                    status[lane] |= GAP_CLOSED
                    room = 1e-3 * gap2
                w[9, 0, lane] += p.radial_weights[m, k_tab] * eps / room
        for lane in range(lanes):
            w[acc, rotor, lane] += w[9, 0, lane]
            w[acc, stator, lane] -= w[9, 0, lane]
    for i in range(n):
        for lane in range(lanes):
            w[acc, i, lane] *= p.inv_mass[i, lane]


@njit(cache=True, inline="always", error_model="numpy")
def rk4_step(x, v, z0, z1, t, dt, coeff, push, p, work, lanes, status):
    """Advance positions ``x`` and velocities ``v`` of ``lanes`` lanes in place by ``dt`` (s) from ``t``.

    Parameters
    ----------
    x, v : (n, L) float64
        Positions (m) and velocities (m/s), updated in place.
    z0, z1 : (L,) float64
        Road height (m) at t and t + dt; linear in between (first-order hold).
    t, dt : float
        Time (s) at the start of the step, step (s).
    coeff : (dampers, L) float64
        Damper coefficients (N s/m), held over the step.
    push : (dampers, L) or (0, L) float64
        Actuator forces (N) beside the dampers, held over the step; empty for semi-active
        dampers (no force added: the semi-active step, to the last bit and the same speed).
    p : Physics
        The block's arrays.
    work : (WORK_ROWS, n, L) float64
        Scratch; on return row 0 holds the accelerations and row 8 the positions at the
        start of the step (time t), from which ``step_outputs`` forms the outputs at t.
    lanes : int
        Lanes in use (<= L).
    status : (L,) int64
        Each lane's status, OR'ed with GAP_CLOSED and set to NOT_FINITE where it applies.
    """
    n = p.inv_mass.shape[0]
    half = 0.5 * dt
    # rows: 0-3 stage accelerations, 4 stage positions, 5-7 stage velocities, 8 x(t), 9 scratch
    for i in range(n):
        for lane in range(lanes):
            work[8, i, lane] = x[i, lane]
            work[4, i, lane] = x[i, lane]
            work[5, i, lane] = v[i, lane]
    _accelerations(work, 4, 5, 0, z0, z1, 0, t, coeff, push, p, lanes, status)
    for i in range(n):
        for lane in range(lanes):
            work[4, i, lane] = x[i, lane] + half * v[i, lane]
            work[6, i, lane] = v[i, lane] + half * work[0, i, lane]
    _accelerations(work, 4, 6, 1, z0, z1, 1, t + half, coeff, push, p, lanes, status)
    for i in range(n):
        for lane in range(lanes):
            work[4, i, lane] = x[i, lane] + half * work[6, i, lane]
            work[7, i, lane] = v[i, lane] + half * work[1, i, lane]
    _accelerations(work, 4, 7, 2, z0, z1, 1, t + half, coeff, push, p, lanes, status)
    for i in range(n):
        for lane in range(lanes):
            work[4, i, lane] = x[i, lane] + dt * work[7, i, lane]
            work[5, i, lane] = v[i, lane] + dt * work[2, i, lane]
    _accelerations(work, 4, 5, 3, z0, z1, 2, t + dt, coeff, push, p, lanes, status)
    sixth = dt / 6.0
    for lane in range(lanes):
        work[9, 1, lane] = 0.0
    for i in range(n):
        for lane in range(lanes):
            x[i, lane] += sixth * (v[i, lane] + 2.0 * (work[6, i, lane] + work[7, i, lane]) + work[5, i, lane])
            v[i, lane] += sixth * (work[0, i, lane] + 2.0 * (work[1, i, lane] + work[2, i, lane]) + work[3, i, lane])
            work[9, 1, lane] += x[i, lane] + v[i, lane]
    for lane in range(lanes):
        if not np.isfinite(work[9, 1, lane]):
            status[lane] = NOT_FINITE


@njit(cache=True, inline="always", error_model="numpy")
def step_outputs(work, z0, idx, out, lanes):
    """SMA, TD, SD, MGD at the start of the step ``rk4_step`` just took.

    Parameters
    ----------
    work : (WORK_ROWS, n, L) float64
        ``rk4_step``'s scratch after the step (row 0 accelerations, row 8 positions at t).
    z0 : (L,) float64
        Road height (m) at the step's start.
    idx : (5,) int64
        Body positions (``indices.BODY`` ... ``STATOR``).
    out : (N_OUTPUTS, L) float64
        Receives SMA (m/s^2), TD, SD, MGD (m) of each lane.
    lanes : int
        Lanes in use.
    """
    body, axle, tyre, rotor, stator = idx[BODY], idx[AXLE], idx[TYRE], idx[ROTOR], idx[STATOR]
    for lane in range(lanes):
        out[0, lane] = work[0, body, lane]  # SMA
        out[1, lane] = work[8, tyre, lane] - z0[lane]  # TD
        out[2, lane] = work[8, body, lane] - work[8, axle, lane]  # SD
        out[3, lane] = work[8, rotor, lane] - work[8, stator, lane]  # MGD


@njit(cache=True, error_model="numpy")
def plant_step(x, v, z0, z1, t, dt, coeff, push, p, work, status, out):
    """The plant node's step: ``rk4_step`` and ``step_outputs`` on one lane, in one call
    (a call from Python costs its arguments' type dispatch, several microseconds).

    Parameters
    ----------
    x, v, z0, z1, t, dt, coeff, push, p, work
        As ``rk4_step``'s, with L = 1.
    status : (1,) int64
        Receives the step's status (OK, GAP_CLOSED or NOT_FINITE).
    out : (N_OUTPUTS, 1) float64
        Receives SMA, TD, SD, MGD at the step's start, as ``step_outputs``'s.
    """
    status[0] = OK
    rk4_step(x, v, z0, z1, t, dt, coeff, push, p, work, 1, status)
    step_outputs(work, z0, p.idx, out, 1)
