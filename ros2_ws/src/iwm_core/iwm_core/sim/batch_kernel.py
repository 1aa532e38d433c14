"""The quarter car's closed loop in numba: ``run_batch`` runs B candidates, each its plant
(``physics.kernel.rk4_step``) and its law (``control.laws.command_block``) a step at a time,
in blocks of lanes, one block per thread at a time.

Beyond the paper, per step: a late answer (the graph's answer to the step before), a preview
law's previewed road, a first-order damper lag; see ``_commands``.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numba import njit, prange

from iwm_core.control.law_ids import FORCE_LAWS, SEQUENCE_LAWS
from iwm_core.control.laws import PASSIVE, PREVIEW, command_block, predict_lanes
from iwm_core.physics.kernel import N_OUTPUTS, OK, WORK_ROWS, Physics, rk4_step, step_outputs

__all__ = ["BatchControl", "BatchRecord", "block_size", "run_batch"]

FORCE_LAWS_TUPLE = tuple(sorted(FORCE_LAWS))  # as numba reads it (a tuple of constants, not a set)
SEQUENCE_LAWS_TUPLE = tuple(sorted(SEQUENCE_LAWS))
MAX_LANES = 64  # a block's scratch (WORK_ROWS x n x lanes doubles, 25 KB for 5 DOF) stays in a core's L1 cache


def block_size(n_cand: int) -> int:
    """Lanes per block for a batch: as many blocks as threads (or a multiple), each of at most
    ``MAX_LANES`` lanes, all about the same size.

    Parameters
    ----------
    n_cand : int
        Candidates in the batch.

    Returns
    -------
    int
        Lanes per block (>= 1).
    """
    threads = numba.get_num_threads()
    blocks = threads * -(-n_cand // (threads * MAX_LANES))
    return max(1, -(-n_cand // blocks))


class BatchControl(NamedTuple):
    """The laws of B candidates: each one's law id (B,) and gains (B, gains), the delay
    (steps) of the state they see, and the passive coefficients and coefficient range
    (B, dampers), N s/m.

    Beyond the paper, each optional (an empty first axis: none):
    - ``preview`` (B, n_steps + 1, dampers + 1): at step k, each damper's road-ahead term
      sum_j L_j z_{k+j} (N) and, last, the previewed height z_k (m) (``preview.feedforward``);
    - ``late`` (B, n_steps) uint8: 1 where step k applies the answer to step k - 1 (a late
      answer in the graph): its prediction for step k for a full-state law, else its command;
    - ``lag`` (B,) s: the dampers' first-order time constant (0: ideal), the coefficient
      applied over a step being the response's mean over it."""

    law: np.ndarray  # (B,) int64
    gains: np.ndarray
    delay_steps: int
    passive: np.ndarray
    c_min: np.ndarray
    c_max: np.ndarray
    preview: np.ndarray
    late: np.ndarray
    lag: np.ndarray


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


@njit(cache=True, error_model="numpy")
def _block_physics(bp, first, lanes, size):
    """Candidates ``first`` ... ``first + lanes - 1`` of a ``BatchPhysics`` as a ``Physics`` of
    ``size`` lanes (unused lanes get unit masses and no springs: finite, never read)."""
    n = bp.inv_mass.shape[1]
    inv_mass = np.ones((n, size))
    spring_k = np.zeros((bp.spring_k.shape[1], size))
    force_limit = np.ones((bp.force_limit.shape[1], size))
    tab_rate = np.zeros(size)
    for lane in range(lanes):
        b = first + lane
        inv_mass[:, lane] = bp.inv_mass[b]
        spring_k[:, lane] = bp.spring_k[b]
        force_limit[:, lane] = bp.force_limit[b]
        tab_rate[lane] = bp.tab_rate[b]
    return Physics(inv_mass, spring_k, bp.spring_ends, bp.damper_ends, force_limit, bp.idx, bp.radial_weights,
                   bp.radial_c2, bp.gap, tab_rate)


