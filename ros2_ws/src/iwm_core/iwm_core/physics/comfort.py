"""Ride comfort as ISO 2631-1:1997 reports it: frequency weightings, weighted RMS, VDV, class.

The weightings are the standard's analogue filters (its Annex A): a band limit (a 2nd-order
Butterworth high pass at f1 and low pass at f2), an acceleration-velocity transition
``(1 + p/w3) / (1 + p/(Q4 w4) + (p/w4)^2)`` and, for Wk, an upward step
``(1 + p/(Q5 w5) + (p/w5)^2) / (1 + p/(Q6 w6) + (p/w6)^2) (w5/w6)^2``, p = j 2 pi f. No
well-kept Python package implements them (``phonometry`` holds the acoustic A/C/Z weightings
of IEC 61672, not these); they are few lines, tested against the standard's Table 3 values.

What is computed for a seated driver (Annex C, comfort): the seat's vertical acceleration
weighted Wk (k = 1) and the body's roll and pitch accelerations weighted We with k = 0.63
and 0.40 m/rad; the total value a_v = sqrt(sum (k a_w)^2) of those three axes. The seat's
fore-aft and lateral, the seat back and the feet are not modelled (no seat, no horizontal
motion): a_v here is a lower bound of the standard's 12-axis sum. The weighting is applied
in the frequency domain (the signal's FFT times the filter's response, magnitude and phase),
so the weighted signal is the analogue filter's to the grid's resolution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from iwm_core.errors import ConfigError

__all__ = ["COMFORT_CLASSES", "SEAT_AXES", "WEIGHTINGS", "RideComfort", "comfort_class", "ride_comfort", "vdv",
           "weighted", "weighting_response"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class _Weighting:
    f1: float  # Hz, band-limit high pass
    f2: float  # Hz, band-limit low pass
    f3: float  # Hz, a-v transition zero (inf: none)
    f4: float  # Hz, a-v transition pole
    q4: float
    f5: float = np.inf  # Hz, upward step (inf: none)
    q5: float = 1.0
    f6: float = np.inf
    q6: float = 1.0


# ISO 2631-1:1997 Table A.1 (the standard's parameters)
WEIGHTINGS = {
    "Wk": _Weighting(0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),  # vertical, seat
    "Wd": _Weighting(0.4, 100.0, 2.0, 2.0, 0.63),  # horizontal, seat
    "We": _Weighting(0.4, 100.0, 1.0, 1.0, 0.63),  # rotational, seat
}
# Annex C: the axes this model gives a seated driver, their weighting and k factor (m/rad for rotations)
SEAT_AXES = (("vertical", "Wk", 1.0), ("roll", "We", 0.63), ("pitch", "We", 0.40))
# Annex C.2.3: the likely reactions, by a_v (m/s^2); the bands overlap as the standard prints them
COMFORT_CLASSES = ((0.0, 0.315, "not uncomfortable"), (0.315, 0.63, "a little uncomfortable"),
                   (0.5, 1.0, "fairly uncomfortable"), (0.8, 1.6, "uncomfortable"),
                   (1.25, 2.5, "very uncomfortable"), (2.0, np.inf, "extremely uncomfortable"))


def weighting_response(name: str, f: ArrayLike) -> NDArray[np.complex128]:
    """A weighting's complex response at frequencies ``f`` (Hz).

    Parameters
    ----------
    name : str
        ``Wk``, ``Wd`` or ``We``.
    f : array_like
        Frequencies (Hz), >= 0.

    Returns
    -------
    ndarray of complex
        H(j 2 pi f); 0 at f = 0.
    """
    w = WEIGHTINGS.get(name)
    if w is None:
        raise ConfigError(f"weighting {name!r}: must be one of {', '.join(WEIGHTINGS)}")
    freq = np.asarray(f, float)
    p = 2j * np.pi * freq
    w1, w2, w3, w4, w5, w6 = (2 * np.pi * x for x in (w.f1, w.f2, w.f3, w.f4, w.f5, w.f6))
    sqrt2 = np.sqrt(2.0)
    high = p ** 2 / (p ** 2 + sqrt2 * w1 * p + w1 ** 2)
    low = 1.0 / (1.0 + sqrt2 * p / w2 + (p / w2) ** 2)
    transition = (1.0 + p / w3) / (1.0 + p / (w.q4 * w4) + (p / w4) ** 2)
    step = np.ones_like(p) if not np.isfinite(w5) else \
        (1.0 + p / (w.q5 * w5) + (p / w5) ** 2) / (1.0 + p / (w.q6 * w6) + (p / w6) ** 2) * (w5 / w6) ** 2
    return np.asarray(high * low * transition * step, dtype=np.complex128)


def weighted(signal: ArrayLike, dt: float, name: str) -> Array:
    """A signal weighted by ``name`` (the FFT of it times the response, transformed back).

    Parameters
    ----------
    signal : array_like
        Samples every ``dt`` seconds (m/s^2 or rad/s^2).
    dt : float
        s.
    name : str
        The weighting.

    Returns
    -------
    ndarray
        The weighted signal, same length.
    """
    x = np.asarray(signal, float)
    if not np.isfinite(dt) or dt <= 0:
        raise ConfigError(f"dt = {dt!r} s: must be > 0")
    if x.ndim != 1 or x.size < 2:
        raise ConfigError(f"a weighted signal needs at least 2 samples, got shape {x.shape}")
    spectrum = np.fft.rfft(x)
    f = np.fft.rfftfreq(x.size, dt)
    return np.asarray(np.fft.irfft(spectrum * weighting_response(name, f), n=x.size))


def vdv(weighted_signal: ArrayLike, dt: float) -> float:
    """The vibration dose value (ISO 2631-1 eq. 5).

    Parameters
    ----------
    weighted_signal : array_like
        A weighted acceleration (m/s^2 or rad/s^2).
    dt : float
        Its sample interval (s).

    Returns
    -------
    float
        (integral of a_w^4 dt)^(1/4), m/s^1.75 (rad/s^1.75).
    """
    a = np.asarray(weighted_signal, float)
    return float((np.sum(a ** 4) * dt) ** 0.25)


def comfort_class(a_v: float) -> str:
    """The likely reaction to a vibration total value (Annex C.2.3).

    Parameters
    ----------
    a_v : float
        The total value (m/s^2), >= 0.

    Returns
    -------
    str
        The class; where the standard's bands overlap, both ("a little uncomfortable to
        fairly uncomfortable").
    """
    if not np.isfinite(a_v) or a_v < 0:
        raise ConfigError(f"a_v = {a_v!r} m/s^2: must be a finite value >= 0")
    names = [name for lo, hi, name in COMFORT_CLASSES if lo <= a_v < hi]
    return " to ".join(names)


@dataclass(frozen=True)
class RideComfort:
    """The seat's weighted RMS per axis (m/s^2, rad/s^2), the total value a_v (m/s^2), the VDV
    per axis (m/s^1.75, rad/s^1.75) and the comfort class of a_v."""

    weighted_rms: dict[str, float]
    a_v: float
    vdv: dict[str, float]
    comfort: str

    def as_dict(self) -> dict[str, object]:
        return {"weighted_rms": self.weighted_rms, "a_v": self.a_v, "vdv": self.vdv, "comfort": self.comfort,
                "axes": {axis: {"weighting": w, "k": k} for axis, w, k in SEAT_AXES}}


def ride_comfort(vertical: ArrayLike, roll: ArrayLike, pitch: ArrayLike, dt: float) -> RideComfort:
    """ISO 2631-1 comfort of a seated driver from the seat's accelerations.

    Parameters
    ----------
    vertical : array_like
        The seat's vertical acceleration (m/s^2).
    roll, pitch : array_like
        The body's roll and pitch accelerations (rad/s^2).
    dt : float
        Their sample interval (s).

    Returns
    -------
    RideComfort
        Weighted RMS, a_v, VDV and comfort class (``SEAT_AXES``).
    """
    signals = {"vertical": vertical, "roll": roll, "pitch": pitch}
    rms, dose, total = {}, {}, 0.0
    for axis, name, k in SEAT_AXES:
        w = weighted(signals[axis], dt, name)
        rms[axis] = float(np.sqrt(np.mean(w * w)))
        dose[axis] = vdv(w, dt)
        total += (k * rms[axis]) ** 2
    a_v = float(np.sqrt(total))
    return RideComfort(rms, a_v, dose, comfort_class(a_v))
