"""Semi-active damper laws: measured state to clipped damper coefficients (paper sec. 4).

Each law is a scalar numba function, callable from Python (the controller node) and from
the integrator's run loop (offline runs, tuning), so both run the same code.

Dampers: 0 = suspension (body to axle, c_sp), 1 = absorber (stator to axle, c_dp; DVA
only). Relative velocities v_sp = v_b - v_a, v_dp = v_s - v_a (m/s). Gains, one vector for
every law: ``GAIN_NAMES = (c_sp, c_dp, c_sky1, c_sky2, c_grd)`` (N s/m).

- passive: the model's own coefficients.
- skyhook (eqs. 29-30, modified): damper 0 follows c_sp v_sp + c_sky1 v_b when
  v_sp v_b > 0, else c_min; damper 1 the same with c_dp, c_sky2 and the stator.
- groundhook (eq. 32): damper 0 follows c_sp v_sp - c_grd v_a when -v_sp v_a >= 0,
  else c_min; damper 1 follows c_dp v_dp + c_grd v_a when v_dp v_a >= 0, else c_min.
  (Eq. 32 prints +c_grd x_w; with its own switching condition that force could never
  dissipate. The sign here is eq. 35's, which can.)
- hybrid (eq. 35): mu_1 = c_sp + (c_sky1 v_b - c_grd v_a) / v_sp,
  mu_2 = c_dp + (c_sky2 v_s + c_grd v_a) / v_dp.
- clipped-optimal: an LQR force per damper, u = -K [x; v] - k_z z (see ``lqr``).
- preview: the preview LQR's force, u = -K [x; v] - k_z z - sum_j L_j z_{k+j} (see ``preview``):
  the same branch as clipped-optimal with the road-ahead term ``ff`` the caller forms.

The full-state laws (``SEQUENCE_LAWS``) also command the next step: ``predict_lanes`` takes the
state one step ahead through the sampled linear model (this step's command's force, the road's
next height), and the law at that state is what the plant applies if the next answer is late.
A stale full-state command is what breaks these laws: one step (1 ms) of delay throughout
took clipped-optimal's MGD from -22 % to +540 % (the ~126 Hz rotor-stator mode, 45 degrees of
lag); a one-step prediction is nearly exact.
- hybrid-ideal (eq. 33, Fig. 4a, force actuation): eq. 35's numerators as forces, with no
  dissipativity clip. Each slot is a passive damper (c_sp, c_dp) beside an ideal actuator
  commanded the virtual dampers' part: F_1 = c_sky1 v_b - c_grd v_a on the suspension,
  F_2 = c_sky2 v_s + c_grd v_a on the absorber, so the slot's force is eq. 35's
  mu v = c v + F. Eq. 33 as printed hooks c_sky1 and the axle's c_grd to the inertial frame,
  which no device between two bodies can do; this is eq. 34 with mu unbounded, what an
  active device in each slot realises (chosen and documented in docs/science.md).

Every semi-active law's commanded coefficient is ``mu = F_desired / v_rel`` projected onto [c_min, c_max]:
the damper can only dissipate. Eq. 35 divides by a relative velocity that crosses zero;
it is regularised as ``F v / (v^2 + V_EPS^2)``, equal to F / v for |v| >> V_EPS and
bounded by |F| / (2 V_EPS), so no NaN and no spike: near v = 0 the force c v is small
whatever the coefficient.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from iwm_core.control.law_ids import (
    CLIPPED_OPTIMAL,
    GAIN_NAMES,
    GROUNDHOOK,
    HYBRID,
    HYBRID_IDEAL,
    LAW_IDS,
    PASSIVE,
    PREVIEW,
    SKYHOOK,
)
from iwm_core.physics.indices import ABSORBER, AXLE, BODY, STATOR, SUSPENSION

S, A = SUSPENSION, ABSORBER  # damper positions, short for the law formulas below

__all__ = [
    "CLIPPED_OPTIMAL",
    "GAIN_NAMES",
    "GROUNDHOOK",
    "HYBRID",
    "HYBRID_IDEAL",
    "LAW_IDS",
    "PASSIVE",
    "PREVIEW",
    "SKYHOOK",
    "V_EPS",
    "command_block",
    "command_coefficients",
    "command_dampers",
    "command_next",
    "equivalent_coefficient",
    "predict_lanes",
]

V_EPS = 1e-3  # m/s, regularisation of the division by the relative velocity (assumed)


@njit(cache=True, error_model="numpy", inline="always")  # inlined: a lane loop around it stays SIMD
def equivalent_coefficient(force, v_rel, c_min, c_max):
    """The coefficient that best realises a force at a relative velocity.

    Parameters
    ----------
    force : float
        Desired damper force (N).
    v_rel : float
        Relative velocity across the damper (m/s); the division is regularised by V_EPS.
    c_min, c_max : float
        The damper's coefficient range (N s/m).

    Returns
    -------
    float
        ``F v / (v^2 + V_EPS^2)`` projected on [c_min, c_max] (N s/m); non-finite input gives
        c_min, the damper's safe, soft state.
    """
    mu = force * v_rel / (v_rel * v_rel + V_EPS * V_EPS)
    if not np.isfinite(mu):
        return c_min
    if mu < c_min:
        return c_min
    if mu > c_max:
        return c_max
    return mu


@njit(cache=True, error_model="numpy", inline="always")
def _switched(on, force, v_rel, c_min, c_max):
    mu = equivalent_coefficient(force, v_rel, c_min, c_max)
    return mu if on else c_min


@njit(cache=True, error_model="numpy", inline="always")
def _law_lanes(law, gains, row, x, v, z, idx, passive, c_min, c_max, ff, coeff, force, lo, hi):
    """One law for lanes lo ... hi - 1 of a block: each lane is candidate ``row + lane``
    (its gains ``gains[row + lane]``, ranges ``c_min[row + lane]`` ...), its state ``x[:, lane]``,
    ``v[:, lane]``, ``z[lane]``, its preview term ``ff[:, lane]`` (N); writes ``coeff[:, lane]`` (and
    ``force[:, lane]`` for hybrid-ideal)."""
    n_damp = coeff.shape[0]
    body, axle, stator = idx[BODY], idx[AXLE], idx[STATOR]
    if law == PASSIVE:
        for d in range(n_damp):
            for lane in range(lo, hi):
                coeff[d, lane] = min(max(passive[row + lane, d], c_min[row + lane, d]), c_max[row + lane, d])
    elif law == CLIPPED_OPTIMAL or law == PREVIEW:
        n = x.shape[0]
        for d in range(n_damp):
            first = d * (2 * n + 1)
            upper = body if d == S else stator
            for lane in range(lo, hi):
                g = gains[row + lane]
                push = -g[first + 2 * n] * z[lane] - ff[d, lane]
                for j in range(n):
                    push -= g[first + j] * x[j, lane] + g[first + n + j] * v[j, lane]
                coeff[d, lane] = equivalent_coefficient(push, v[upper, lane] - v[axle, lane], c_min[row + lane, d],
                                                     c_max[row + lane, d])
    elif law == SKYHOOK or law == GROUNDHOOK or law == HYBRID:
        for d in range(n_damp):
            # damper S: body to axle, c_sp, c_sky1, and -c_grd; damper A: stator to axle, c_dp, c_sky2, +c_grd
            upper, c_pass, c_sky, sign = (body, 0, 2, -1.0) if d == S else (stator, 1, 3, 1.0)
            for lane in range(lo, hi):
                b = row + lane
                vu, va = v[upper, lane], v[axle, lane]
                rel = vu - va
                c = gains[b, c_pass] * rel
                if law == SKYHOOK:  # eqs. 29-30, modified
                    coeff[d, lane] = _switched(rel * vu > 0.0, c + gains[b, c_sky] * vu, rel, c_min[b, d], c_max[b, d])
                elif law == GROUNDHOOK:  # eq. 32 with eq. 35's sign
                    coeff[d, lane] = _switched(sign * rel * va >= 0.0, c + sign * gains[b, 4] * va, rel,
                                               c_min[b, d], c_max[b, d])
                else:  # hybrid, eq. 35
                    coeff[d, lane] = equivalent_coefficient(c + gains[b, c_sky] * vu + sign * gains[b, 4] * va, rel,
                                                            c_min[b, d], c_max[b, d])
    elif law == HYBRID_IDEAL:  # eq. 33 as forces beside the passive dampers c_sp, c_dp (not clipped)
        for lane in range(lo, hi):
            b = row + lane
            coeff[S, lane] = gains[b, 0]
            force[S, lane] = gains[b, 2] * v[body, lane] - gains[b, 4] * v[axle, lane]
        if n_damp > 1:
            for lane in range(lo, hi):
                b = row + lane
                coeff[A, lane] = gains[b, 1]
                force[A, lane] = gains[b, 3] * v[stator, lane] + gains[b, 4] * v[axle, lane]


@njit(cache=True, error_model="numpy", inline="always")  # inlined: a call per step costs its arrays' reference counts
def command_block(laws, gains, row, x, v, z, idx, passive, c_min, c_max, ff, coeff, force, lanes):
    """Each damper slot's command for a block of lanes: its coefficient into ``coeff`` and its
    actuator force into ``force``.

    Parameters
    ----------
    laws : (B,) int64
        Each candidate's law id (``LAW_IDS``); a lane is candidate ``row + lane``.
    gains : (B, g) float64
        ``GAIN_NAMES`` (N s/m), or the clipped-optimal law's flattened LQR gain.
    row : int
        The block's first candidate.
    x, v : (n, L) float64
        Positions and velocities of the bodies (m, m/s), lane per column.
    z : (L,) float64
        Road height (m).
    idx : (5,) int64
        Body, axle, tyre, rotor, stator positions in x.
    passive, c_min, c_max : (B, dampers) float64
        Passive coefficients and the coefficient range (N s/m).
    ff : (dampers, L) float64
        The preview law's road-ahead term sum_j L_j z_{k+j} (N); the other laws ignore it
        (clipped-optimal's is 0).
    coeff : (dampers, L) float64
        Receives the coefficients (N s/m): within [c_min, c_max] for a semi-active law; for
        hybrid-ideal the passive dampers beside the actuators, c_sp and c_dp (not clipped:
        they are not the semi-active dampers).
    force : (dampers, L) or (0, L) float64
        Receives hybrid-ideal's actuator forces (N, positive pushing the slot's ends apart
        like a damper's c v): c_sky1 v_b - c_grd v_a and c_sky2 v_s + c_grd v_a. The
        semi-active laws leave it as it is (zero: they command none).
    lanes : int
        Lanes in use.
    """
    law = laws[row]
    one_law = True
    for lane in range(1, lanes):
        one_law = one_law and laws[row + lane] == law
    if one_law:  # a study's usual block: each law's loop over every lane, SIMD
        _law_lanes(law, gains, row, x, v, z, idx, passive, c_min, c_max, ff, coeff, force, 0, lanes)
    else:
        for lane in range(lanes):
            _law_lanes(laws[row + lane], gains, row, x, v, z, idx, passive, c_min, c_max, ff, coeff, force, lane,
                       lane + 1)


@njit(cache=True, error_model="numpy", inline="always")
def predict_lanes(gains, row, x, v, z0, z1, idx, coeff, xp, vp, lo, hi):
    """The state one step ahead for a full-state law's lanes: X_{k+1} = Phi X_k + Gamma F_k +
    g0 z_k + g1 z_{k+1} (``preview.prediction``'s block after the state gains in ``gains``).

    Parameters
    ----------
    gains : (B, g) float64
        Each candidate's gain vector: nd (2n + 1) state gains, then 2n rows of [Phi | Gamma | g0 | g1].
    row : int
        The block's first candidate.
    x, v : (n, L) float64
        This step's positions and velocities (m, m/s).
    z0, z1 : (L,) float64
        Road height now and at the next step (m); a law without preview passes z0 twice.
    idx : (5,) int64
        Body positions.
    coeff : (dampers, L) float64
        This step's coefficients (N s/m): the force over the step is taken as c * v_rel at its start.
    xp, vp : (n, L) float64
        Receive the predicted positions and velocities.
    lo, hi : int
        The lanes lo ... hi - 1 (each a full-state law's: the block is read past the state gains).
    """
    n, n_damp = x.shape[0], coeff.shape[0]
    base, width = n_damp * (2 * n + 1), 2 * n + n_damp + 2
    body, axle, stator = idx[BODY], idx[AXLE], idx[STATOR]
    for lane in range(lo, hi):
        g = gains[row + lane]
        f_s = coeff[S, lane] * (v[body, lane] - v[axle, lane])
        f_a = coeff[A, lane] * (v[stator, lane] - v[axle, lane]) if n_damp > 1 else 0.0
        for i in range(2 * n):
            o = base + i * width
            acc = g[o + 2 * n + n_damp] * z0[lane] + g[o + 2 * n + n_damp + 1] * z1[lane] + g[o + 2 * n] * f_s
            if n_damp > 1:
                acc += g[o + 2 * n + 1] * f_a
            for j in range(n):
                acc += g[o + j] * x[j, lane] + g[o + n + j] * v[j, lane]
            if i < n:
                xp[i, lane] = acc
            else:
                vp[i - n, lane] = acc


@njit(cache=True, error_model="numpy")
def command_dampers(law, gains, x, v, z, idx, passive, c_min, c_max, coeff, force, ff=None):
    """``command_block`` for one candidate: one-dimensional arrays, one law.

    Parameters
    ----------
    law : int
        Any law id.
    gains : (g,) float64
        As ``command_block``'s row.
    x, v : (n,) float64
        Positions and velocities (m, m/s).
    z : float
        Road height (m).
    idx : (5,) int64
        Body positions.
    passive, c_min, c_max : (dampers,) float64
        Passive coefficients and the coefficient range (N s/m).
    coeff, force : (dampers,) float64
        Receive the coefficients (N s/m) and actuator forces (N), as ``command_block``'s.
    ff : (dampers,) float64, optional
        The preview law's road-ahead term (N); default none.
    """
    n, n_damp = x.shape[0], coeff.shape[0]
    lane_c, lane_u = coeff.reshape((n_damp, 1)), force.reshape((force.shape[0], 1))
    lane_ff = np.zeros((n_damp, 1)) if ff is None else ff.reshape((n_damp, 1))
    command_block(np.array([law], np.int64), gains.reshape((1, gains.shape[0])), 0, x.reshape((n, 1)),
                  v.reshape((n, 1)), np.array([z]), idx, passive.reshape((1, n_damp)), c_min.reshape((1, n_damp)),
                  c_max.reshape((1, n_damp)), lane_ff, lane_c, lane_u, 1)


@njit(cache=True, error_model="numpy")
def command_next(law, gains, x, v, z, z_next, idx, passive, c_min, c_max, coeff, ff_next, out):
    """A full-state law's command for the next step, at the state ``predict_lanes`` gives.

    Parameters
    ----------
    law : int
        A law of ``SEQUENCE_LAWS``.
    gains, x, v, z, idx, passive, c_min, c_max
        As ``command_dampers``'s (this step's state and road height).
    z_next : float
        The road height at the next step (m): the preview's, or ``z`` without one.
    coeff : (dampers,) float64
        This step's coefficients (N s/m).
    ff_next : (dampers,) float64
        The road-ahead term at the next step (N; zeros without preview).
    out : (dampers,) float64
        Receives the next step's coefficients (N s/m).
    """
    n, n_damp = x.shape[0], coeff.shape[0]
    xp, vp = np.zeros((n, 1)), np.zeros((n, 1))
    row_gains = gains.reshape((1, gains.shape[0]))
    predict_lanes(row_gains, 0, x.reshape((n, 1)), v.reshape((n, 1)), np.array([z]), np.array([z_next]), idx,
                  coeff.reshape((n_damp, 1)), xp, vp, 0, 1)
    command_block(np.array([law], np.int64), row_gains, 0, xp, vp, np.array([z_next]), idx,
                  passive.reshape((1, n_damp)), c_min.reshape((1, n_damp)), c_max.reshape((1, n_damp)),
                  ff_next.reshape((n_damp, 1)), out.reshape((n_damp, 1)), np.zeros((0, 1)), 1)


@njit(cache=True, error_model="numpy")
def command_coefficients(law, gains, x, v, z, idx, passive, c_min, c_max, out, ff=None):
    """The coefficients ``command_dampers`` commands, without its actuator forces.

    Parameters
    ----------
    law, gains, x, v, z, idx, passive, c_min, c_max
        As ``command_dampers``.
    out : (dampers,) float64
        Receives the coefficients (N s/m); a force law's actuator forces are dropped.
    ff : (dampers,) float64, optional
        The preview law's road-ahead term (N).
    """
    command_dampers(law, gains, x, v, z, idx, passive, c_min, c_max, out, np.zeros(out.shape[0]), ff)
