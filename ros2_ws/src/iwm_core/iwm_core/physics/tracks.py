"""The car's road: a left and a right ISO 8608 track, alike but not equal (beyond the paper).

Coherence between the tracks: Ammon's model (D. Ammon, Modellbildung und Systementwicklung
in der Fahrzeugdynamik, Teubner 1997), ``coh(Omega) = (1 + (Omega B^a / Omega_p)^w)^-p``,
Omega = 2 pi n the angular spatial frequency (rad/m), B the track (m), w the waviness (2),
with the class-dependent (Omega_p, p, a) that Project Chrono's random terrain uses for ISO
8608 classes A-E (``RandomSurfaceTerrain::GenerateSurfaceFromPreset``, ``ISO8608_*_CORR``):
a rougher class decorrelates at longer wavelengths. No class F-H is given there: refused.

``coh`` is taken as the coherency, the real ratio S_lr / sqrt(S_ll S_rr) (no phase between
the tracks on average); the magnitude-squared coherence that ``scipy.signal.coherence``
estimates is then coh^2 (the tests check that).

Synthesis: the left track is the quarter car's road of the same class and seed
(``roads.iso8608_profile``). The right track has, at every spatial frequency of the FFT
grid, the left's amplitude and the left's phase turned by +-arccos(coh), the sign drawn from
the seed: both tracks keep the ISO PSD bin by bin, and their cross-spectrum's expectation is
coh G_d. (Chrono blends the two tracks' phases linearly with coh instead, which sets no
coherence that can be stated.) The rear wheels run in the front wheels' tracks a wheelbase
later: the profiles start a wheelbase behind the front axle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from iwm_core.errors import ConfigError
from iwm_core.lazy import lazy_module
from iwm_core.physics.roads import (
    DEFAULT_SPACING,
    ISO_BAND,
    DriveSegment,
    RoadProfile,
    _fft_size,
    _seed_sequence,
    _spectrum,
    sample_profiles,
)

if TYPE_CHECKING:
    from scipy import fft
else:
    fft = lazy_module("scipy.fft")

__all__ = ["COHERENCE_MODELS", "CarTracks", "CoherenceModel", "coherence", "drive_tracks", "track_pair"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CoherenceModel:
    """Ammon's coherence parameters: Omega_p (rad/m), p, a (module docstring); w = 2."""

    omega_p: float
    p: float
    a: float = 1.0
    waviness: float = 2.0

    def __call__(self, n: ArrayLike, track: float) -> Array:
        """The coherency at spatial frequencies ``n`` (cycle/m) between tracks ``track`` m apart."""
        omega = 2 * np.pi * np.asarray(n, float)
        return np.asarray((1.0 + (omega * track ** self.a / self.omega_p) ** self.waviness) ** (-self.p))


# Project Chrono's presets (RandomSurfaceTerrain.cpp, ISO8608_A_CORR ... ISO8608_E_CORR)
COHERENCE_MODELS = {"A": CoherenceModel(8.5, 3.5), "B": CoherenceModel(5.3, 2.2), "C": CoherenceModel(3.0, 1.3),
                    "D": CoherenceModel(1.6, 0.8), "E": CoherenceModel(0.8, 0.5)}


def coherence(road_class: str, n: ArrayLike, track: float) -> Array:
    """The left-right coherency of a road class.

    Parameters
    ----------
    road_class : str
        A to E (``COHERENCE_MODELS``).
    n : array_like
        Spatial frequencies (cycle/m).
    track : float
        The tracks' distance apart (m).

    Returns
    -------
    ndarray
        coh(n), in [0, 1].
    """
    model = COHERENCE_MODELS.get(road_class.upper())
    if model is None:
        raise ConfigError(f"road class {road_class!r}: the car's two tracks need a coherence model, given for "
                          f"{', '.join(COHERENCE_MODELS)} (Chrono's presets); none for F-H")
    return model(n, track)


@dataclass(frozen=True)
class CarTracks:
    """The left and right tracks, from a wheelbase behind the front axle's start (m)."""

    left: RoadProfile
    right: RoadProfile
    wheelbase: float

    def wheel_inputs(self, speed: float, dt: float, n_steps: int) -> Array:
        """The heights under the four wheels driving at a constant speed.

        Parameters
        ----------
        speed : float
            m/s.
        dt : float
            Step (s).
        n_steps : int
            Steps; heights at k dt for k = 0 ... n_steps.

        Returns
        -------
        (4, n_steps + 1) ndarray
            Heights (m) under fl, fr, rl, rr: the front wheels start a wheelbase along the
            tracks, the rear at their start.
        """
        lead = int(round(self.wheelbase / (speed * dt)))
        if not np.isclose(lead * speed * dt, self.wheelbase, rtol=0, atol=1e-9):
            return self._interpolated(speed, dt, n_steps)
        rows = sample_profiles([self.left, self.right], [speed, speed], dt, n_steps + lead)
        return np.vstack([rows[:, lead:], rows[:, :n_steps + 1]])

    def _interpolated(self, speed: float, dt: float, n_steps: int) -> Array:
        s = np.arange(n_steps + 1) * speed * dt
        return np.vstack([self.left.height_at(s + self.wheelbase), self.right.height_at(s + self.wheelbase),
                          self.left.height_at(s), self.right.height_at(s)])


