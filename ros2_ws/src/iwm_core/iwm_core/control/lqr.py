"""LQR design for the clipped-optimal law (beyond the paper).

The design model treats each damper's total force as an input and the road *velocity*
as white noise (an ISO 8608 road with w = 2 has a flat velocity PSD), so the LQR on the
spring-deflection coordinates is the H2-optimal full-state controller for the paper's
comfort/handling weights. States: the stretch of every spring (a spanning tree: 5 springs
for 5 bodies, 3 for 3) and the body velocities; the radial force enters as its mean
negative stiffness across the bearing.

Cost: E[ SMA^2/s_a^2 + rho_td TD^2/s_td^2 + rho_mgd MGD^2/s_mgd^2 + rho_sd SD^2/s_sd^2
+ r sum_j (u_j / F_ref)^2 ], each signal normalised by its passive RMS s_* so the weights
are relative. The gain is returned in absolute coordinates, laid out as
``laws.command_coefficients`` expects: per damper [K_x (n), K_v (n), k_z].
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from iwm_core.lazy import lazy_module
from iwm_core.physics.models import LumpedModel

if TYPE_CHECKING:
    from scipy import linalg
else:  # scipy.linalg's import takes 0.2-0.4 s, needed only where a clipped-optimal gain is made
    linalg = lazy_module("scipy.linalg")

__all__ = ["LqrWeights", "lqr_gains"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class LqrWeights:
    rho_td: float = 1.0  # tyre deflection against comfort
    rho_mgd: float = 0.2  # gap deformation
    rho_sd: float = 0.05  # suspension deflection (stroke)
    r: float = 1e-3  # control effort
    force_ref: float = 1000.0  # N


def _rigid_motor(model: LumpedModel) -> tuple[LumpedModel, float]:
    """The model with rotor and stator as one body (the bearing mode removed), and the
    bearing's compliance factor m_r / k_b: quasi-statically MGD = -(m_r / k_b) a_motor."""
    rotor_mass = model.masses[model.index(model.rotor)]
    bearing = next(s for s in model.springs if {s.upper, s.lower} == {model.rotor, model.stator})
    bodies = tuple(b for b in model.bodies if b != model.rotor)
    masses = tuple(m + (rotor_mass if b == model.stator else 0.0)
                   for b, m in zip(model.bodies, model.masses) if b != model.rotor)
    springs = tuple(s for s in model.springs if s is not bearing)
    reduced = replace(model, bodies=bodies, masses=masses, springs=springs, rotor=model.stator)
    return reduced, rotor_mass / bearing.stiffness


def lqr_gains(model: LumpedModel, passive_rms: Array, weights: LqrWeights | None = None,
              negative_stiffness: float = 0.0) -> Array:
    """The clipped-optimal law's gain: LQR on a design model, flattened for the kernel.

    The design model holds rotor and stator rigidly together: the ~130 Hz bearing mode lies
    above what a damper commanded at 1 kHz should act on (a design that feeds the bearing
    stretch back excites it through the sampled, clipped coefficient), and MGD is weighted
    through its quasi-static image, the motor's acceleration times m_r/k_b. The rotor's
    gains are zero; the stator carries the motor's.

    Parameters
    ----------
    model : LumpedModel
        The plant.
    passive_rms : (4,) ndarray
        SMA, TD, SD, MGD of the passive design (the outputs' normalisation).
    weights : LqrWeights, optional
        Output and effort weights; default ``LqrWeights()``.
    negative_stiffness : float, default 0.0
        The radial force's mean negative stiffness (N/m).

    Returns
    -------
    (n_dampers * (2n + 1),) ndarray
        Per damper: [K_x (n), K_v (n), k_z], force = -(K_x x + K_v v + k_z z).
    """
    weights = weights or LqrWeights()
    full = model
    model, compliance = _rigid_motor(full)
    if negative_stiffness:
        k_b = next(s.stiffness for s in full.springs if {s.upper, s.lower} == {full.rotor, full.stator})
        compliance *= k_b / (k_b - negative_stiffness)
    n = model.n_dof
    e, r_road, rates = model.spring_tree()  # q = E x - r z
    minv = np.diag(1.0 / model.mass_vector)
    inc = model.damper_incidence  # (nd, n)
    nd = inc.shape[0]
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = e
    a[n:, :n] = -minv @ e.T @ np.diag(rates)
    b = np.zeros((2 * n, nd))
    b[n:] = -minv @ inc.T
    body, axle, tyre, _, stator = model.output_indices()
    s_a, s_td, s_sd, s_mgd = (float(x) for x in passive_rms)
    e_inv = np.linalg.inv(e)
    # output rows in (q, v) coordinates; x = E^-1 (q + r z), z does not enter the design
    c_acc, d_acc = a[n + body] / s_a, b[n + body] / s_a
    td = np.zeros(2 * n)  # x_tyre - z = (E^-1 q)_tyre, as E^-1 r = 1 (all bodies ride with z)
    td[:n] = e_inv[tyre] / s_td
    sd = np.zeros(2 * n)
    sd[:n] = (e_inv[body] - e_inv[axle]) / s_sd
    c_mgd, d_mgd = compliance * a[n + stator] / s_mgd, compliance * b[n + stator] / s_mgd
    q = (np.outer(c_acc, c_acc) + weights.rho_td * np.outer(td, td)
         + weights.rho_mgd * np.outer(c_mgd, c_mgd) + weights.rho_sd * np.outer(sd, sd))
    rr = (np.outer(d_acc, d_acc) + weights.rho_mgd * np.outer(d_mgd, d_mgd)
          + weights.r / weights.force_ref**2 * np.eye(nd))
    nn = np.outer(c_acc, d_acc) + weights.rho_mgd * np.outer(c_mgd, d_mgd)
    p = linalg.solve_continuous_are(a, b, q, rr, s=nn)
    k = np.linalg.solve(rr, b.T @ p + nn.T)  # u = -K [q; v]
    k_q, k_v = k[:, :n], k[:, n:]
    k_x = k_q @ e  # q = E x - r z
    k_z = -k_q @ r_road
    # back to the full model's bodies: the rotor gets zero gains
    keep = [full.index(b) for b in model.bodies]
    kx_full = np.zeros((nd, full.n_dof))
    kv_full = np.zeros((nd, full.n_dof))
    kx_full[:, keep], kv_full[:, keep] = k_x, k_v
    return np.concatenate([np.concatenate([kx_full[d], kv_full[d], [k_z[d]]]) for d in range(nd)])
