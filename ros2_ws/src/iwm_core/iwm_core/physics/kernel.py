"""Numba kernels: one fixed-step RK4 step, and the run loop built on it (single or batched).

``rk4_step`` is the step the plant node calls every millisecond; ``run_batch`` advances
many parameter sets at once (one thread per candidate block) by calling the same step.

Sampled-data conventions, shared by every caller:
- the damper commands are held over a step (zero-order hold, as a real semi-active
  damper driven by a 1 kHz controller): a slot's force is c * relative velocity + u, with
  c the coefficient and u the actuator force (0 for a semi-active damper), limited to
  |F| <= f_max;
- the road height is linear between the samples at the step's ends (first-order hold);
- the radial force follows the rotor angle continuously (evaluated at every RK4 stage).

Status codes: OK, GAP_CLOSED (|epsilon cos beta_k| reached l_g), NOT_FINITE.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from iwm_core.control.law_ids import FORCE_LAWS
from iwm_core.control.laws import PASSIVE, command_dampers
from iwm_core.physics.indices import AXLE, BODY, ROTOR, STATOR, TYRE

__all__ = ["GAP_CLOSED", "NOT_FINITE", "N_OUTPUTS", "OK", "BatchControl", "BatchPhysics", "BatchRecord",
           "Physics", "radial_pull", "rk4_step", "run_batch", "step_outputs"]

FORCE_LAWS_TUPLE = tuple(sorted(FORCE_LAWS))  # as numba reads it (a tuple of constants, not a set)
OK = 0
GAP_CLOSED = 1
NOT_FINITE = 2
N_OUTPUTS = 4  # SMA, TD, SD, MGD
# Fast-math without the no-NaN/no-Inf assumptions, so the finiteness check survives.
_FAST = {"contract", "reassoc", "nsz", "arcp"}


class Physics(NamedTuple):
    """One parameter set as the kernel reads it (SI). A new force adds its arrays here and
    its term in ``_accelerations``; ``plant.KernelArrays.physics`` fills it."""

    inv_mass: np.ndarray  # (n,) 1 / mass (1/kg)
    spring_k: np.ndarray  # (springs,) stiffness (N/m)
    spring_ends: np.ndarray  # (springs, 2) int64: upper and lower body, lower -1 for the road
    damper_ends: np.ndarray  # (dampers, 2) int64: upper and lower body
    force_limit: np.ndarray  # (dampers,) |force| limit (N)
    idx: np.ndarray  # (5,) int64 body positions, read with ``indices.BODY`` ... ``STATOR``
    radial_weights: np.ndarray  # (groups, samples) SRM table, see ``srm.radial_force_tables``
    radial_c2: np.ndarray  # (groups,) cos^2 of each phase group's angle
    gap: float  # nominal air gap l_g (m)
    tab_rate: float  # table samples per second (the rotor's electrical speed)


class BatchPhysics(NamedTuple):
    """``Physics`` of B parameter sets of one model: ``inv_mass``, ``spring_k`` and
    ``force_limit`` carry a leading axis B, ``tab_rate`` (the speed's) is one per candidate;
    the topology and the motor are shared."""

    inv_mass: np.ndarray  # (B, n)
    spring_k: np.ndarray  # (B, springs)
    spring_ends: np.ndarray
    damper_ends: np.ndarray
    force_limit: np.ndarray  # (B, dampers)
    idx: np.ndarray
    radial_weights: np.ndarray
    radial_c2: np.ndarray
    gap: float
    tab_rate: np.ndarray  # (B,)


class BatchControl(NamedTuple):
    """The laws of B candidates: each one's law id (B,) and gains (B, gains), the delay
    (steps) of the state they see, and the passive coefficients and coefficient range
    (B, dampers), N s/m."""

    law: np.ndarray  # (B,) int64
    gains: np.ndarray
    delay_steps: int
    passive: np.ndarray
    c_min: np.ndarray
    c_max: np.ndarray


class BatchRecord(NamedTuple):
    """What ``run_batch`` writes: ``sums[b, s, o]`` the sum of squares of output o over
    segment s (steps up to ``segment_ends[s]``, exclusive); ``outputs[b]``/``coeffs[b]`` the
    per-step outputs and commanded coefficients, ``forces[b]``/``velocities[b]`` each slot's
    force (N, limited) and relative velocity (m/s) at the step's start, all when their second
    axis has length n_steps (length 0: not recorded); ``status[b]`` the status code;
    ``steps_done[b]`` the steps taken (a failed step counts: its outputs at the step's start
    are valid)."""

    segment_ends: np.ndarray
    sums: np.ndarray
    outputs: np.ndarray
    coeffs: np.ndarray
    forces: np.ndarray
    velocities: np.ndarray
    status: np.ndarray
    steps_done: np.ndarray


@njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def radial_pull(eps, t, p):
    """The SRM's net radial force on the rotor at a rotor-stator offset (eqs. 17-18).

    Summed over phases: 2 delta eps sum_k T_k c_k^2 / (l^2 - eps^2 c_k^2), c_k = cos(beta_k);
    phases are grouped by c_k^2 (the table holds 2 delta sum T_k c_k^2 per group).

    Parameters
    ----------
    eps : float
        Rotor minus stator vertical position (m).
    t : float
        Time (s): the rotor angle advances at ``p.tab_rate`` table samples per second.
    p : Physics
        The parameter set (its radial-force tables and air gap).

    Returns
    -------
    pull : float
        Force on the rotor (N, positive upwards; the stator takes -pull).
    status : int
        GAP_CLOSED when |eps cos beta_k| reached l_g for a phase (the force is then capped), else OK.
    """
    status = OK
    k_tab = int(p.tab_rate * t) % p.radial_weights.shape[1]
    pull = 0.0
    for m in range(p.radial_c2.shape[0]):
        room = p.gap * p.gap - eps * eps * p.radial_c2[m]
        if room <= 0.0:
            status = GAP_CLOSED
            room = 1e-3 * p.gap * p.gap
        pull += p.radial_weights[m, k_tab] * eps / room
    return pull, status


@njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def _accelerations(w, pos, vel, acc, z, t, coeff, push, p):
    """Accelerations (m/s^2) into row ``acc`` of ``w`` from positions/velocities in rows
    ``pos``/``vel``, for the ``Physics`` ``p``. Rows, not views: a view costs reference
    counting on every call. Element lists, not matrices: a 5-DOF chain has 5 springs, not
    25 stiffness entries."""
    n = p.inv_mass.shape[0]
    forced = push.shape[0] > 0
    for i in range(n):
        w[acc, i] = 0.0
    for s in range(p.spring_k.shape[0]):
        upper = p.spring_ends[s, 0]
        lower = p.spring_ends[s, 1]
        stretch = w[pos, upper] - (z if lower < 0 else w[pos, lower])
        force = p.spring_k[s] * stretch
        w[acc, upper] -= force
        if lower >= 0:
            w[acc, lower] += force
    for d in range(p.damper_ends.shape[0]):
        upper = p.damper_ends[d, 0]
        lower = p.damper_ends[d, 1]
        force = coeff[d] * (w[vel, upper] - w[vel, lower])
        if forced:
            force += push[d]
        if force > p.force_limit[d]:
            force = p.force_limit[d]
        elif force < -p.force_limit[d]:
            force = -p.force_limit[d]
        w[acc, upper] -= force
        w[acc, lower] += force
    status = OK
    if p.radial_weights.shape[1] > 0:
        rotor = p.idx[ROTOR]
        stator = p.idx[STATOR]
        pull, status = radial_pull(w[pos, rotor] - w[pos, stator], t, p)
        w[acc, rotor] += pull
        w[acc, stator] -= pull
    for i in range(n):
        w[acc, i] *= p.inv_mass[i]
    return status


@njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def rk4_step(x, v, z0, z1, t, dt, coeff, push, p, work):
    """Advance positions ``x`` and velocities ``v`` (n each) in place by ``dt`` (s) from ``t``.

    Parameters
    ----------
    x, v : (n,) float64
        Positions (m) and velocities (m/s), updated in place.
    z0, z1 : float
        Road height (m) at t and t + dt; linear in between (first-order hold).
    t, dt : float
        Time (s) at the start of the step, step (s).
    coeff : (dampers,) float64
        Damper coefficients (N s/m), held over the step.
    push : (dampers,) or (0,) float64
        Actuator forces (N) beside the dampers, held over the step; empty for semi-active
        dampers (no force added: the step is the semi-active one, to the last bit and the
        same speed).
    p : Physics
        The parameter set's arrays.
    work : (9, n) float64
        Scratch; on return row 0 holds the accelerations and row 8 the positions at the
        start of the step (time t), from which ``step_outputs`` forms the outputs at t.

    Returns
    -------
    int
        OK, GAP_CLOSED or NOT_FINITE.
    """
    n = p.inv_mass.shape[0]
    half = 0.5 * dt
    zm = 0.5 * (z0 + z1)
    # rows: 0-3 stage accelerations, 4 stage positions, 5-7 stage velocities, 8 x(t)
    for i in range(n):
        work[8, i] = x[i]
        work[4, i] = x[i]
        work[5, i] = v[i]
    s = _accelerations(work, 4, 5, 0, z0, t, coeff, push, p)
    for i in range(n):
        work[4, i] = x[i] + half * v[i]
        work[6, i] = v[i] + half * work[0, i]
    s |= _accelerations(work, 4, 6, 1, zm, t + half, coeff, push, p)
    for i in range(n):
        work[4, i] = x[i] + half * work[6, i]
        work[7, i] = v[i] + half * work[1, i]
    s |= _accelerations(work, 4, 7, 2, zm, t + half, coeff, push, p)
    for i in range(n):
        work[4, i] = x[i] + dt * work[7, i]
        work[5, i] = v[i] + dt * work[2, i]
    s |= _accelerations(work, 4, 5, 3, z1, t + dt, coeff, push, p)
    sixth = dt / 6.0
    total = 0.0
    for i in range(n):
        x[i] += sixth * (v[i] + 2.0 * (work[6, i] + work[7, i]) + work[5, i])
        v[i] += sixth * (work[0, i] + 2.0 * (work[1, i] + work[2, i]) + work[3, i])
        total += x[i] + v[i]
    if not np.isfinite(total):
        return NOT_FINITE
    return s


@njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def step_outputs(work, z, idx, out):
    """SMA, TD, SD, MGD at the start of the step ``rk4_step`` just took.

    Parameters
    ----------
    work : (9, n) float64
        ``rk4_step``'s scratch after the step (row 0 accelerations, row 8 positions at t).
    z : float
        Road height (m) at the step's start.
    idx : (5,) int64
        Body positions (``indices.BODY`` ... ``STATOR``).
    out : (4,) float64
        Receives SMA (m/s^2), TD, SD, MGD (m).
    """
    out[0] = work[0, idx[BODY]]  # SMA
    out[1] = work[8, idx[TYRE]] - z  # TD
    out[2] = work[8, idx[BODY]] - work[8, idx[AXLE]]  # SD
    out[3] = work[8, idx[ROTOR]] - work[8, idx[STATOR]]  # MGD


@njit(cache=True, inline="always", error_model="numpy")
def _candidate(bp, b):
    """Candidate ``b``'s ``Physics`` out of a ``BatchPhysics`` (views, no copies)."""
    return Physics(bp.inv_mass[b], bp.spring_k[b], bp.spring_ends, bp.damper_ends, bp.force_limit[b],
                   bp.idx, bp.radial_weights, bp.radial_c2, bp.gap, bp.tab_rate[b])


@njit(cache=True, inline="always", error_model="numpy")
def _command(k, law, g_b, x, v, road, idx, p_b, lo_b, hi_b, coeff, push, history, delay_steps):
    """The law's coefficients (and actuator forces) for step ``k`` into ``coeff`` (``push``),
    from the state ``delay_steps`` old (kept in the ring buffer ``history`` of measured (x, v, z))."""
    if delay_steps == 0:
        command_dampers(law, g_b, x, v, road[k], idx, p_b, lo_b, hi_b, coeff, push)
        return
    n = x.shape[0]
    slot = k % (delay_steps + 1)
    for i in range(n):
        history[slot, i] = x[i]
        history[slot, n + i] = v[i]
    history[slot, 2 * n] = road[k]
    old = history[(k - delay_steps) % (delay_steps + 1) if k >= delay_steps else 0]
    command_dampers(law, g_b, old[:n], old[n:2 * n], old[2 * n], idx, p_b, lo_b, hi_b, coeff, push)


@njit(cache=True, parallel=True, error_model="numpy", fastmath=_FAST)
def run_batch(state0, roads, road_of, dt, physics, control, record):
    """Run B candidates, each on its road, in parallel (``prange`` over candidates).

    Parameters
    ----------
    state0 : (B, 2n) float64
        Initial positions (m) and velocities (m/s).
    roads : (R, n_steps + 1) float64
        Road heights (m) at the steps' ends, spacing ``dt``: the batch's distinct roads.
    road_of : (B,) int64
        The row of ``roads`` each candidate drives.
    dt : float
        Step (s).
    physics : BatchPhysics
        The candidates' arrays.
    control : BatchControl
        The law, its gains and delay, and the dampers' passive coefficients and ranges.
    record : BatchRecord
        Receives the segment sums of squares, the recorded signals (when their second axis
        has length n_steps), each candidate's status and steps taken.
    """
    n_cand = state0.shape[0]
    n_steps = roads.shape[1] - 1
    n = physics.inv_mass.shape[1]
    n_damp = physics.damper_ends.shape[0]
    # the record's arrays taken out before the parallel loop: numba's parfor lowering
    # dropped stores through a tuple's attribute inside prange (steps_done stayed 0)
    ends, sums, rec_out, rec_c = record.segment_ends, record.sums, record.outputs, record.coeffs
    rec_f, rec_v = record.forces, record.velocities
    status, steps_done = record.status, record.steps_done
    recording = rec_out.shape[1] == n_steps
    laws, delay_steps = control.law, control.delay_steps
    for b in prange(n_cand):
        p = _candidate(physics, b)
        road = roads[road_of[b]]
        law = laws[b]
        x = state0[b, :n].copy()
        v = state0[b, n:].copy()
        work = np.empty((9, n))
        coeff = control.passive[b].copy()
        push = np.zeros(n_damp if law in FORCE_LAWS_TUPLE else 0)
        outs = np.empty(N_OUTPUTS)
        history = np.zeros((delay_steps + 1, 2 * n + 1))
        # per-candidate views, taken once: a view per step costs reference counting
        g_b, p_b = control.gains[b], control.passive[b]
        lo_b, hi_b = control.c_min[b], control.c_max[b]
        sums_b = sums[b]
        seg = 0
        st = OK
        done = 0
        for k in range(n_steps):
            if law != PASSIVE or k == 0:  # passive: constant coefficients, set at k = 0
                _command(k, law, g_b, x, v, road, p.idx, p_b, lo_b, hi_b, coeff, push, history, delay_steps)
            if recording:
                for d in range(n_damp):
                    rel = v[p.damper_ends[d, 0]] - v[p.damper_ends[d, 1]]
                    rec_v[b, k, d] = rel
                    f = coeff[d] * rel + (push[d] if push.shape[0] else 0.0)
                    rec_f[b, k, d] = min(max(f, -p.force_limit[d]), p.force_limit[d])
            st = rk4_step(x, v, road[k], road[k + 1], k * dt, dt, coeff, push, p, work)
            step_outputs(work, road[k], p.idx, outs)
            while seg < ends.shape[0] - 1 and k >= ends[seg]:
                seg += 1
            for o in range(N_OUTPUTS):
                sums_b[seg, o] += outs[o] * outs[o]
            if recording:
                for o in range(N_OUTPUTS):
                    rec_out[b, k, o] = outs[o]
                for d in range(n_damp):
                    rec_c[b, k, d] = coeff[d]
            done = k + 1
            if st != OK:
                break
        status[b] = st
        steps_done[b] = done
