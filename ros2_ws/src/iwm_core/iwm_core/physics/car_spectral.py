"""Exact stationary RMS of the linear full car on two coherent ISO 8608 tracks (frequency domain).

The oracle of the car's time-domain runs, and a fast exact path of its own. For the linear
car (radial force off, or its mean negative stiffness across each gap) every output's PSD is
``H S H^*`` with H (outputs x 4 wheels) from the state space and S the wheels' cross-spectral
matrix: the left and right tracks' temporal PSD G_d(f/v)/v each, coherency coh(f/v) between
them (``tracks.coherence``), and the rear wheels the front's delayed by wheelbase / speed,
``z_rear = z_front e^{-j w L/v}``. Outputs may be weighted (ISO 2631-1, ``comfort``) before the
integral, which gives the seat's weighted RMS and a_v without a time signal.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from iwm_core.errors import ConfigError
from iwm_core.physics.car import CORNERS, Mechanism
from iwm_core.physics.comfort import SEAT_AXES, weighting_response
from iwm_core.physics.roads import ISO_BAND, displacement_psd
from iwm_core.physics.tracks import coherence

__all__ = ["car_state_space", "stationary_car_rms", "stationary_comfort"]

Array = NDArray[np.float64]


def car_state_space(mech: Mechanism, out_acc: Array, out_pos: Array, out_road: Array,
                    gap_stiffness: float = 0.0) -> tuple[Array, Array, Array, Array]:
    """The passive linear car's state space: state [x, v], inputs the wheels' road heights.

    Parameters
    ----------
    mech : Mechanism
        The car (or any mechanism).
    out_acc, out_pos, out_road : ndarray
        Output rows: outputs = out_acc a + out_pos x + out_road z.
    gap_stiffness : float, default 0.0
        A spring across every air gap (N/m; negative for the SRM's pull).

    Returns
    -------
    A, B, C, D : ndarray
        The matrices (SI).
    """
    n = mech.n_dof
    inv = 1.0 / mech.inertia
    k = inv[:, None] * mech.stiffness_matrix(gap_stiffness)
    c = inv[:, None] * mech.damping_matrix()
    r = inv[:, None] * mech.road_matrix()
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -k
    a[n:, n:] = -c
    b = np.vstack([np.zeros((n, mech.n_roads)), r])
    cmat = np.hstack([out_pos - out_acc @ k, -out_acc @ c])
    d = out_acc @ r + out_road
    return a, b, cmat, d


def _output_psd(a: Array, b: Array, c: Array, d: Array, f: Array, speed: float, road_class: str, track: float,
                wheelbase: float, weights: Array | None) -> Array:
    """(outputs, f) PSD of each output (unit^2/Hz) on the two coherent tracks."""
    if len(CORNERS) != b.shape[1]:
        raise ConfigError(f"the car's road inputs are {len(CORNERS)} wheels, the model has {b.shape[1]}")
    lam, vec = np.linalg.eig(a)
    left = c.astype(complex) @ vec  # (o, 2n)
    right = np.linalg.solve(vec, b.astype(complex))  # (2n, 4)
    jw = 2j * np.pi * f
    resolvent = 1.0 / (jw[:, None] - lam[None, :])  # (f, 2n)
    h = np.einsum("om,fm,mr->for", left, resolvent, right) + d[None]  # (f, o, 4)
    if weights is not None:
        h = h * weights.T[:, :, None]
    delay = np.exp(-jw * wheelbase / speed)  # rear = front delayed
    h_left = h[:, :, 0] + h[:, :, 2] * delay[:, None]  # response to the left track
    h_right = h[:, :, 1] + h[:, :, 3] * delay[:, None]
    n_spatial = f / speed
    g = displacement_psd(road_class, n_spatial) / speed  # m^2/Hz, each track
    rho = coherence(road_class, n_spatial, track)
    psd = g[:, None] * (np.abs(h_left) ** 2 + np.abs(h_right) ** 2
                        + 2 * rho[:, None] * np.real(h_left * np.conj(h_right)))
    return np.asarray(psd.T)


def stationary_car_rms(a: Array, b: Array, c: Array, d: Array, speed: float, road_class: str, track: float,
                       wheelbase: float, *, points: int = 4000, weights: Mapping[int, str] | None = None) -> Array:
    """Stationary RMS of every output over the ISO band (``module`` docstring).

    Parameters
    ----------
    a, b, c, d : ndarray
        ``car_state_space``.
    speed : float
        m/s.
    road_class : str
        A to E (a class with a coherence model).
    track, wheelbase : float
        m.
    points : int, default 4000
        Log-spaced frequencies of the integral.
    weights : mapping of output index to weighting name, optional
        Outputs to weight (``comfort.weighting_response``) before the integral.

    Returns
    -------
    (outputs,) ndarray
        RMS (SI); inf if the linear car is unstable.
    """
    if not np.isfinite(speed) or speed <= 0:
        raise ConfigError(f"speed = {speed!r} m/s: must be > 0")
    f = np.geomspace(ISO_BAND[0] * speed, ISO_BAND[1] * speed, points)
    w = None
    if weights:
        w = np.ones((c.shape[0], f.size), complex)
        for o, name in weights.items():
            w[o] = weighting_response(name, f)
    if np.max(np.linalg.eigvals(a).real) >= 0:
        return np.full(c.shape[0], np.inf)
    psd = _output_psd(a, b, c, d, f, speed, road_class, track, wheelbase, w)
    return np.asarray(np.sqrt(np.trapezoid(psd, f, axis=1)))


def stationary_comfort(a: Array, b: Array, c: Array, d: Array, seat_rows: Mapping[str, int], speed: float,
                       road_class: str, track: float, wheelbase: float, *, points: int = 4000) -> dict[str, float]:
    """The seat's weighted RMS per axis and a_v (ISO 2631-1 Annex C, ``comfort.SEAT_AXES``).

    Parameters
    ----------
    a, b, c, d : ndarray
        ``car_state_space``.
    seat_rows : mapping of str to int
        The output index of each axis (``vertical``, ``roll``, ``pitch``).
    speed, road_class, track, wheelbase, points
        As ``stationary_car_rms``.

    Returns
    -------
    dict of str to float
        Each axis's weighted RMS (m/s^2, rad/s^2) and ``a_v`` (m/s^2).
    """
    weights = {seat_rows[axis]: name for axis, name, _ in SEAT_AXES}
    rms = stationary_car_rms(a, b, c, d, speed, road_class, track, wheelbase, points=points, weights=weights)
    out = {axis: float(rms[seat_rows[axis]]) for axis, _, _ in SEAT_AXES}
    out["a_v"] = float(np.sqrt(sum((k * out[axis]) ** 2 for axis, _, k in SEAT_AXES)))
    return out
