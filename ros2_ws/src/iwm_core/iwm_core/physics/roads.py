"""ISO 8608 random road profiles, seeded, in the standard's spatial band.

Displacement PSD ``G_d(n) = G_d(n0) (n / n0)^-w``, n0 = 0.1 cycle/m, w = 2, with the
geometric-mean ``G_d(n0)`` of each class A-H. A profile is synthesised by harmonic
superposition on the FFT grid: every spatial frequency ``k / L`` inside the band
[0.011, 2.83] cycle/m gets amplitude ``sqrt(2 G_d(n_k) dn)`` and a uniform random phase,
so the profile's variance equals the band integral of G_d to within the grid's resolution.
The synthesis length is at least 10 / n_min, so the lowest band frequency is resolved
however short the requested road.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from iwm_core.errors import ConfigError
from iwm_core.lazy import lazy_module

if TYPE_CHECKING:
    from scipy import fft
else:  # scipy.fft's import takes 0.3-0.5 s (its array-API layer), needed only where a road is made
    fft = lazy_module("scipy.fft")

__all__ = [
    "ISO_BAND",
    "PAPER_DRIVE",
    "REFERENCE_FREQUENCY",
    "ROAD_CLASSES",
    "WAVINESS",
    "DriveSegment",
    "RoadProfile",
    "class_psd_level",
    "displacement_psd",
    "drive_profile",
    "iso8608_profile",
]

Array = NDArray[np.float64]

# Geometric-mean G_d(n0) per class (m^3), ISO 8608 Table 1.
ROAD_CLASSES: dict[str, float] = {
    c: 16e-6 * 4.0**i for i, c in enumerate("ABCDEFGH")
}
ISO_BAND = (0.011, 2.83)  # spatial frequency band (cycle/m)
REFERENCE_FREQUENCY = 0.1  # n0 (cycle/m)
WAVINESS = 2.0  # w
DEFAULT_SPACING = 0.005  # m between profile samples


def class_psd_level(road_class: str) -> float:
    """The ISO 8608 displacement PSD level G_d(n0) of a road class.

    Parameters
    ----------
    road_class : str
        A to H.

    Returns
    -------
    float
        G_d(n0) (m^3) at n0 = 0.1 cycle/m; ConfigError for anything but A-H.
    """
    try:
        return ROAD_CLASSES[road_class.upper()]
    except (KeyError, AttributeError):
        raise ConfigError(f"road class {road_class!r}: must be one of A, B, C, D, E, F, G, H") from None


def displacement_psd(road_class: str, n: ArrayLike) -> Array:
    """The ISO 8608 displacement PSD of a road class.

    Parameters
    ----------
    road_class : str
        A to H.
    n : array_like
        Spatial frequencies (cycle/m).

    Returns
    -------
    ndarray
        G_d(n) = G_d(n0) (n / n0)^-2 (m^3).
    """
    nn = np.asarray(n, float)
    return np.asarray(class_psd_level(road_class) * (nn / REFERENCE_FREQUENCY) ** (-WAVINESS))


@dataclass(frozen=True)
class RoadProfile:
    """Road height (m) sampled every ``spacing`` metres from distance 0."""

    heights: Array
    spacing: float

    @property
    def length(self) -> float:
        return (self.heights.size - 1) * self.spacing

    def height_at(self, distance: ArrayLike) -> Array:
        """Heights at distances along the profile, linear between samples.

        Parameters
        ----------
        distance : array_like
            Distances (m) from the profile's start; off the profile is refused.

        Returns
        -------
        ndarray
            Heights (m).
        """
        s = np.asarray(distance, float)
        if s.size and (np.min(s) < 0 or np.max(s) > self.length * (1 + 1e-12)):
            raise ConfigError(f"road distance {np.max(s):.3f} m: must lie in [0, {self.length:.3f}] m")
        grid = np.arange(self.heights.size) * self.spacing
        return np.asarray(np.interp(s, grid, self.heights))

    def sample(self, speed: float, dt: float, n_steps: int) -> Array:
        """Heights as a wheel driving at constant speed meets them.

        Parameters
        ----------
        speed : float
            m/s.
        dt : float
            Time step (s).
        n_steps : int
            Steps; heights at k dt for k = 0 ... n_steps.

        Returns
        -------
        (n_steps + 1,) ndarray
            Heights (m).
        """
        return self.height_at(np.arange(n_steps + 1) * dt * speed)


def _seed_sequence(seed: int, road_class: str) -> np.random.SeedSequence:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed = {seed!r}: must be an integer >= 0")
    return np.random.SeedSequence([int(seed), "ABCDEFGH".index(road_class)])


def iso8608_profile(road_class: str, length: float, *, seed: int,
                    spacing: float = DEFAULT_SPACING,
                    band: tuple[float, float] = ISO_BAND) -> RoadProfile:
    """A random ISO 8608 road profile of one class (sum of cosines with random phases).

    Parameters
    ----------
    road_class : str
        A to H.
    length : float
        Metres of road.
    seed : int
        Same seed and class, same profile.
    spacing : float, optional
        Sample spacing (m).
    band : (float, float), optional
        Spatial frequency band (cycle/m).

    Returns
    -------
    RoadProfile
        Heights (m) every ``spacing`` metres.
    """
    level = class_psd_level(road_class)
    cls = road_class.upper()
    if not np.isfinite(length) or length <= 0:
        raise ConfigError(f"road length = {length!r} m: must be > 0")
    if not np.isfinite(spacing) or not 0 < spacing <= 1 / (2 * band[1]):
        raise ConfigError(f"road spacing = {spacing!r} m: must be in (0, {1 / (2 * band[1]):.3f}] m "
                          "to resolve the band")
    n_min, n_max = band
    n_samples = int(np.ceil(length / spacing)) + 1
    n_fft = fft.next_fast_len(max(n_samples, int(np.ceil(10.0 / (n_min * spacing)))), real=True)
    dn = 1.0 / (n_fft * spacing)
    freqs = np.arange(n_fft // 2 + 1) * dn
    in_band = (freqs >= n_min) & (freqs <= n_max)
    rng = np.random.default_rng(_seed_sequence(seed, cls))
    phases = rng.uniform(0.0, 2 * np.pi, freqs.size)
    amplitude = np.zeros_like(freqs)
    amplitude[in_band] = np.sqrt(2 * level * (freqs[in_band] / REFERENCE_FREQUENCY) ** -WAVINESS * dn)
    # irfft of (N/2) A e^{i phi} gives sum_k A_k cos(2 pi n_k s + phi_k)
    spectrum = 0.5 * n_fft * amplitude * np.exp(1j * phases)
    heights = fft.irfft(spectrum, n=n_fft)[:n_samples]
    return RoadProfile(np.ascontiguousarray(heights), spacing)


@dataclass(frozen=True)
class DriveSegment:
    road_class: str
    duration: float  # s


PAPER_DRIVE = (DriveSegment("B", 10.0), DriveSegment("C", 10.0), DriveSegment("D", 10.0))


def drive_profile(segments: tuple[DriveSegment, ...], speed: float, *, seed: int,
                  spacing: float = DEFAULT_SPACING) -> RoadProfile:
    """Consecutive class segments at one speed, each joined to the last without a step.

    Segment i is the profile ``iso8608_profile(class_i, ...)`` with the same seed, shifted
    by a constant so the height is continuous at the joint; a shift changes no output
    that the suspension transmits at steady state.

    Parameters
    ----------
    segments : tuple of DriveSegment
        Road class and duration (s) of each segment.
    speed : float
        m/s.
    seed : int
        The roads' seed.
    spacing : float, optional
        Sample spacing (m).

    Returns
    -------
    RoadProfile
        The whole drive.
    """
    if not np.isfinite(speed) or speed <= 0:
        raise ConfigError(f"speed = {speed!r} m/s: must be > 0")
    pieces: list[Array] = []
    offset = 0.0
    for segment in segments:
        if not np.isfinite(segment.duration) or segment.duration <= 0:
            raise ConfigError(f"segment duration = {segment.duration!r} s: must be > 0")
        heights = iso8608_profile(segment.road_class, segment.duration * speed, seed=seed,
                                  spacing=spacing).heights
        heights = heights + (offset - heights[0])
        pieces.append(heights if not pieces else heights[1:])
        offset = heights[-1]
    return RoadProfile(np.concatenate(pieces), spacing)
