"""Preview LQR: the H2-optimal sampled-data controller that knows the road ahead (beyond the paper).

The design model is ``bounds.ActiveModel`` (the whole 5-DOF plant, the radial force as its mean
negative stiffness, the dampers' forces as inputs, the road *velocity* as the disturbance)
sampled at the control step ``dt``: the force is held over a step (zero-order hold, as the
kernel does) and the road height is linear between samples (first-order hold, as the kernel
does), so the road velocity ``w_k = (z_{k+1} - z_k) / dt`` is constant over step k and the
sampled model is exact for the linear plant:

    s_{k+1} = Ad s_k + Bd u_k + Gd w_k,      s = [q; v],  q = E x - r z (spring stretches)

Cost: sum_k y_k' W y_k + u_k' R u_k with y = C s + D u (SMA, TD, SD, MGD normalised by their
passive RMS, as ``lqr``'s). With the road velocities w_k ... w_{k+N-1} known (N steps of
preview) and the rest unknown white noise, the optimal law is (Tomizuka's preview control,
here with the cross term S = C'WD):

    u_k = -K s_k - sum_{i<N} Kw_i w_{k+i},   K = M^-1 (Bd' P Ad + S'),  M = R + Bd' P Bd,
    Kw_i = M^-1 Bd' (Ac')^i P Gd,            Ac = Ad - Bd K,

with P the discrete Riccati solution; ``preview_gains`` computes it so, and
``augmented_preview_gains`` the same gains from the Riccati equation of the state augmented
with the preview's shift register (the test holds the two equal).

Written on road *heights* (what a sensor gives), the preview term is sum_{j<=N} L_j z_{k+j}
with L_j = (Kw_{j-1} - Kw_j) / dt (Kw_{-1} = Kw_N = 0).

``prediction`` is the same sampled model in absolute coordinates: the state one step ahead
from this step's state, force and road, with which a controller sends the command for the
next step beside this one's (a late answer is then covered by a prediction, not by a stale
command: see ``laws``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from iwm_core.control.bounds import FORCE_REF, ActiveModel, active_model
from iwm_core.lazy import lazy_module
from iwm_core.physics.models import build_model
from iwm_core.physics.parameters import SuspensionParameters
from iwm_core.physics.roads import REFERENCE_FREQUENCY, WAVINESS, class_psd_level
from iwm_core.physics.spectral import frequency_grid
from iwm_core.physics.srm import SrmParameters

if TYPE_CHECKING:
    from scipy import linalg
else:  # scipy.linalg's import takes 0.2-0.4 s: only where a gain is designed
    linalg = lazy_module("scipy.linalg")

__all__ = ["PreviewDesign", "SampledModel", "augmented_preview_gains", "design_preview", "feedforward",
           "height_weights", "prediction", "preview_gains", "preview_rms", "sampled_model"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SampledModel:
    """``ActiveModel`` sampled at ``dt``: force held, road velocity constant over a step."""

    ad: Array  # (2n, 2n)
    bd: Array  # (2n, nd)
    gd: Array  # (2n,)
    c: Array  # (4, 2n) outputs SMA, TD, SD, MGD
    d: Array  # (4, nd)
    dt: float
    continuous: ActiveModel


def sampled_model(model: ActiveModel, dt: float) -> SampledModel:
    """The exact sampled model (one matrix exponential of the augmented system).

    Parameters
    ----------
    model : ActiveModel
        The continuous plant with force inputs and road-velocity input.
    dt : float
        Step (s).

    Returns
    -------
    SampledModel
        Ad, Bd, Gd and the continuous output map.
    """
    ns, nd = model.a.shape[0], model.b.shape[1]
    big = np.zeros((ns + nd + 1, ns + nd + 1))
    big[:ns, :ns] = model.a
    big[:ns, ns:ns + nd] = model.b
    big[:ns, ns + nd] = model.g
    phi = linalg.expm(big * dt)
    return SampledModel(phi[:ns, :ns], phi[:ns, ns:ns + nd], phi[:ns, ns + nd], model.c, model.d, dt, model)


def _weights(sm: SampledModel, rho: tuple[float, float, float], r: float, scale: Array
             ) -> tuple[Array, Array, Array]:
    """Q, R, S of the sampled cost for weights (rho_td, rho_sd, rho_mgd) and effort r."""
    rho_td, rho_sd, rho_mgd = rho
    w = np.diag(np.array([1.0, rho_td, rho_sd, rho_mgd]) / np.asarray(scale, float) ** 2)
    q = sm.c.T @ w @ sm.c
    rr = sm.d.T @ w @ sm.d + r / FORCE_REF ** 2 * np.eye(sm.d.shape[1])
    s = sm.c.T @ w @ sm.d
    return q, rr, s


def preview_gains(sm: SampledModel, rho: tuple[float, float, float], r: float, scale: Array,
                  n_preview: int) -> tuple[Array, Array]:
    """The preview LQR's state gain and road-velocity preview gains (Riccati recursion).

    Parameters
    ----------
    sm : SampledModel
        The sampled plant.
    rho : (rho_td, rho_sd, rho_mgd)
        Weights of TD, SD, MGD against SMA on outputs normalised by ``scale``.
    r : float
        Effort weight, on forces normalised by 1 kN.
    scale : (4,) array_like
        SMA, TD, SD, MGD normalisation (the passive RMS).
    n_preview : int
        Steps of road velocity known ahead (0: none).

    Returns
    -------
    k : (nd, 2n) ndarray
        u = -k s - ...
    kw : (n_preview, nd) ndarray
        ... - sum_i kw[i] w_{k+i} (N per m/s).
    """
    q, rr, s = _weights(sm, rho, r, scale)
    p = linalg.solve_discrete_are(sm.ad, sm.bd, q, rr, s=s)
    m = rr + sm.bd.T @ p @ sm.bd
    k = np.linalg.solve(m, sm.bd.T @ p @ sm.ad + s.T)
    ac_t = (sm.ad - sm.bd @ k).T
    kw = np.zeros((n_preview, sm.bd.shape[1]))
    h = p @ sm.gd
    m_inv_bt = np.linalg.solve(m, sm.bd.T)
    for i in range(n_preview):
        kw[i] = m_inv_bt @ h
        h = ac_t @ h
    return k, kw


def augmented_preview_gains(sm: SampledModel, rho: tuple[float, float, float], r: float, scale: Array,
                            n_preview: int) -> tuple[Array, Array]:
    """``preview_gains`` from the Riccati equation of the state augmented with the preview.

    The augmented state is [s; w_k ... w_{k+N-1}], the register shifting one sample a step
    and the newest sample entering as unknown noise; its LQR gain's blocks are K and Kw. A
    second derivation of the same law, for the tests (a small N: the equation grows with N).

    Parameters
    ----------
    sm, rho, r, scale, n_preview
        As ``preview_gains``'s (n_preview >= 1).

    Returns
    -------
    k, kw : ndarray
        As ``preview_gains``'s.
    """
    ns, nd, n = sm.ad.shape[0], sm.bd.shape[1], n_preview
    a = np.zeros((ns + n, ns + n))
    a[:ns, :ns] = sm.ad
    a[:ns, ns] = sm.gd
    a[ns:ns + n - 1, ns + 1:] = np.eye(n - 1)
    b = np.zeros((ns + n, nd))
    b[:ns] = sm.bd
    q0, rr, s0 = _weights(sm, rho, r, scale)
    q = np.zeros((ns + n, ns + n))
    q[:ns, :ns] = q0
    s = np.zeros((ns + n, nd))
    s[:ns] = s0
    p = linalg.solve_discrete_are(a, b, q, rr, s=s)
    gain = np.linalg.solve(rr + b.T @ p @ b, b.T @ p @ a + s.T)
    return gain[:, :ns], gain[:, ns:].T.copy()


def height_weights(kw: Array, dt: float) -> Array:
    """The preview term on road heights: sum_{j<=N} L_j z_{k+j} = sum_{i<N} Kw_i w_{k+i}.

    Parameters
    ----------
    kw : (N, nd) ndarray
        Road-velocity preview gains.
    dt : float
        Step (s).

    Returns
    -------
    (nd, N + 1) ndarray
        L_j = (Kw_{j-1} - Kw_j) / dt, with Kw_{-1} = Kw_N = 0.
    """
    n, nd = kw.shape
    padded = np.zeros((n + 2, nd))
    padded[1:n + 1] = kw
    return np.ascontiguousarray(((padded[:-1] - padded[1:]) / dt).T)


def preview_rms(sm: SampledModel, k: Array, kw: Array, road_class: str | None = None, points: int = 1500) -> Array:
    """Stationary RMS of the linear plant on ideal actuators under a preview law.

    The sampled closed loop's frequency response to the road height (z = e^{j w dt}), with the
    preview term sum_i Kw_i w_{k+i} = sum_i Kw_i z^i w_k, integrated over the ISO band.

    Parameters
    ----------
    sm : SampledModel
        The sampled plant.
    k, kw : ndarray
        ``preview_gains``'s.
    road_class : str, optional
        ISO 8608 class; default the model's.
    points : int, default 1500
        Frequencies of the integration grid.

    Returns
    -------
    (4,) ndarray
        RMS of SMA (m/s^2), TD, SD, MGD (m); inf for an unstable loop.
    """
    model = sm.continuous
    f = frequency_grid(model.speed, points)
    zeta = np.exp(2j * np.pi * f * sm.dt)
    a_cl = sm.ad - sm.bd @ k
    if np.max(np.abs(np.linalg.eigvals(a_cl))) >= 1.0:
        return np.full(4, np.inf)
    powers = zeta[:, None] ** np.arange(kw.shape[0])[None, :]  # (F, N)
    ff = powers @ kw.astype(complex)  # (F, nd): preview gain on w_k at each frequency
    ns = a_cl.shape[0]
    rhs = sm.gd[None, :] - ff @ sm.bd.T  # (F, ns)
    lhs = zeta[:, None, None] * np.eye(ns)[None] - a_cl[None]
    s = np.linalg.solve(lhs, rhs[..., None])[..., 0]  # (F, ns) state per unit road velocity
    y = s @ (sm.c - sm.d @ k).T - ff @ sm.d.T  # (F, 4)
    velocity_per_height = (zeta - 1.0) / sm.dt  # w_k from the sampled heights
    spatial = f / model.speed
    height_psd = class_psd_level(road_class or model.road_class) * (spatial / REFERENCE_FREQUENCY) ** (
        -WAVINESS) / model.speed
    power = np.abs(y * velocity_per_height[:, None]) ** 2 * height_psd[:, None]
    return np.asarray(np.sqrt(np.trapezoid(power, f, axis=0)))


def prediction(params: SuspensionParameters, sm: SampledModel) -> Array:
    """The sampled model in absolute coordinates, flattened for the kernel's laws.

    X = [x; v] (positions, velocities); over step k with force F held and the road linear
    from z_k to z_{k+1}: X_{k+1} = Phi X_k + Gamma F_k + g0 z_k + g1 z_{k+1}.

    Parameters
    ----------
    params : SuspensionParameters
        The design (its spring tree maps stretches to positions).
    sm : SampledModel
        Its sampled model.

    Returns
    -------
    (2n * (2n + nd + 2),) ndarray
        Rows of [Phi | Gamma | g0 | g1], row-major.
    """
    e, r_road, _ = build_model(params).spring_tree()
    n, dt = e.shape[0], sm.dt
    t = np.zeros((2 * n, 2 * n))
    t[:n, :n] = e
    t[n:, n:] = np.eye(n)
    t_inv = np.linalg.inv(t)
    road = np.concatenate([r_road, np.zeros(n)])  # s = T X - road z
    phi = t_inv @ sm.ad @ t
    gamma = t_inv @ sm.bd
    g0 = t_inv @ (-sm.ad @ road - sm.gd / dt)
    g1 = t_inv @ (sm.gd / dt + road)
    return np.ascontiguousarray(np.column_stack([phi, gamma, g0, g1]).ravel())


@dataclass(frozen=True)
class PreviewDesign:
    """A preview law for the kernel and the controller: the state gain per damper in absolute
    coordinates [K_x (n), K_v (n), k_z] (force = -(K_x x + K_v v + k_z z) - sum_j L_j z_{k+j}),
    the prediction block, and the height weights L."""

    state_gain: Array  # (nd, 2n + 1)
    predict: Array  # (2n * (2n + nd + 2),)
    heights: Array  # (nd, N + 1)
    dt: float

    @property
    def horizon_steps(self) -> int:
        """Previewed samples beyond the present (N)."""
        return int(self.heights.shape[1] - 1)

    def vector(self) -> Array:
        """The law's gain vector for the kernel: state gains, then the prediction block."""
        return np.concatenate([self.state_gain.ravel(), self.predict])


