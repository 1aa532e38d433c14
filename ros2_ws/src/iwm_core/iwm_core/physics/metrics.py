"""Performance metrics shared by offline runs, the recorder and the scorer."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["PerformanceRms", "RunningRms", "improvement_percent", "welch_psd"]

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


def improvement_percent(controlled: PerformanceRms, baseline: PerformanceRms) -> dict[str, float]:
    """Reduction of each RMS against a baseline, in % (positive = better)."""
    c, b = controlled.as_dict(), baseline.as_dict()
    return {k: 100.0 * (b[k] - c[k]) / b[k] for k in b}


class RunningRms:
    """Streaming RMS of the four outputs, for the recorder and for scoring bags."""

    def __init__(self) -> None:
        self.count = 0
        self._sum_squares = np.zeros(4)

    def add(self, sma: float, td: float, sd: float, mgd: float) -> None:
        self.count += 1
        self._sum_squares += np.array([sma, td, sd, mgd]) ** 2

    def value(self) -> PerformanceRms:
        if self.count == 0:
            return PerformanceRms(math.nan, math.nan, math.nan, math.nan)
        return PerformanceRms.from_array(np.sqrt(self._sum_squares / self.count))


def welch_psd(x: ArrayLike, sample_rate: float, segment_seconds: float = 4.0
              ) -> tuple[Array, Array]:
    """One-sided Welch PSD: frequencies (Hz) and density (unit^2/Hz), Hann, 50 % overlap."""
    from scipy import signal  # here, not at import: scipy.signal costs 2-3 s to load, the nodes never use it

    data = np.asarray(x, float)
    nperseg = min(data.size, max(16, int(round(segment_seconds * sample_rate))))
    f, p = signal.welch(data, fs=sample_rate, nperseg=nperseg, detrend="constant")
    return np.asarray(f), np.asarray(p)
