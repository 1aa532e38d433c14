"""Switched reluctance in-wheel motor: inductance, flux, torque and unbalanced radial force.

Paper eqs. 6-18 for a q-phase machine with N_r rotor poles. Angles: ``theta`` is the
mechanical rotor angle (rad); the electrical angle of phase k is
``x_k = N_r * theta - (k - 1) * 2 pi / q``, and ``x = 0`` is the unaligned position
(eq. 6 with phi_n = n pi gives L = L_u there and L = L_a at ``x = pi``).

Phase currents come from an ideal current-chopping controller: each phase carries
``i_ref`` while its electrical angle lies in [theta_on, theta_off), zero otherwise.
The voltage equations (eqs. 1-5) are not integrated: a chopping controller holds the
reference current, which is the operating point the radial-force model needs.

Radial force (eq. 17) per phase, with ``epsilon = x_r - x_s`` the rotor-stator offset:
``F_rk = T_k delta / (l_g + eps cos b_k) - T_k delta / (l_g - eps cos b_k)``, vertical
component ``F_d = sum_k F_rk cos b_k`` (eq. 18), in the sign convention of eq. 20
(``m_r x_r'' + k_b eps + F_d = 0``): F_d < 0 for eps > 0, a destabilising negative stiffness.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from iwm_core.errors import ConfigError
from iwm_core.yaml_files import CONFIG_DIR

__all__ = [
    "SrmParameters",
    "StiffnessSummary",
    "check_bearing_margin",
    "coenergy",
    "flux_linkage",
    "load_srm_parameters",
    "negative_stiffness",
    "phase_currents",
    "phase_electrical_angles",
    "phase_inductance",
    "phase_torque",
    "phase_torques",
    "radial_force_tables",
    "stiffness_summary",
    "torque_table",
    "vertical_radial_force",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SrmParameters:
    """Motor data. Symbols follow the paper; units SI (H, A, m, rad)."""

    N_r: int  # rotor poles
    q: int  # phases
    a_n: tuple[float, ...]  # aligned inductance polynomial L_a(i) = sum a_n i^n (H/A^n)
    b_n: tuple[float, ...]  # midway inductance polynomial L_m(i) = sum b_n i^n (H/A^n)
    L_u: float  # unaligned inductance (H), current independent
    l_g: float  # nominal air gap (m)
    delta: float  # pole overlap (coincidence) angle (rad)
    i_ref: float  # chopping reference current (A)
    theta_on: float  # electrical turn-on angle (rad, 0 = unaligned)
    theta_off: float  # electrical turn-off angle (rad)
    r_w: float  # wheel rolling radius (m): rotor speed = vehicle speed / r_w
    beta_spacing: float  # angle between neighbouring phase axes (rad)
    stiffness_margin: float  # largest allowed peak negative stiffness / k_b

    def __post_init__(self) -> None:
        checks: list[tuple[str, float, bool, str]] = [
            ("N_r", self.N_r, self.N_r >= 2, "an integer >= 2"),
            ("q", self.q, self.q >= 1, "an integer >= 1"),
            ("L_u", self.L_u, self.L_u > 0, "> 0 H"),
            ("l_g", self.l_g, self.l_g > 0, "> 0 m"),
            ("delta", self.delta, 0 < self.delta < np.pi, "in (0, pi) rad"),
            ("i_ref", self.i_ref, self.i_ref >= 0, ">= 0 A"),
            ("theta_on", self.theta_on, 0 <= self.theta_on < 2 * np.pi, "in [0, 2 pi) rad"),
            ("theta_off", self.theta_off, self.theta_on < self.theta_off <= 2 * np.pi,
             "in (theta_on, 2 pi] rad"),
            ("r_w", self.r_w, self.r_w > 0, "> 0 m"),
            ("beta_spacing", self.beta_spacing, 0 < self.beta_spacing <= np.pi, "in (0, pi] rad"),
            ("stiffness_margin", self.stiffness_margin, 0 < self.stiffness_margin < 1,
             "in (0, 1)"),
        ]
        for name, value, ok, allowed in checks:
            if not np.isfinite(value) or not ok:
                raise ConfigError(f"SRM parameter {name} = {value!r}: must be {allowed}")
        for name, coeffs in (("a_n", self.a_n), ("b_n", self.b_n)):
            if len(coeffs) == 0 or not all(np.isfinite(c) for c in coeffs):
                raise ConfigError(f"SRM parameter {name}: must be a non-empty list of finite numbers")

    @property
    def phase_axis_cosines(self) -> Array:
        """cos(beta_k), beta_k = (k - 1) * beta_spacing: projection of each phase axis on vertical."""
        return np.asarray(np.cos(np.arange(self.q) * self.beta_spacing), dtype=float)


_SCALAR_FIELDS = ("L_u", "l_g", "delta", "i_ref", "theta_on", "theta_off", "r_w",
                  "beta_spacing", "stiffness_margin")
SRM_OVERRIDE_KEYS: tuple[str, ...] = _SCALAR_FIELDS


def load_srm_parameters(path: Path | None = None, overrides: dict[str, float] | None = None
                        ) -> SrmParameters:
    """Motor data from a YAML file, then overrides.

    Parameters
    ----------
    path : Path, optional
        Default the shipped ``config/srm.yaml``.
    overrides : dict of str to float, optional
        Values by symbol (SI).

    Returns
    -------
    SrmParameters
        Validated; ConfigError names a bad value and its range.
    """
    from iwm_core.physics.parameters import read_annotated_yaml  # local: parameters imports this module's keys

    values = read_annotated_yaml(path or CONFIG_DIR / "srm.yaml", "srm")
    values.update(overrides or {})
    try:
        return SrmParameters(
            N_r=int(values["N_r"]), q=int(values["q"]),
            a_n=tuple(float(a) for a in values["a_n"]), b_n=tuple(float(b) for b in values["b_n"]),
            **{name: float(values[name]) for name in _SCALAR_FIELDS},
        )
    except KeyError as missing:
        raise ConfigError(f"SRM parameter {missing.args[0]} is missing from the motor data") from None


def _poly_integrals(coeffs: tuple[float, ...], i: Array) -> tuple[Array, Array, Array]:
    """sum c_n i^n, its integral sum c_n i^(n+1)/(n+1), and the double integral."""
    value = np.zeros_like(i)
    first = np.zeros_like(i)
    second = np.zeros_like(i)
    for n, c in enumerate(coeffs):
        value = value + c * i**n
        first = first + c * i ** (n + 1) / (n + 1)
        second = second + c * i ** (n + 2) / ((n + 1) * (n + 2))
    return value, first, second


def _angle_weights(x: Array) -> tuple[Array, Array, Array]:
    """Weights of L_a, L_m, L_u in eq. 9 at electrical angle x."""
    c = np.cos(x)
    return 0.5 * (c * c - c), np.sin(x) ** 2, 0.5 * (c * c + c)


def phase_inductance(p: SrmParameters, current: ArrayLike, x: ArrayLike) -> Array:
    """Eq. 9: phase self-inductance.

    Parameters
    ----------
    p : SrmParameters
        The motor.
    current : array_like
        Phase current (A).
    x : array_like
        Electrical angle (rad).

    Returns
    -------
    ndarray
        L (H).
    """
    i, xx = np.broadcast_arrays(np.asarray(current, float), np.asarray(x, float))
    la, _, _ = _poly_integrals(p.a_n, i)
    lm, _, _ = _poly_integrals(p.b_n, i)
    wa, wm, wu = _angle_weights(xx)
    return np.asarray(wa * la + wm * lm + wu * p.L_u)


def flux_linkage(p: SrmParameters, current: ArrayLike, x: ArrayLike) -> Array:
    """Eq. 10: flux linkage, the integral of L over current from 0.

    Parameters
    ----------
    p, current, x
        As for ``phase_inductance``: motor, current (A), electrical angle (rad).

    Returns
    -------
    psi : ndarray
        Wb, broadcast over current and x.
    """
    i, xx = np.broadcast_arrays(np.asarray(current, float), np.asarray(x, float))
    _, la, _ = _poly_integrals(p.a_n, i)
    _, lm, _ = _poly_integrals(p.b_n, i)
    wa, wm, wu = _angle_weights(xx)
    return np.asarray(wa * la + wm * lm + wu * p.L_u * i)


def coenergy(p: SrmParameters, current: ArrayLike, x: ArrayLike) -> Array:
    """Eq. 11: co-energy, the integral of flux over current from 0.

    Parameters
    ----------
    p, current, x
        The arguments of ``flux_linkage``, whose integral over current this is.

    Returns
    -------
    w_prime : ndarray
        J.
    """
    i, xx = np.broadcast_arrays(np.asarray(current, float), np.asarray(x, float))
    _, _, wa_i = _poly_integrals(p.a_n, i)
    _, _, wm_i = _poly_integrals(p.b_n, i)
    wa, wm, wu = _angle_weights(xx)
    return np.asarray(wa * wa_i + wm * wm_i + wu * p.L_u * i * i / 2)


def phase_torque(p: SrmParameters, current: ArrayLike, x: ArrayLike) -> Array:
    """Eqs. 14-16: phase torque, dW'/dtheta at constant current (theta = x / N_r mechanical).

    Parameters
    ----------
    p, current, x
        See ``phase_inductance``; the derivative is taken in x and scaled by N_r.

    Returns
    -------
    torque : ndarray
        N m, positive in the direction of rotation.
    """
    i, xx = np.broadcast_arrays(np.asarray(current, float), np.asarray(x, float))
    _, _, a_int = _poly_integrals(p.a_n, i)
    _, _, b_int = _poly_integrals(p.b_n, i)
    u_int = p.L_u * i * i / 2
    # d/dx of the eq. 9 weights, times dx/dtheta = N_r.
    s1, s2 = np.sin(xx), np.sin(2 * xx)
    return np.asarray(p.N_r * (0.5 * (s1 - s2) * a_int + s2 * b_int - 0.5 * (s2 + s1) * u_int))


def phase_electrical_angles(p: SrmParameters, theta: ArrayLike) -> Array:
    """Electrical angle of each phase at a rotor angle.

    Parameters
    ----------
    p : SrmParameters
        The motor.
    theta : array_like
        Rotor (mechanical) angle (rad).

    Returns
    -------
    (q, *theta.shape) ndarray
        Angles (rad), wrapped to [0, 2 pi).
    """
    th = np.asarray(theta, float)
    shifts = np.arange(p.q) * 2 * np.pi / p.q
    shape = (p.q,) + (1,) * th.ndim
    return np.asarray(np.mod(p.N_r * th[None, ...] - shifts.reshape(shape), 2 * np.pi))


def phase_currents(p: SrmParameters, theta: ArrayLike) -> Array:
    """Ideal chopping currents of each phase at a rotor angle.

    Parameters
    ----------
    p, theta
        As for ``phase_electrical_angles``; a phase carries i_ref between theta_on and theta_off.

    Returns
    -------
    currents : (q, *theta.shape) ndarray
        A.
    """
    x = phase_electrical_angles(p, theta)
    return np.where((x >= p.theta_on) & (x < p.theta_off), p.i_ref, 0.0)


def phase_torques(p: SrmParameters, theta: ArrayLike) -> Array:
    """Torque of each phase at a rotor angle with the chopping currents.

    Parameters
    ----------
    p, theta
        The motor and its rotor angle (rad), as ``phase_currents`` takes them.

    Returns
    -------
    torques : (q, *theta.shape) ndarray
        N m, each phase's ``phase_torque`` at its own current and angle.
    """
    return phase_torque(p, phase_currents(p, theta), phase_electrical_angles(p, theta))


def vertical_radial_force(p: SrmParameters, theta: ArrayLike, epsilon: ArrayLike) -> Array:
    """Eqs. 17-18: the vertical unbalanced radial force F_d, sign convention of eq. 20.

    Parameters
    ----------
    p : SrmParameters
        The motor.
    theta : array_like
        Rotor angle (rad).
    epsilon : array_like
        Rotor-stator vertical offset (m); |epsilon cos beta_k| must stay below l_g, or the
        air gap has closed (ConfigError names the offset).

    Returns
    -------
    ndarray
        F_d (N).
    """
    eps = np.asarray(epsilon, float)
    torques = phase_torques(p, theta)
    cosb = p.phase_axis_cosines.reshape((p.q,) + (1,) * torques[0].ndim)
    gap_change = eps[None, ...] * cosb
    if np.any(np.abs(gap_change) >= p.l_g):
        raise ConfigError(f"gap offset epsilon = {np.max(np.abs(eps)):.3e} m closes the "
                          f"air gap l_g = {p.l_g:.3e} m: |epsilon| must be < l_g")
    per_phase = torques * p.delta * (1 / (p.l_g + gap_change) - 1 / (p.l_g - gap_change))
    return np.asarray(np.sum(per_phase * cosb, axis=0))


def negative_stiffness(p: SrmParameters, theta: ArrayLike) -> Array:
    """Linearised -dF_rotor/d(epsilon) at epsilon = 0: 2 delta sum T_k cos^2 b_k / l_g^2.

    Parameters
    ----------
    p, theta
        The motor and rotor angle (rad), as for ``vertical_radial_force`` at epsilon = 0.

    Returns
    -------
    stiffness : ndarray
        N/m, one per rotor angle.
    """
    torques = phase_torques(p, theta)
    cos2 = (p.phase_axis_cosines**2).reshape((p.q,) + (1,) * torques[0].ndim)
    return np.asarray(2 * p.delta * np.sum(torques * cos2, axis=0) / p.l_g**2)


@dataclass(frozen=True)
class StiffnessSummary:
    """Negative stiffness of the radial force over one electrical period (N/m)."""

    mean: float
    peak: float
    bearing: float  # k_b (N/m), for the margin

    @property
    def peak_ratio(self) -> float:
        return self.peak / self.bearing


@lru_cache(maxsize=64)
def _stiffness_stats(p: SrmParameters, samples: int) -> tuple[float, float]:
    theta = np.arange(samples) * (2 * np.pi / p.N_r) / samples
    k = negative_stiffness(p, theta)
    return float(np.mean(k)), float(np.max(k))


def stiffness_summary(p: SrmParameters, bearing_stiffness: float, samples: int = 4096
                      ) -> StiffnessSummary:
    """Mean and peak of the negative stiffness over one rotor-pole period.

    Parameters
    ----------
    p : SrmParameters
        The motor.
    bearing_stiffness : float
        k_b (N/m), for the margin.
    samples : int, default 4096
        Angles over the period.

    Returns
    -------
    StiffnessSummary
        Mean and peak (N/m) and the margin they leave on k_b.
    """
    mean, peak = _stiffness_stats(p, samples)
    return StiffnessSummary(mean, peak, float(bearing_stiffness))


def check_bearing_margin(p: SrmParameters, bearing_stiffness: float) -> StiffnessSummary:
    """Refuse motor data whose peak negative stiffness leaves too little margin on k_b.

    Parameters
    ----------
    p : SrmParameters
        The motor.
    bearing_stiffness : float
        k_b (N/m).

    Returns
    -------
    StiffnessSummary
        When the margin holds; ConfigError otherwise, with both figures.
    """
    summary = stiffness_summary(p, bearing_stiffness)
    if summary.peak_ratio > p.stiffness_margin:
        raise ConfigError(
            f"radial-force negative stiffness peaks at {summary.peak:.3e} N/m, "
            f"{100 * summary.peak_ratio:.1f} % of the bearing stiffness {bearing_stiffness:.3e} N/m; "
            f"allowed: at most {100 * p.stiffness_margin:.0f} % (stiffness_margin). "
            f"Lower i_ref or delta, or raise l_g or the bearing stiffness")
    return summary


def radial_force_tables(p: SrmParameters, samples: int = 2048) -> tuple[Array, Array]:
    """Tables for the integrator's exact (nonlinear) eq. 17-18 force on the rotor.

    Phases are grouped by c^2 = cos^2(beta_k), so that the force on the rotor is
    ``sum_g weights[g] * eps / (l_g^2 - eps^2 c2[g])``.

    Parameters
    ----------
    p : SrmParameters
        The motor.
    samples : int, default 2048
        Samples over one rotor-pole period (sample j at electrical angle 2 pi j / samples of
        phase 1).

    Returns
    -------
    weights : (groups, samples) ndarray
        ``2 delta sum_k T_k c_k^2`` of each group (N m).
    c2 : (groups,) ndarray
        The groups' cos^2.
    """
    torques = torque_table(p, samples)
    c2 = np.round(p.phase_axis_cosines**2, 12)
    groups = sorted({float(c) for c in c2 if c > 1e-12}, reverse=True)
    weights = np.array([2 * p.delta * c * torques[c2 == c].sum(axis=0) for c in groups])
    return np.ascontiguousarray(weights.reshape(len(groups), samples)), np.array(groups)


def torque_table(p: SrmParameters, samples: int = 2048) -> Array:
    """Phase torques over one rotor-pole period, for the integrator.

    Parameters
    ----------
    p : SrmParameters
        The motor.
    samples : int, default 2048
        Sample j is at electrical angle 2 pi j / samples of phase 1 (theta = x / N_r).

    Returns
    -------
    (q, samples) ndarray
        Torques (N m).
    """
    theta = np.arange(samples) * (2 * np.pi / p.N_r) / samples
    return np.ascontiguousarray(phase_torques(p, theta))
