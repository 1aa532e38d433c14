"""Exact stationary RMS of the linear models under an ISO 8608 road, batched.

For the linear model (radial force off, or linearised at its mean negative stiffness)
the output variance is ``int |H(2 pi f)|^2 G_z(f) df`` over the road band, with the
temporal road PSD ``G_z(f) = G_d(f / v) / v``. H comes from a modal decomposition of
each candidate's state matrix, so a whole population costs one batched ``eig``.
This is the fast exact path of the optimiser, checked against the time domain.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from iwm_core.errors import ConfigError
from iwm_core.physics.models import LumpedModel, bearing_stiffness, build_model
from iwm_core.physics.parameters import SuspensionParameters
from iwm_core.physics.roads import ISO_BAND, REFERENCE_FREQUENCY, WAVINESS, class_psd_level
from iwm_core.physics.srm import SrmParameters, stiffness_summary

__all__ = ["frequency_grid", "linearised_radial_stiffness", "state_space", "stationary_rms"]

Array = NDArray[np.float64]


def state_space(model: LumpedModel, coefficients: Array | None = None,
                extra_rotor_stator: float = 0.0) -> tuple[Array, Array, Array, Array]:
    """The linear model's state space: state [x, v], input road height, outputs SMA, TD, SD, MGD.

    Parameters
    ----------
    model : LumpedModel
        The model.
    coefficients : (dampers,) ndarray, optional
        Damper coefficients (N s/m); default the model's.
    extra_rotor_stator : float, default 0.0
        A spring between rotor and stator (N/m; negative for the SRM's pull).

    Returns
    -------
    A, B, C, D : ndarray
        The matrices, SI.
    """
    n = model.n_dof
    minv = 1.0 / model.mass_vector
    inc = model.damper_incidence
    c = model.damper_coefficients if coefficients is None else np.asarray(coefficients, float)
    damping = (inc.T * c) @ inc
    stiffness = model.stiffness_matrix(extra_rotor_stator)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -minv[:, None] * stiffness
    a[n:, n:] = -minv[:, None] * damping
    b = np.zeros(2 * n)
    b[n:] = minv * model.road_force_vector()
    body, axle, tyre, rotor, stator = model.output_indices()
    cmat = np.zeros((4, 2 * n))
    d = np.zeros(4)
    cmat[0] = a[n + body]
    d[0] = b[n + body]
    cmat[1, tyre] = 1.0
    d[1] = -1.0
    cmat[2, body], cmat[2, axle] = 1.0, -1.0
    cmat[3, rotor], cmat[3, stator] = 1.0, -1.0
    return a, b, cmat, d


def frequency_grid(speed: float, points: int = 1500,
                   band: tuple[float, float] = ISO_BAND) -> Array:
    """Log-spaced temporal frequencies covering a spatial band at a speed.

    Parameters
    ----------
    speed : float
        m/s.
    points : int, default 1500
        Number of frequencies.
    band : (float, float), optional
        Spatial band (cycle/m).

    Returns
    -------
    ndarray
        Frequencies (Hz).
    """
    return np.geomspace(band[0] * speed, band[1] * speed, points)


def linearised_radial_stiffness(params: SuspensionParameters, srm: SrmParameters | None) -> float:
    """Mean negative stiffness of the radial force.

    Parameters
    ----------
    params : SuspensionParameters
        The design (its bearing stiffness bounds the motor's pull).
    srm : SrmParameters or None
        The motor; None: radial force off.

    Returns
    -------
    float
        N/m (0 when off).
    """
    if srm is None:
        return 0.0
    return stiffness_summary(srm, bearing_stiffness(params)).mean


def stationary_rms(candidates: Sequence[SuspensionParameters], srm: SrmParameters | None,
                   speed: float, road_class: str, *, points: int = 1500,
                   coefficients: Array | None = None) -> Array:
    """Stationary RMS of SMA, TD, SD, MGD for each candidate on one road class (frequency domain).

    The radial force, when on, enters as its mean linearised negative stiffness.

    Parameters
    ----------
    candidates : sequence of SuspensionParameters
        One model's parameter sets.
    srm : SrmParameters or None
        The motor; None: radial force off.
    speed : float
        m/s.
    road_class : str
        A to H.
    points : int, default 1500
        Frequencies of the integration grid.
    coefficients : (B, dampers) ndarray, optional
        Damper coefficients (N s/m) overriding the candidates'.

    Returns
    -------
    (B, 4) ndarray
        RMS (m/s^2, m, m, m); inf for an unstable candidate (an eigenvalue with Re >= 0).
    """
    if not np.isfinite(speed) or speed <= 0:
        raise ConfigError(f"speed = {speed!r} m/s: must be > 0")
    level = class_psd_level(road_class)
    models = [build_model(p) for p in candidates]
    systems = [state_space(m, None if coefficients is None else coefficients[i],
                           -linearised_radial_stiffness(p, srm))
               for i, (m, p) in enumerate(zip(models, candidates))]
    a = np.stack([s[0] for s in systems])
    b = np.stack([s[1] for s in systems])
    c = np.stack([s[2] for s in systems])
    d = np.stack([s[3] for s in systems])
    lam, vec = np.linalg.eig(a)
    q = np.linalg.solve(vec, b[..., None].astype(complex))[..., 0]  # modal input (B, 2n)
    residues = (c.astype(complex) @ vec) * q[:, None, :]  # (B, 4, 2n)
    f = frequency_grid(speed, points)
    jw = 2j * np.pi * f
    h = residues @ (1.0 / (jw[None, None, :] - lam[:, :, None])) + d[:, :, None]
    spatial = f / speed
    road_psd = level * (spatial / REFERENCE_FREQUENCY) ** (-WAVINESS) / speed  # m^2/Hz
    variance = np.trapezoid(np.abs(h) ** 2 * road_psd, f, axis=-1)
    rms = np.sqrt(variance)
    unstable = np.max(lam.real, axis=1) >= 0
    rms[unstable] = np.inf
    return np.asarray(rms)
