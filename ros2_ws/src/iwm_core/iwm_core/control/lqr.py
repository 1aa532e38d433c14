"""LQR design for the clipped-optimal law (beyond the paper).

The design model treats each damper's total force as an input and the road *velocity*
as white noise (an ISO 8608 road with w = 2 has a flat velocity PSD), so the LQR on the
spring-deflection coordinates is the H2-optimal full-state controller for the paper's
comfort/handling weights: ``bounds.ActiveModel``, the whole 5-DOF plant (the bearing mode
included) with the radial force as its mean negative stiffness across the bearing.

Cost: E[ SMA^2/s_a^2 + rho_td TD^2/s_td^2 + rho_mgd MGD^2/s_mgd^2 + rho_sd SD^2/s_sd^2
+ r sum_j (u_j / F_ref)^2 ], each signal normalised by its passive RMS s_* so the weights
are relative. The gain is returned in absolute coordinates, laid out as
``laws.command_coefficients`` expects: per damper [K_x (n), K_v (n), k_z].

An earlier design held rotor and stator rigid (the bearing mode removed, MGD through its
quasi-static image) for fear of exciting the ~130 Hz mode through the sampled, clipped
coefficient. Searched by the same closest-to-Table-5 rule, the full-state design reached a
worst ratio of 0.87 on the tuning road against the reduced one's 0.56 (``tune``, 2026-12-16):
the effort weight the search picks keeps the gains moderate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from iwm_core.control.bounds import active_model
from iwm_core.physics.models import build_model
from iwm_core.physics.parameters import SuspensionParameters
from iwm_core.physics.srm import SrmParameters

__all__ = ["LqrWeights", "lqr_gains"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class LqrWeights:
    rho_td: float = 1.0  # tyre deflection against comfort
    rho_mgd: float = 0.2  # gap deformation
    rho_sd: float = 0.05  # suspension deflection (stroke)
    r: float = 1e-3  # control effort, on forces normalised by bounds.FORCE_REF (1 kN)


def lqr_gains(params: SuspensionParameters, srm: SrmParameters | None, speed: float, passive_rms: Array,
              weights: LqrWeights | None = None) -> Array:
    """The clipped-optimal law's gain: full-state LQR on the linearised plant, flattened for the kernel.

    Parameters
    ----------
    params : SuspensionParameters
        The design.
    srm : SrmParameters or None
        The motor (its mean negative stiffness enters the design model); None: radial force off.
    speed : float
        m/s.
    passive_rms : (4,) ndarray
        SMA, TD, SD, MGD of the passive design (the outputs' normalisation).
    weights : LqrWeights, optional
        Output and effort weights; default ``LqrWeights()``.

    Returns
    -------
    (n_dampers * (2n + 1),) ndarray
        Per damper: [K_x (n), K_v (n), k_z], force = -(K_x x + K_v v + k_z z).
    """
    w = weights or LqrWeights()
    model = active_model(params, srm, speed)
    k = model.lqr(w.rho_td, w.rho_sd, w.rho_mgd, w.r, passive_rms)
    e, r_road, _ = build_model(params).spring_tree()  # q = E x - r z
    n = model.n
    k_q, k_v = k[:, :n], k[:, n:]  # u = K [q; v], u the damper force (pushing like c v)
    k_x, k_z = -(k_q @ e), k_q @ r_road
    return np.concatenate([np.concatenate([k_x[d], -k_v[d], [k_z[d]]]) for d in range(k.shape[0])])