@njit(cache=True, parallel=True, error_model="numpy")
def run_batch(state0, roads, road_of, dt, physics, control, record, block):
    """Run B candidates, each on its road, in blocks of ``block`` lanes (``prange`` over blocks).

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
    block : int
        Lanes per block (>= 1); a candidate's result does not depend on it.
    """
    n_cand = state0.shape[0]
    n_blocks = (n_cand + block - 1) // block
    # the record's arrays taken out before the parallel loop: numba's parfor lowering
    # dropped stores through a tuple's attribute inside prange (steps_done stayed 0)
    ends, sums, rec_out, rec_c = record.segment_ends, record.sums, record.outputs, record.coeffs
    rec_f, rec_v, status, steps_done = record.forces, record.velocities, record.status, record.steps_done
    for c in prange(n_blocks):
        first = c * block
        _run_block(first, min(block, n_cand - first), block, state0, roads, road_of, dt, physics, control,
                   ends, sums, rec_out, rec_c, rec_f, rec_v, status, steps_done)


@njit(cache=True, error_model="numpy", inline="always")
def _lag_factors(control, first, lanes, size, dt):
    """Per lane (end, mean) of exp(-t/tau) over a step: a first-order damper's coefficient
    ends the step at c + (c0 - c) end and averages c + (c0 - c) mean over it (0, 0: ideal)."""
    f_end = np.zeros(size)
    f_mean = np.zeros(size)
    lagged = False
    for lane in range(lanes):
        tau = control.lag[first + lane] if control.lag.shape[0] > 0 else 0.0
        if tau > 0.0:
            f_end[lane] = np.exp(-dt / tau)
            f_mean[lane] = tau / dt * (1.0 - f_end[lane])
            lagged = True
    return f_end, f_mean, lagged


@njit(cache=True, error_model="numpy", inline="always")
def _commands(k, first, lanes, x, v, z0, p, control, s):
    """Step k's commands into ``s.coeff``/``s.push``: the law at the state it sees (``delay``
    steps old), then, beyond the paper, a late step's older answer and the damper's lag."""
    n = x.shape[0]
    delay = control.delay_steps
    cmd = s.cmd if s.mixed else s.coeff
    seen_k = max(k - delay, 0)
    if s.previewed:
        for d in range(s.ff.shape[0]):
            for lane in range(lanes):
                s.ff[d, lane] = control.preview[first + lane, seen_k, d]
    if delay == 0:
        command_block(control.law, control.gains, first, x, v, z0, p.idx, control.passive, control.c_min,
                      control.c_max, s.ff, cmd, s.push, lanes)
        if s.late_on:
            _late_and_next(k, seen_k, first, lanes, x, v, z0, p, control, s, cmd)
    else:
        seen = s.history[k % (delay + 1)]
        for i in range(n):
            for lane in range(lanes):
                seen[i, lane] = x[i, lane]
                seen[n + i, lane] = v[i, lane]
        for lane in range(lanes):
            seen[2 * n, lane] = z0[lane]
        old = s.history[(k - delay) % (delay + 1) if k >= delay else 0]
        command_block(control.law, control.gains, first, old[:n], old[n:2 * n], old[2 * n], p.idx, control.passive,
                      control.c_min, control.c_max, s.ff, cmd, s.push, lanes)
        if s.late_on:
            _late_and_next(k, seen_k, first, lanes, old[:n], old[n:2 * n], old[2 * n], p, control, s, cmd)
    if s.lagged:
        for d in range(cmd.shape[0]):
            for lane in range(lanes):
                c0, c1 = s.applied[d, lane], cmd[d, lane]
                s.coeff[d, lane] = c1 + (c0 - c1) * s.f_mean[lane]
                s.applied[d, lane] = c1 + (c0 - c1) * s.f_end[lane]
    elif s.mixed:
        for d in range(cmd.shape[0]):
            for lane in range(lanes):
                s.coeff[d, lane] = cmd[d, lane]


