"""Performance metrics shared by offline runs, the recorder and the scorer."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["PerformanceRms", "RunningRms", "improvement_percent", "slot_report", "welch_psd"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PerformanceRms:
    """RMS of the four performance outputs: SMA (m/s^2), TD, SD, MGD (m)."""

    SMA: float
    TD: float
    SD: float
    MGD: float

    @staticmethod
    def from_array(values: ArrayLike) -> PerformanceRms:
        v = np.asarray(values, float)
        return PerformanceRms(float(v[0]), float(v[1]), float(v[2]), float(v[3]))

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def as_array(self) -> Array:
        return np.array([self.SMA, self.TD, self.SD, self.MGD])


def slot_report(names: tuple[str, ...], forces: Array, velocities: Array, passive_forces: Array
                ) -> list[dict[str, float | str]]:
    """What each damper slot did over a run, beside the passive dampers on the same road.

    Parameters
    ----------
    names : tuple of str
        The slots, in the arrays' column order.
    forces, velocities : (n_steps, slots) ndarray
        Each slot's force (N) and relative velocity (m/s) at each step (``RunResult``).
    passive_forces : (n_steps, slots) ndarray
        The passive dampers' forces (N) on the same road.

    Returns
    -------
    list of dict
        Per slot: ``slot``, ``force_rms_N``, ``passive_force_rms_N`` and
        ``power_injected_fraction``, the share of steps with F v < 0 (only an actuator can).
    """
    return [{"slot": name, "force_rms_N": float(np.sqrt(np.mean(forces[:, d] ** 2))),
             "passive_force_rms_N": float(np.sqrt(np.mean(passive_forces[:, d] ** 2))),
             "power_injected_fraction": float(np.mean(forces[:, d] * velocities[:, d] < 0))}
            for d, name in enumerate(names)]


def improvement_percent(controlled: PerformanceRms, baseline: PerformanceRms) -> dict[str, float]:
    """Reduction of each RMS against a baseline.

    Parameters
    ----------
    controlled, baseline : PerformanceRms
        RMS of the controlled and the baseline (passive) run.

    Returns
    -------
    dict of str to float
        ``100 (1 - controlled / baseline)`` per index, in % (positive = better).
    """
    c, b = controlled.as_dict(), baseline.as_dict()
    return {k: 100.0 * (b[k] - c[k]) / b[k] for k in b}


class RunningRms:
    """Streaming RMS of the four outputs, for the recorder and for scoring bags."""

    def __init__(self, outputs: int = 4) -> None:
        self.count = 0
        # Python floats, not an array: one step's add is four multiply-adds (numpy took 4 us a
        # step for the array, its square and the sum); the same IEEE doubles either way
        self._sums = [0.0] * outputs

    def add(self, sma: float, td: float, sd: float, mgd: float) -> None:
        """Add one sample of the four outputs.

        Parameters
        ----------
        sma : float
            Sprung-mass acceleration (m/s^2).
        td, sd, mgd : float
            Tyre deflection, suspension deflection, magnetic gap deformation (m).
        """
        self.count += 1
        sums = self._sums
        sums[0] += sma * sma
        sums[1] += td * td
        sums[2] += sd * sd
        sums[3] += mgd * mgd

    def add_values(self, values: tuple[float, ...]) -> None:
        """Add one sample of every output.

        Parameters
        ----------
        values : tuple of float
            One value per output, in order (a full car's ``car_output_names``), SI.
        """
        self.count += 1
        sums = self._sums
        for i, x in enumerate(values):
            sums[i] += x * x

    def values(self) -> Array:
        """The RMS of every output (NaN before the first sample)."""
        if self.count == 0:
            return np.full(len(self._sums), math.nan)
        return np.asarray(np.sqrt(np.array(self._sums) / self.count))

    def value(self) -> PerformanceRms:
        if self.count == 0:
            return PerformanceRms(math.nan, math.nan, math.nan, math.nan)
        return PerformanceRms.from_array(np.sqrt(np.array(self._sums) / self.count))


def welch_psd(x: ArrayLike, sample_rate: float, segment_seconds: float = 4.0
              ) -> tuple[Array, Array]:
    """One-sided Welch PSD (Hann window, 50 % overlap).

    Parameters
    ----------
    x : array_like
        The signal, evenly sampled.
    sample_rate : float
        Samples per second (Hz).
    segment_seconds : float, default 4.0
        Length of each Welch segment (s); the frequency resolution is its inverse.

    Returns
    -------
    frequencies : ndarray
        Hz.
    density : ndarray
        unit^2/Hz, where unit is the signal's.
    """
    from scipy import signal  # here, not at import: scipy.signal costs 2-3 s to load, the nodes never use it

    data = np.asarray(x, float)
    nperseg = min(data.size, max(16, int(round(segment_seconds * sample_rate))))
    f, p = signal.welch(data, fs=sample_rate, nperseg=nperseg, detrend="constant")
    return np.asarray(f), np.asarray(p)
