"""Numba kernels: one fixed-step RK4 step, and the run loop built on it (single or batched).

``rk4_step`` is the step the plant node calls every millisecond; ``run_batch`` advances
many parameter sets at once (one thread per candidate block) by calling the same step.

Sampled-data conventions, shared by every caller:
- the damper coefficients are held over a step (zero-order hold, as a real semi-active
  damper driven by a 1 kHz controller), the damper force is c * relative velocity,
  limited to |F| <= f_max;
- the road height is linear between the samples at the step's ends (first-order hold);
- the radial force follows the rotor angle continuously (evaluated at every RK4 stage).

Status codes: OK, GAP_CLOSED (|epsilon cos beta_k| reached l_g), NOT_FINITE.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from iwm_core.control.laws import PASSIVE, command_coefficients
from iwm_core.physics.indices import AXLE, BODY, ROTOR, STATOR, TYRE

__all__ = ["GAP_CLOSED", "NOT_FINITE", "N_OUTPUTS", "OK", "rk4_step", "run_batch", "step_outputs"]

OK = 0
GAP_CLOSED = 1
NOT_FINITE = 2
N_OUTPUTS = 4  # SMA, TD, SD, MGD
# Fast-math without the no-NaN/no-Inf assumptions, so the finiteness check survives.
_FAST = {"contract", "reassoc", "nsz", "arcp"}


@njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def _accelerations(w, pos, vel, acc, z, t, coeff, inv_mass, spring_k, spring_ends, damper_ends,
                   force_limit, idx, radial_weights, radial_c2, gap, tab_rate):
    """Accelerations (m/s^2) into row ``acc`` of ``w`` from positions/velocities in rows
    ``pos``/``vel``. Rows, not views: a view costs reference counting on every call.
    Element lists, not matrices: a 5-DOF chain has 5 springs, not 25 stiffness entries."""
    n = inv_mass.shape[0]
    for i in range(n):
        w[acc, i] = 0.0
    for s in range(spring_k.shape[0]):
        upper = spring_ends[s, 0]
        lower = spring_ends[s, 1]
        stretch = w[pos, upper] - (z if lower < 0 else w[pos, lower])
        force = spring_k[s] * stretch
        w[acc, upper] -= force
        if lower >= 0:
            w[acc, lower] += force
    for d in range(damper_ends.shape[0]):
        upper = damper_ends[d, 0]
        lower = damper_ends[d, 1]
        force = coeff[d] * (w[vel, upper] - w[vel, lower])
        if force > force_limit[d]:
            force = force_limit[d]
        elif force < -force_limit[d]:
            force = -force_limit[d]
        w[acc, upper] -= force
        w[acc, lower] += force
    status = OK
    n_tab = radial_weights.shape[1]
    if n_tab > 0:
        rotor = idx[ROTOR]
        stator = idx[STATOR]
        eps = w[pos, rotor] - w[pos, stator]
        k_tab = int(tab_rate * t) % n_tab
        # Eqs. 17-18 summed over phases: the force on the rotor is
        # 2 delta eps sum_k T_k c_k^2 / (l^2 - eps^2 c_k^2), c_k = cos(beta_k); phases are
        # grouped by c_k^2 (the table holds 2 delta sum T_k c_k^2 per group).
        pull = 0.0
        for m in range(radial_c2.shape[0]):
            room = gap * gap - eps * eps * radial_c2[m]
            if room <= 0.0:
                status = GAP_CLOSED
                room = 1e-3 * gap * gap
            pull += radial_weights[m, k_tab] * eps / room
        w[acc, rotor] += pull
        w[acc, stator] -= pull
    for i in range(n):
        w[acc, i] *= inv_mass[i]
    return status


@njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def rk4_step(x, v, z0, z1, t, dt, coeff, inv_mass, spring_k, spring_ends, damper_ends,
             force_limit, idx, radial_weights, radial_c2, gap, tab_rate, work):
    """Advance positions ``x`` and velocities ``v`` (n each) in place by ``dt`` (s) from ``t``.

    Parameters
    ----------
    x, v : (n,) float64, m and m/s, updated in place
    z0, z1 : road height (m) at t and t + dt; linear in between (first-order hold)
    t, dt : time (s) at the start of the step, step (s)
    coeff : (dampers,) damper coefficients (N s/m), held over the step
    inv_mass : (n,) 1 / mass (1/kg)
    spring_k, spring_ends : (springs,) stiffness (N/m); (springs, 2) upper and lower body
        index, lower -1 for the road
    damper_ends : (dampers, 2) upper and lower body index
    force_limit : (dampers,) |force| limit (N)
    idx : (5,) body positions, read with ``indices.BODY`` ... ``indices.STATOR``
    radial_weights, radial_c2 : SRM radial-force tables (``srm.radial_force_tables``)
    gap : nominal air gap l_g (m)
    tab_rate : table samples per second (the rotor's electrical speed)
    work : (9, n) scratch; on return row 0 holds the accelerations and row 8 the positions
        at the start of the step (time t), from which ``step_outputs`` forms the outputs at t

    Returns OK, GAP_CLOSED or NOT_FINITE.
    """
    n = inv_mass.shape[0]
    half = 0.5 * dt
    zm = 0.5 * (z0 + z1)
    # rows: 0-3 stage accelerations, 4 stage positions, 5-7 stage velocities, 8 x(t)
    for i in range(n):
        work[8, i] = x[i]
        work[4, i] = x[i]
        work[5, i] = v[i]
    s = _accelerations(work, 4, 5, 0, z0, t, coeff, inv_mass, spring_k, spring_ends, damper_ends,
                       force_limit, idx, radial_weights, radial_c2, gap, tab_rate)
    for i in range(n):
        work[4, i] = x[i] + half * v[i]
        work[6, i] = v[i] + half * work[0, i]
    s |= _accelerations(work, 4, 6, 1, zm, t + half, coeff, inv_mass, spring_k, spring_ends,
                        damper_ends, force_limit, idx, radial_weights, radial_c2, gap,
                        tab_rate)
    for i in range(n):
        work[4, i] = x[i] + half * work[6, i]
        work[7, i] = v[i] + half * work[1, i]
    s |= _accelerations(work, 4, 7, 2, zm, t + half, coeff, inv_mass, spring_k, spring_ends,
                        damper_ends, force_limit, idx, radial_weights, radial_c2, gap,
                        tab_rate)
    for i in range(n):
        work[4, i] = x[i] + dt * work[7, i]
        work[5, i] = v[i] + dt * work[2, i]
    s |= _accelerations(work, 4, 5, 3, z1, t + dt, coeff, inv_mass, spring_k, spring_ends,
                        damper_ends, force_limit, idx, radial_weights, radial_c2, gap,
                        tab_rate)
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
    """SMA, TD, SD, MGD at the start of the step ``rk4_step`` just took (from ``work``)."""
    out[0] = work[0, idx[BODY]]  # SMA
    out[1] = work[8, idx[TYRE]] - z  # TD
    out[2] = work[8, idx[BODY]] - work[8, idx[AXLE]]  # SD
    out[3] = work[8, idx[ROTOR]] - work[8, idx[STATOR]]  # MGD


@njit(cache=True, parallel=True, error_model="numpy", fastmath=_FAST)
def run_batch(state0, road, dt, inv_mass, spring_k, spring_ends, damper_ends, passive,
              coeff_min, coeff_max, force_limit, idx, radial_weights, radial_c2, gap,
              tab_rate, law, gains, delay_steps, segment_ends,
              sums, record_outputs, record_coeffs, status, steps_done):
    """Run B candidates over ``road`` (len n_steps + 1 samples at spacing dt).

    Per-candidate arrays (masses, spring rates, damper coefficients and limits, gains)
    carry a leading axis B; the topology (spring and damper ends) is shared.
    ``sums[b, s, o]`` receives the sum of squares of output o over segment s (steps up
    to ``segment_ends[s]``, exclusive);
    ``record_*[b]`` receive the per-step outputs and commanded coefficients when their
    second axis has length n_steps (pass length 0 to skip recording).
    The control law sees the state ``delay_steps`` steps old (0: the current one).
    ``status[b]`` gets the candidate's status code and ``steps_done[b]`` the steps taken
    (a failed step counts: its outputs at the step's start are valid).
    """
    n_cand = state0.shape[0]
    n_steps = road.shape[0] - 1
    n = inv_mass.shape[1]
    n_damp = damper_ends.shape[0]
    recording = record_outputs.shape[1] == n_steps
    for b in prange(n_cand):
        x = state0[b, :n].copy()
        v = state0[b, n:].copy()
        work = np.empty((9, n))
        coeff = passive[b].copy()
        outs = np.empty(N_OUTPUTS)
        # measured state (x, v, z) ring buffer: the law sees it delay_steps old
        history = np.zeros((delay_steps + 1, 2 * n + 1))
        # per-candidate views, taken once: a view per step costs reference counting
        m_b, k_b = inv_mass[b], spring_k[b]
        lim_b, g_b, p_b = force_limit[b], gains[b], passive[b]
        lo_b, hi_b = coeff_min[b], coeff_max[b]
        sums_b = sums[b]
        seg = 0
        st = OK
        done = 0
        for k in range(n_steps):
            if law == PASSIVE and k > 0:
                pass  # constant coefficients, set at k = 0
            elif delay_steps == 0:
                command_coefficients(law, g_b, x, v, road[k], idx, p_b, lo_b, hi_b, coeff)
            else:
                slot = k % (delay_steps + 1)
                for i in range(n):
                    history[slot, i] = x[i]
                    history[slot, n + i] = v[i]
                history[slot, 2 * n] = road[k]
                old = history[(k - delay_steps) % (delay_steps + 1) if k >= delay_steps else 0]
                command_coefficients(law, g_b, old[:n], old[n:2 * n], old[2 * n], idx, p_b, lo_b,
                                     hi_b, coeff)
            st = rk4_step(x, v, road[k], road[k + 1], k * dt, dt, coeff, m_b, k_b, spring_ends,
                          damper_ends, lim_b, idx, radial_weights, radial_c2, gap, tab_rate,
                          work)
            step_outputs(work, road[k], idx, outs)
            while seg < segment_ends.shape[0] - 1 and k >= segment_ends[seg]:
                seg += 1
            for o in range(N_OUTPUTS):
                sums_b[seg, o] += outs[o] * outs[o]
            if recording:
                for o in range(N_OUTPUTS):
                    record_outputs[b, k, o] = outs[o]
                for d in range(n_damp):
                    record_coeffs[b, k, d] = coeff[d]
            done = k + 1
            if st != OK:
                break
        status[b] = st
        steps_done[b] = done