def _right_spectrum(left: NDArray[np.complex128], road_class: str, seed: int, n_fft: int, spacing: float,
                    track: float) -> NDArray[np.complex128]:
    dn = 1.0 / (n_fft * spacing)
    n = np.arange(left.size) * dn
    coh = np.clip(coherence(road_class, n, track), 0.0, 1.0)
    _seed_sequence(seed, road_class.upper())  # the seed checked as the left track's
    rng = np.random.default_rng([int(seed), "ABCDEFGH".index(road_class.upper()), 1])  # a stream of its own
    sign = np.where(rng.random(left.size) < 0.5, -1.0, 1.0)
    return np.asarray(left * np.exp(1j * sign * np.arccos(coh)))


def track_pair(road_class: str, length: float, *, seed: int, track: float, wheelbase: float,
               spacing: float = DEFAULT_SPACING, band: tuple[float, float] = ISO_BAND) -> CarTracks:
    """Two tracks of one class, ``length`` metres for the front wheels (plus a wheelbase).

    Parameters
    ----------
    road_class : str
        A to E.
    length : float
        Metres the front axle drives (m).
    seed : int
        Same seed and class, same tracks; the left equals ``iso8608_profile`` of them.
    track, wheelbase : float
        The car's track and wheelbase (m).
    spacing, band
        As ``iso8608_profile``.

    Returns
    -------
    CarTracks
        The tracks, ``length + wheelbase`` long.
    """
    if not np.isfinite(track) or track <= 0:
        raise ConfigError(f"track = {track!r} m: must be > 0")
    if not np.isfinite(wheelbase) or wheelbase <= 0:
        raise ConfigError(f"wheelbase = {wheelbase!r} m: must be > 0")
    coherence(road_class, 0.0, track)
    n_fft, n_samples = _fft_size(road_class, length + wheelbase, spacing, band)
    left = _spectrum(road_class, seed, n_fft, spacing, band)
    right = _right_spectrum(left, road_class, seed, n_fft, spacing, track)
    heights = fft.irfft(np.vstack([left, right]), n=n_fft, axis=-1)[:, :n_samples]
    return CarTracks(RoadProfile(np.ascontiguousarray(heights[0]), spacing),
                     RoadProfile(np.ascontiguousarray(heights[1]), spacing), wheelbase)


def drive_tracks(segments: Sequence[DriveSegment], speed: float, *, seed: int, track: float, wheelbase: float,
                 spacing: float = DEFAULT_SPACING) -> CarTracks:
    """Consecutive class segments for both tracks, each joined to its last without a step
    (as ``roads.drive_profile``); the first segment is a wheelbase longer, for the rear wheels.

    Parameters
    ----------
    segments : sequence of DriveSegment
        Class and duration (s) of each segment, as the front axle meets them.
    speed : float
        m/s.
    seed : int
        The tracks' seed.
    track, wheelbase : float
        m.
    spacing : float, optional
        Sample spacing (m).

    Returns
    -------
    CarTracks
        Both tracks.
    """
    if not np.isfinite(speed) or speed <= 0:
        raise ConfigError(f"speed = {speed!r} m/s: must be > 0")
    pieces: list[list[Array]] = [[], []]
    offsets = [0.0, 0.0]
    for i, segment in enumerate(segments):
        if not np.isfinite(segment.duration) or segment.duration <= 0:
            raise ConfigError(f"segment duration = {segment.duration!r} s: must be > 0")
        length = segment.duration * speed + (0.0 if i == 0 else -wheelbase)
        pair = track_pair(segment.road_class, max(length, spacing), seed=seed, track=track, wheelbase=wheelbase,
                          spacing=spacing)
        for side, profile in enumerate((pair.left, pair.right)):
            heights = profile.heights + (offsets[side] - profile.heights[0])
            pieces[side].append(heights if not pieces[side] else heights[1:])
            offsets[side] = float(heights[-1])
    left, right = (np.concatenate(p) for p in pieces)
    return CarTracks(RoadProfile(left, spacing), RoadProfile(right, spacing), wheelbase)
