"""What any controller acting at the two damper locations can reach: the active H2 bound.

The dampers are replaced by ideal force actuators (no passivity, no range, no force limit)
and the road velocity is white (an ISO 8608 road with waviness 2 has a flat velocity PSD),
so for the four outputs' variances the full-state LQR is the optimal causal controller
(Gaussian, quadratic: no nonlinear or time-varying law does better without road preview).
The radial force enters as its mean negative stiffness across the bearing, as in
``spectral``. The set of achievable variance vectors of a linear system under state
feedback is convex, so sweeping the weights of

    E[ SMA²/s_a² + ρ_td TD²/s_td² + ρ_sd SD²/s_sd² + ρ_mgd MGD²/s_mgd² + r Σ (u/F_ref)² ]

(each output normalised by its passive RMS s) traces its Pareto front; as r -> 0 the
actuators are free. Every design, and the passive one (u = c · relative velocity, the same
evaluation path; tested against ``spectral.stationary_rms``), is scored by the exact
stationary RMS over the road band, the way the optimiser scores passive designs.

State: the stretch q of every spring (a spanning tree: 5 springs for 5 bodies) and the
body velocities v; input: the road velocity ż; outputs: SMA = v̇_body, TD = q_tyre,
SD = x_body − x_axle, MGD = x_rotor − x_stator.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from iwm_core.lazy import lazy_module
from iwm_core.physics.models import LumpedModel, build_model
from iwm_core.physics.parameters import SuspensionParameters
from iwm_core.physics.roads import REFERENCE_FREQUENCY, WAVINESS, class_psd_level
from iwm_core.physics.spectral import frequency_grid, linearised_radial_stiffness
from iwm_core.physics.srm import SrmParameters

if TYPE_CHECKING:
    from scipy import linalg
else:  # scipy.linalg's import takes 0.2-0.4 s, needed only where a gain is designed (not by a node's start)
    linalg = lazy_module("scipy.linalg")

__all__ = ["ActiveDesign", "ActiveModel", "active_model", "closest_to", "refine_closest", "sweep_active"]

Array = NDArray[np.float64]
FORCE_REF = 1000.0  # N, the effort normalisation


@dataclass(frozen=True)
class ActiveModel:
    """The (q, v) state space with the dampers' forces as inputs."""

    a: Array  # (2n, 2n), no dampers
    b: Array  # (2n, nd): damper force inputs (a damper pushes its ends apart: -inc^T u)
    g: Array  # (2n,): road velocity input
    c: Array  # (4, 2n): SMA, TD, SD, MGD
    d: Array  # (4, nd)
    incidence: Array  # (nd, n): relative velocity across each damper
    passive: Array  # (nd,) passive coefficients (N s/m)
    speed: float  # m/s
    road_class: str

    @property
    def n(self) -> int:
        return int(self.incidence.shape[1])

    def passive_gain(self, coefficients: Array | None = None) -> Array:
        """The gain that makes force actuators behave as passive dampers.

        Parameters
        ----------
        coefficients : (nd,) ndarray, optional
            Damper coefficients (N s/m); default the passive ones.

        Returns
        -------
        (nd, 2n) ndarray
            K with u = K s: K = [0, diag(c) inc].
        """
        c = self.passive if coefficients is None else np.asarray(coefficients, float)
        k = np.zeros((len(c), 2 * self.n))
        k[:, self.n:] = c[:, None] * self.incidence
        return k

    def rms(self, gains: Array, points: int = 1500) -> Array:
        """Stationary RMS under full-state feedback u = K s, on the model's road class and speed.

        Parameters
        ----------
        gains : (B, nd, 2n) array_like
            One gain K per design.
        points : int, default 1500
            Frequencies of the integration grid.

        Returns
        -------
        (B, 4) ndarray
            RMS of SMA (m/s^2), TD, SD, MGD (m); inf for an unstable closed loop.
        """
        gains = np.asarray(gains, float).reshape(-1, self.b.shape[1], 2 * self.n)
        a_cl = self.a[None] + self.b[None] @ gains  # ṡ = A s + B u, u = K s (B carries the -inc^T)
        c_cl = self.c[None] + self.d[None] @ gains
        f = frequency_grid(self.speed, points)
        jw = 2j * np.pi * f
        lam, vec = np.linalg.eig(a_cl)
        modal_in = np.linalg.solve(vec, np.broadcast_to(self.g.astype(complex), a_cl.shape[:2])[..., None])[..., 0]
        residues = (c_cl.astype(complex) @ vec) * modal_in[:, None, :]
        h = residues @ (1.0 / (jw[None, None, :] - lam[:, :, None]))  # (B, 4, F) per unit road velocity
        spatial = f / self.speed
        height_psd = class_psd_level(self.road_class) * (spatial / REFERENCE_FREQUENCY) ** (-WAVINESS) / self.speed
        velocity_psd = (2 * np.pi * f) ** 2 * height_psd
        out = np.sqrt(np.trapezoid(np.abs(h) ** 2 * velocity_psd, f, axis=-1))
        out[np.max(lam.real, axis=1) >= 0] = np.inf
        return np.asarray(out)

    def lqr(self, rho_td: float, rho_sd: float, rho_mgd: float, r: float, scale: Array) -> Array:
        """The full-state LQR gain for output weights and an effort penalty.

        Parameters
        ----------
        rho_td, rho_sd, rho_mgd : float
            Weights of TD, SD and MGD against SMA (weight 1), on outputs normalised by ``scale``.
        r : float
            Effort weight, on forces normalised by 1 kN.
        scale : (4,) array_like
            Normalisation of SMA, TD, SD, MGD (the passive RMS).

        Returns
        -------
        (nd, 2n) ndarray
            K with u = K s (N per state unit).
        """
        w = np.diag(np.array([1.0, rho_td, rho_sd, rho_mgd]) / np.asarray(scale, float) ** 2)
        q = self.c.T @ w @ self.c
        rr = self.d.T @ w @ self.d + r / FORCE_REF ** 2 * np.eye(self.d.shape[1])
        nn = self.c.T @ w @ self.d
        # the plant is ṡ = A s + B u with u entering through B; LQR: u = -K_lqr s, here u = K s
        p = linalg.solve_continuous_are(self.a, self.b, q, rr, s=nn)
        return -np.linalg.solve(rr, self.b.T @ p + nn.T)


