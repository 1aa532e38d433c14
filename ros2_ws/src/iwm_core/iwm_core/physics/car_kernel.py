"""Numba kernel of a ``car.Mechanism``: one RK4 step, the outputs, and the run loop with its laws.

The same sampled-data conventions as ``kernel`` (the quarter car's): the damper commands held
over a step (zero-order hold), a slot's force c v + u limited to |F| <= f_max, the road
inputs linear between the step's ends, the SRM's pull on each corner's gap following the
rotor angle at every RK4 stage (every corner's motor at the same angle: the four run at one
speed; their relative phase is not modelled). The rows are dense: a full car's 20 springs on
19 coordinates are 380 products a pass, a few microseconds a step.

The laws: the quarter car's, corner by corner (``laws.command_block`` with the corners as its
lanes: each corner's own body point, stator and axle), and the body-modal skyhook of
``car_laws``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from iwm_core.control.car_laws import modal_suspension
from iwm_core.control.car_modal import MODAL_SKYHOOK
from iwm_core.control.law_ids import PASSIVE
from iwm_core.control.laws import command_block
from iwm_core.physics.kernel import GAP_CLOSED, NOT_FINITE, OK

__all__ = ["CarControl", "CarPhysics", "car_outputs", "car_step", "run_car"]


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


class CarControl(NamedTuple):
    """The law of every corner: one law id, the quarter law each corner runs (``lanes``: the
    law's, the hybrid's for the modal skyhook, made once, not each step), each corner's gains
    (corners, g) (``GAIN_NAMES``, then for the modal skyhook its heave, pitch and roll gains), the corners' passive
    coefficients and ranges (corners, dampers per corner), their views (corners, m, n),
    dampers (corners, dampers per corner) and roads (corners,), the corner model's ``idx``
    and the modal law's distribution (corners, 3) from body forces to suspension forces."""

    law: int
    lanes: np.ndarray  # (corners,) int64
    gains: np.ndarray
    passive: np.ndarray
    c_min: np.ndarray
    c_max: np.ndarray
    views: np.ndarray
    dampers: np.ndarray
    roads: np.ndarray
    idx: np.ndarray
    distribution: np.ndarray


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


@njit(cache=True, error_model="numpy")
def car_commands(c, x, v, z0, coeff, push, scratch_x, scratch_v, scratch_z, corner_c, corner_u, ff):
    """Every damper's command for this step into ``coeff`` (and ``push``): the quarter law at
    each corner's own bodies, the modal skyhook's suspension forces from the body's modes."""
    corners, m = c.views.shape[0], c.views.shape[1]
    n = x.shape[0]
    for k in range(corners):
        for i in range(m):
            px = 0.0
            pv = 0.0
            for j in range(n):
                px += c.views[k, i, j] * x[j]
                pv += c.views[k, i, j] * v[j]
            scratch_x[i, k] = px
            scratch_v[i, k] = pv
        scratch_z[k] = z0[c.roads[k]]
    command_block(c.lanes, c.gains, 0, scratch_x, scratch_v, scratch_z, c.idx, c.passive, c.c_min, c.c_max, ff,
                  corner_c, corner_u, corners)
    if c.law == MODAL_SKYHOOK:
        modal_suspension(c.gains, c.distribution, v, scratch_v, c.idx, c.c_min, c.c_max, corner_c)
    for k in range(corners):
        for d in range(c.dampers.shape[1]):
            coeff[c.dampers[k, d]] = corner_c[d, k]
            if push.shape[0] > 0:
                push[c.dampers[k, d]] = corner_u[d, k]


@njit(cache=True, error_model="numpy")
def run_car(x, v, roads, dt, p, c, forced, segment_ends, sums, rec_out, rec_coeff):
    """Run one car over its road inputs from state (x, v), updated in place.

    Parameters
    ----------
    x, v : (n,) float64
        Initial generalised positions and velocities.
    roads : (roads, n_steps + 1) float64
        Each road input's heights (m) at the steps' ends.
    dt : float
        Step (s).
    p : CarPhysics
        The mechanism.
    c : CarControl
        The law.
    forced : bool
        Force-actuated slots (hybrid-ideal): the law's forces are applied.
    segment_ends : (segments,) int64
        The step each segment ends at (exclusive), the last = n_steps.
    sums : (segments, outputs) float64
        Receives each segment's sum of squares of every output.
    rec_out : (n_steps, outputs) or (0, outputs) float64
        Receives the outputs at each step's start (length 0: not recorded).
    rec_coeff : (n_steps, dampers) or (0, dampers) float64
        Receives the applied coefficients.

    Returns
    -------
    (int, int)
        Status (OK, GAP_CLOSED or NOT_FINITE) and the steps taken (a failed step counts).
    """
    n, n_steps = x.shape[0], roads.shape[1] - 1
    corners, m, n_damp = c.views.shape[0], c.views.shape[1], p.damper_rows.shape[0]
    dpc = c.dampers.shape[1]
    coeff = np.zeros(n_damp)
    push = np.zeros(n_damp if forced else 0)
    sx, sv, sz = np.zeros((m, corners)), np.zeros((m, corners)), np.zeros(corners)
    corner_c, corner_u = np.zeros((dpc, corners)), np.zeros((dpc if forced else 0, corners))
    ff = np.zeros((dpc, corners))
    work = np.zeros((9, n))
    out = np.zeros(p.out_acc.shape[0])
    status = np.zeros(1, np.int64)
    recording = rec_out.shape[0] == n_steps
    seg = 0
    for k in range(n_steps):
        z0, z1 = roads[:, k], roads[:, k + 1]
        if k == 0 or c.law != PASSIVE:
            car_commands(c, x, v, z0, coeff, push, sx, sv, sz, corner_c, corner_u, ff)
        status[0] = OK
        car_step(p, x, v, z0, z1, k * dt, dt, coeff, push, work, status)
        car_outputs(p, work, z0, out)
        while k >= segment_ends[seg]:
            seg += 1
        for o in range(out.shape[0]):
            sums[seg, o] += out[o] * out[o]
        if recording:
            rec_out[k] = out
            rec_coeff[k] = coeff
        if status[0] != OK:
            return status[0], k + 1
    return OK, n_steps