def design_preview(params: SuspensionParameters, srm: SrmParameters | None, speed: float, dt: float,
                   passive_rms: Array, rho: tuple[float, float, float], r: float, preview_s: float) -> PreviewDesign:
    """The preview law for a plant: its gains in the kernel's layout.

    Parameters
    ----------
    params : SuspensionParameters
        The design.
    srm : SrmParameters or None
        The motor (its mean negative stiffness enters the model); None: radial force off.
    speed, dt : float
        m/s, s.
    passive_rms : (4,) ndarray
        The outputs' normalisation.
    rho : (rho_td, rho_sd, rho_mgd)
        Output weights against SMA.
    r : float
        Effort weight.
    preview_s : float
        Preview time (s); 0: none (the sampled full-state LQR).

    Returns
    -------
    PreviewDesign
        State gains, prediction and height weights.
    """
    sm = sampled_model(active_model(params, srm, speed), dt)
    n_preview = int(round(preview_s / dt))
    k, kw = preview_gains(sm, rho, r, passive_rms, n_preview)
    e, r_road, _ = build_model(params).spring_tree()
    n = e.shape[0]
    k_q, k_v = k[:, :n], k[:, n:]
    state_gain = np.column_stack([k_q @ e, k_v, -(k_q @ r_road)])  # -K s = -(K_q (E x - r z) + K_v v)
    return PreviewDesign(state_gain, prediction(params, sm), height_weights(kw, dt), dt)


def feedforward(sensed: Array, heights: Array, n_steps: int) -> Array:
    """The kernel's preview array for a run: each step's road-ahead term and previewed height.

    Parameters
    ----------
    sensed : (n_steps + 1 + N,) ndarray or longer
        The sensed road at the steps (``preview_sensor.sensed_heights``), m.
    heights : (nd, N + 1) ndarray
        The law's height weights L (N/m).
    n_steps : int
        Steps of the run.

    Returns
    -------
    (n_steps + 1, nd + 1) ndarray
        [k, d]: sum_j L[d, j] sensed[k + j] (N); [k, nd]: sensed[k] (m).
    """
    nd, width = heights.shape
    if sensed.size < n_steps + width:
        raise ValueError(f"preview: {sensed.size} sensed heights for {n_steps} steps and {width - 1} ahead")
    windows = np.lib.stride_tricks.sliding_window_view(sensed[:n_steps + width], width)
    out = np.empty((n_steps + 1, nd + 1))
    out[:, :nd] = windows @ heights.T
    out[:, nd] = sensed[:n_steps + 1]
    return out