def _with_bearing(model: LumpedModel, extra: float) -> LumpedModel:
    """The bearing spring softened by the radial force's mean negative stiffness ``extra`` (N/m)."""
    springs = tuple(replace(s, stiffness=s.stiffness - extra) if {s.upper, s.lower} == {model.rotor, model.stator}
                    else s for s in model.springs)
    return replace(model, springs=springs)


def active_model(params: SuspensionParameters, srm: SrmParameters | None, speed: float,
                 road_class: str = "C") -> ActiveModel:
    """The linearised plant with ideal force actuators at the two damper locations.

    The radial force enters as its mean negative stiffness on the bearing spring.

    Parameters
    ----------
    params : SuspensionParameters
        The design.
    srm : SrmParameters or None
        The motor; None: radial force off.
    speed : float
        m/s.
    road_class : str, default "C"
        The ISO 8608 class the RMS are computed on.

    Returns
    -------
    ActiveModel
        State space in (spring deflections, velocities) with damper-force inputs.
    """
    model = _with_bearing(build_model(params), linearised_radial_stiffness(params, srm))
    n = model.n_dof
    e, r_road, rates = model.spring_tree()
    minv = np.diag(1.0 / model.mass_vector)
    inc = model.damper_incidence
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = e
    a[n:, :n] = -minv @ e.T @ np.diag(rates)
    b = np.zeros((2 * n, inc.shape[0]))
    b[n:] = -minv @ inc.T
    g = np.zeros(2 * n)
    g[:n] = -r_road
    body, axle, tyre, rotor, stator = model.output_indices()
    e_inv = np.linalg.inv(e)
    c = np.zeros((4, 2 * n))
    d = np.zeros((4, inc.shape[0]))
    c[0], d[0] = a[n + body], b[n + body]
    c[1, :n] = e_inv[tyre]  # x_tyre - z: every body rides with z (E^-1 r = 1)
    c[2, :n] = e_inv[body] - e_inv[axle]
    c[3, :n] = e_inv[rotor] - e_inv[stator]
    return ActiveModel(a, b, g, c, d, inc, model.damper_coefficients, speed, road_class)


@dataclass(frozen=True)
class ActiveDesign:
    weights: Array  # (D, 4): rho_td, rho_sd, rho_mgd, r
    rms: Array  # (D, 4)
    improvement: Array  # (D, 4) % against passive