@njit(cache=True, error_model="numpy", inline="always")
def _late_and_next(k, seen_k, first, lanes, sx, sv, sz, p, control, s, cmd):
    """A late step k takes the answer to k - 1 (its prediction of step k for a full-state law,
    else its command); then this answer's command for step k + 1, at the state predicted
    from its view (``predict_lanes``), is kept for a late step k + 1."""
    n_damp = cmd.shape[0]
    for lane in range(lanes):
        late = control.late[first + lane, k] != 0 and k > 0
        for d in range(n_damp):
            older = s.pred[d, lane] if s.sequence[lane] else s.prev[d, lane]
            s.prev[d, lane] = cmd[d, lane]
            if late:
                cmd[d, lane] = older
    nxt = min(seen_k + 1, control.preview.shape[1] - 1) if s.previewed else 0
    for lane in range(lanes):
        b = first + lane
        previewing = s.previewed and control.law[b] == PREVIEW
        s.z_next[lane] = control.preview[b, nxt, n_damp] if previewing else sz[lane]
        for d in range(n_damp):
            s.ff_next[d, lane] = control.preview[b, nxt, d] if s.previewed else 0.0
    for lane in range(lanes):
        if s.sequence[lane]:
            predict_lanes(control.gains, first, sx, sv, sz, s.z_next, p.idx, s.prev, s.xp, s.vp, lane, lane + 1)
    command_block(control.law, control.gains, first, s.xp, s.vp, s.z_next, p.idx, control.passive, control.c_min,
                  control.c_max, s.ff_next, s.pred, s.push_next, lanes)


class _Scratch(NamedTuple):
    """A block's command arrays: the law's output ``cmd`` before late and lag, what the step
    applies ``coeff``, and the late, preview and lag state."""

    coeff: np.ndarray
    push: np.ndarray
    cmd: np.ndarray
    ff: np.ndarray
    history: np.ndarray
    mixed: bool
    previewed: bool
    late_on: bool
    sequence: np.ndarray
    prev: np.ndarray
    pred: np.ndarray
    xp: np.ndarray
    vp: np.ndarray
    z_next: np.ndarray
    ff_next: np.ndarray
    push_next: np.ndarray
    lagged: bool
    f_end: np.ndarray
    f_mean: np.ndarray
    applied: np.ndarray


@njit(cache=True, error_model="numpy")
def _scratch(control, first, lanes, size, n, n_damp, dt, forced):
    """The block's ``_Scratch``, its coefficients starting passive (the law's first command
    replaces them at step 0; a lagged damper starts from them)."""
    f_end, f_mean, lagged = _lag_factors(control, first, lanes, size, dt)
    late_on = control.late.shape[0] > 0
    previewed = control.preview.shape[0] > 0
    coeff = np.zeros((n_damp, size))
    sequence = np.zeros(size, np.bool_)
    for lane in range(lanes):
        coeff[:, lane] = control.passive[first + lane]
        sequence[lane] = control.law[first + lane] in SEQUENCE_LAWS_TUPLE
    return _Scratch(coeff, np.zeros((n_damp if forced else 0, size)), coeff.copy(), np.zeros((n_damp, size)),
                    np.zeros((control.delay_steps + 1, 2 * n + 1, size)), late_on or lagged, previewed, late_on,
                    sequence, coeff.copy(), coeff.copy(), np.zeros((n, size)), np.zeros((n, size)), np.zeros(size),
                    np.zeros((n_damp, size)), np.zeros((n_damp if forced else 0, size)), lagged, f_end, f_mean,
                    coeff.copy())


