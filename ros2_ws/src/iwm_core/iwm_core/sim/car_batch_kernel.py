"""The car's closed loop in numba: ``run_car`` runs one car, its mechanism
(``physics.car_kernel``) and its law (``control.car_laws.car_commands``) a step at a time,
without the GIL, so that a batch of cars (``car_simulation.run_cars``) runs on threads."""

from __future__ import annotations

import numpy as np
from numba import njit

from iwm_core.control.car_laws import car_commands
from iwm_core.control.law_ids import PASSIVE
from iwm_core.physics.car_kernel import car_outputs, car_step
from iwm_core.physics.kernel import OK

__all__ = ["run_car"]

@njit(cache=True, nogil=True, error_model="numpy")  # nogil: a batch of cars runs on threads (run_cars)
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