def sweep_active(model: ActiveModel, samples: int = 2000, seed: int = 1, points: int = 600) -> ActiveDesign:
    """The active front: LQR designs over random log-uniform weights.

    Parameters
    ----------
    model : ActiveModel
        The plant with force actuators.
    samples : int, default 2000
        Weight sets (rho in [1e-3, 1e3], r in [1e-6, 1e-1]).
    seed : int, default 1
        Random seed of the weights.
    points : int, default 600
        Frequencies per RMS.

    Returns
    -------
    ActiveDesign
        Weights, RMS and improvements (%) against the passive dampers.
    """
    rng = np.random.default_rng(seed)
    passive = model.rms(model.passive_gain()[None], points)[0]
    logs = np.column_stack([rng.uniform(-3, 3, (samples, 3)), rng.uniform(-6, -1, samples)])
    weights = 10.0 ** logs
    gains = []
    kept = []
    for i, (td, sd, mgd, r) in enumerate(weights):
        try:
            gains.append(model.lqr(td, sd, mgd, r, passive))
            kept.append(i)
        except (np.linalg.LinAlgError, ValueError):
            continue
    rms = model.rms(np.array(gains), points)
    return ActiveDesign(weights[kept], rms, 100 * (1 - rms / passive[None]))


def refine_closest(model: ActiveModel, sweep: ActiveDesign, target: Array, starts: int = 6,
                   points: int = 600) -> tuple[Array, Array, float]:
    """The active design closest to a target (largest worst ratio of improvement to target).

    Nelder-Mead on the log-weights from the sweep's best ``starts`` points (the max-min is
    not smooth: several starts).

    Parameters
    ----------
    model : ActiveModel
        The plant with force actuators.
    sweep : ActiveDesign
        ``sweep_active``'s result, where the starts come from.
    target : (4,) ndarray
        Improvements (%) to reach (the paper's Table 5).
    starts : int, default 6
        Local searches.
    points : int, default 600
        Frequencies per RMS during the search.

    Returns
    -------
    weights : (4,) ndarray
        rho_td, rho_sd, rho_mgd, r.
    improvement : (4,) ndarray
        % on the full frequency grid.
    ratio : float
        The worst ratio improvement / target (1 or more: the target is reached).
    """
    from scipy.optimize import minimize

    passive = model.rms(model.passive_gain()[None])[0]

    def score(log_weights: Array, grid: int = points) -> float:
        td, sd, mgd, r = 10.0 ** np.asarray(log_weights)
        try:
            gain = model.lqr(td, sd, mgd, r, passive)
        except (np.linalg.LinAlgError, ValueError):
            return 1e3
        value = float(np.min((100 * (1 - model.rms(gain[None], grid)[0] / passive)) / target))
        return -value if np.isfinite(value) else 1e3

    ratios = np.min(sweep.improvement / np.asarray(target)[None], axis=1)
    ratios = np.where(np.isfinite(ratios), ratios, -np.inf)
    best_x, best_f = None, np.inf
    for i in np.argsort(ratios)[::-1][:starts]:
        result = minimize(score, np.log10(sweep.weights[i]), method="Nelder-Mead",
                          options={"xatol": 1e-3, "fatol": 1e-5, "maxiter": 600})
        if result.fun < best_f:
            best_x, best_f = result.x, float(result.fun)
    assert best_x is not None
    weights = 10.0 ** best_x
    gain = model.lqr(float(weights[0]), float(weights[1]), float(weights[2]), float(weights[3]), passive)
    improvement = 100 * (1 - model.rms(gain[None])[0] / passive)
    return weights, improvement, float(np.min(improvement / np.asarray(target)))


def closest_to(improvement: Array, target: Array) -> tuple[int, float]:
    """The point closest to a target: the largest smallest ratio of improvement to target.

    Parameters
    ----------
    improvement : (P, 4) ndarray
        Improvements (%) of the points.
    target : (4,) ndarray
        Improvements (%) to reach.

    Returns
    -------
    index : int
        The point.
    ratio : float
        Its smallest ratio over the four indices (1 or more: it reaches the target in every
        index at once).
    """
    ratio = np.min(np.asarray(improvement) / np.asarray(target)[None], axis=1)
    ratio = np.where(np.isfinite(ratio), ratio, -np.inf)
    best = int(np.argmax(ratio))
    return best, float(ratio[best])
