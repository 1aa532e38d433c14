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
    "SKYHOOK",
    "V_EPS",
    "command_coefficients",
    "command_dampers",
    "equivalent_coefficient",
]

V_EPS = 1e-3  # m/s, regularisation of the division by the relative velocity (assumed)


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
def _switched(on, force, v_rel, c_min, c_max):
    if on:
        return equivalent_coefficient(force, v_rel, c_min, c_max)
    return c_min


@njit(cache=True, error_model="numpy")
def command_coefficients(law, gains, x, v, z, idx, passive, c_min, c_max, out):
    """Write the commanded coefficient of each damper into ``out``.

    Parameters
    ----------
    law : int
        PASSIVE, SKYHOOK, GROUNDHOOK, HYBRID or CLIPPED_OPTIMAL (a force law's coefficients
        are ``command_dampers``'s; here any other id leaves ``out`` as it is).
    gains : (g,) float64
        ``GAIN_NAMES`` (N s/m), or the clipped-optimal law's flattened LQR gain.
    x, v : (n,) float64
        Positions and velocities of the bodies (m, m/s).
    z : float
        Road height (m).
    idx : (5,) int64
        Body, axle, tyre, rotor, stator positions in x.
    passive, c_min, c_max : (dampers,) float64
        Passive coefficients and the coefficient range (N s/m).
    out : (dampers,) float64
        Receives the coefficients (N s/m), within [c_min, c_max].
    """
    n_damp = out.shape[0]
    vb, va, vs = v[idx[BODY]], v[idx[AXLE]], v[idx[STATOR]]
    v_sp, v_dp = vb - va, vs - va
    if law == PASSIVE:
        for d in range(n_damp):
            out[d] = min(max(passive[d], c_min[d]), c_max[d])
        return
    if law == CLIPPED_OPTIMAL:
        n = x.shape[0]
        for d in range(n_damp):
            row = d * (2 * n + 1)
            force = -gains[row + 2 * n] * z
            for j in range(n):
                force -= gains[row + j] * x[j] + gains[row + n + j] * v[j]
            rel = v_sp if d == SUSPENSION else v_dp
            out[d] = equivalent_coefficient(force, rel, c_min[d], c_max[d])
        return
    c_sp, c_dp, c_sky1, c_sky2, c_grd = gains[0], gains[1], gains[2], gains[3], gains[4]
    if law == SKYHOOK:
        out[S] = _switched(v_sp * vb > 0.0, c_sp * v_sp + c_sky1 * vb, v_sp, c_min[S], c_max[S])
        if n_damp > 1:
            out[A] = _switched(v_dp * vs > 0.0, c_dp * v_dp + c_sky2 * vs, v_dp, c_min[A], c_max[A])
    elif law == GROUNDHOOK:
        out[S] = _switched(-v_sp * va >= 0.0, c_sp * v_sp - c_grd * va, v_sp, c_min[S], c_max[S])
        if n_damp > 1:
            out[A] = _switched(v_dp * va >= 0.0, c_dp * v_dp + c_grd * va, v_dp, c_min[A], c_max[A])
    elif law == HYBRID:  # eq. 35
        out[S] = equivalent_coefficient(c_sp * v_sp + c_sky1 * vb - c_grd * va, v_sp, c_min[S], c_max[S])
        if n_damp > 1:
            out[A] = equivalent_coefficient(c_dp * v_dp + c_sky2 * vs + c_grd * va, v_dp,
                                            c_min[A], c_max[A])



@njit(cache=True, error_model="numpy", inline="always")  # inlined: as a call of its own it slowed the batch 25 %
def command_dampers(law, gains, x, v, z, idx, passive, c_min, c_max, coeff, force):
    """Write each damper slot's command: its coefficient into ``coeff`` and its actuator
    force into ``force``.

    Parameters
    ----------
    law : int
        Any law id; the semi-active laws leave ``force`` as it is (zero: they command none).
    gains, x, v, z, idx, passive, c_min, c_max
        As ``command_coefficients``.
    coeff : (dampers,) float64
        Receives the coefficients (N s/m): within [c_min, c_max] for a semi-active law; for
        hybrid-ideal the passive dampers beside the actuators, c_sp and c_dp (not clipped:
        they are not the semi-active dampers).
    force : (dampers,) float64
        Receives hybrid-ideal's actuator forces (N, positive pushing the slot's ends apart
        like a damper's c v): c_sky1 v_b - c_grd v_a and c_sky2 v_s + c_grd v_a.
    """
    if law != HYBRID_IDEAL:
        command_coefficients(law, gains, x, v, z, idx, passive, c_min, c_max, coeff)
        return
    vb, va, vs = v[idx[BODY]], v[idx[AXLE]], v[idx[STATOR]]
    coeff[S] = gains[0]
    force[S] = gains[2] * vb - gains[4] * va
    if coeff.shape[0] > 1:
        coeff[A] = gains[1]
        force[A] = gains[3] * vs + gains[4] * va