@njit(cache=True, error_model="numpy")
def _run_block(first, lanes, size, state0, roads, road_of, dt, physics, control,
               ends, sums, rec_out, rec_c, rec_f, rec_v, run_status, steps_done):
    """``run_batch`` for candidates ``first`` ... ``first + lanes - 1``, as one block of lanes."""
    n_steps = roads.shape[1] - 1
    n = physics.inv_mass.shape[1]
    n_damp = physics.damper_ends.shape[0]
    recording = rec_out.shape[1] == n_steps
    p = _block_physics(physics, first, lanes, size)
    laws = control.law
    forced = False  # a lane with actuator forces: the step adds them
    passive_only = True  # every lane passive: constant coefficients, set at k = 0
    for lane in range(lanes):
        forced = forced or laws[first + lane] in FORCE_LAWS_TUPLE
        passive_only = passive_only and laws[first + lane] == PASSIVE
    s = _scratch(control, first, lanes, size, n, n_damp, dt, forced)
    coeff, push = s.coeff, s.push
    x = np.zeros((n, size))
    v = np.zeros((n, size))
    work = np.zeros((WORK_ROWS, n, size))
    z0 = np.zeros(size)
    z1 = np.zeros(size)
    out = np.zeros((N_OUTPUTS, size))
    running = np.zeros((N_OUTPUTS, size))  # this segment's sums of squares so far
    status = np.zeros(size, np.int64)  # this step's
    final = np.zeros(size, np.int64)  # the run's: OK, or what stopped it
    active = np.zeros(size, np.bool_)
    done = np.zeros(size, np.int64)
    for lane in range(lanes):
        x[:, lane] = state0[first + lane, :n]
        v[:, lane] = state0[first + lane, n:]
        active[lane] = True
    seg = 0
    for k in range(n_steps):
        for lane in range(lanes):
            z0[lane] = roads[road_of[first + lane], k]
            z1[lane] = roads[road_of[first + lane], k + 1]
        if k == 0 or not passive_only:
            _commands(k, first, lanes, x, v, z0, p, control, s)
        if recording:
            _record_forces(k, first, lanes, v, coeff, push, forced, p, active, rec_f, rec_v)
        for lane in range(lanes):
            status[lane] = OK
        rk4_step(x, v, z0, z1, k * dt, dt, coeff, push, p, work, lanes, status)
        step_outputs(work, z0, p.idx, out, lanes)
        if seg < ends.shape[0] - 1 and k >= ends[seg]:  # a segment ends: its sums out, the next begun
            for lane in range(lanes):
                for o in range(N_OUTPUTS):
                    sums[first + lane, seg, o] = running[o, lane]
                    running[o, lane] = 0.0
            while seg < ends.shape[0] - 1 and k >= ends[seg]:
                seg += 1
        still = 0
        for lane in range(lanes):
            on = active[lane]
            for o in range(N_OUTPUTS):
                running[o, lane] = running[o, lane] + out[o, lane] * out[o, lane] if on else running[o, lane]
            done[lane] = k + 1 if on else done[lane]
            final[lane] = status[lane] if on else final[lane]
            active[lane] = on and status[lane] == OK
            still += 1 if active[lane] else 0
        if recording:
            for lane in range(lanes):
                if done[lane] == k + 1:
                    b = first + lane
                    for o in range(N_OUTPUTS):
                        rec_out[b, k, o] = out[o, lane]
                    for d in range(n_damp):
                        rec_c[b, k, d] = coeff[d, lane]
        if still == 0:
            break
    for lane in range(lanes):
        b = first + lane
        for o in range(N_OUTPUTS):
            sums[b, seg, o] = running[o, lane]
        run_status[b] = final[lane]
        steps_done[b] = done[lane]


@njit(cache=True, error_model="numpy", inline="always")
def _record_forces(k, first, lanes, v, coeff, push, forced, p, active, rec_f, rec_v):
    """Each slot's relative velocity and (limited) force at step k's start, of the active lanes."""
    for lane in range(lanes):
        if not active[lane]:
            continue
        b = first + lane
        for d in range(p.damper_ends.shape[0]):
            rel = v[p.damper_ends[d, 0], lane] - v[p.damper_ends[d, 1], lane]
            rec_v[b, k, d] = rel
            force = coeff[d, lane] * rel + (push[d, lane] if forced else 0.0)
            rec_f[b, k, d] = min(max(force, -p.force_limit[d, lane]), p.force_limit[d, lane])
