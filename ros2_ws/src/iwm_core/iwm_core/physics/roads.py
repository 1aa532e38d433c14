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

import os
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from functools import partial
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
    "drive_profiles",
    "iso8608_profile",
    "iso8608_profiles",
    "sample_profiles",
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
MAX_FFT = 1 << 25  # samples of one profile's FFT (its half-spectrum: 256 MB at most)
FFT_CHUNK_BYTES = 16 << 20  # half-spectra per inverse FFT call (bytes): ~11 rows of a 10 s road, run side by side
_FFT_WORKERS: ContextVar[int] = ContextVar("road_fft_workers", default=-1)  # threads; -1: every core


@contextmanager
def fft_workers(n: int) -> Iterator[None]:
    """The profiles' inverse FFTs on ``n`` threads within the block (this thread's context):
    a Dask worker runs its tasks on one thread, as its kernel does."""
    token = _FFT_WORKERS.set(n)
    try:
        yield
    finally:
        _FFT_WORKERS.reset(token)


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
        return np.asarray(sample_profiles([self], [speed], dt, n_steps)[0])


def sample_profiles(profiles: Sequence[RoadProfile], speeds: Sequence[float], dt: float, n_steps: int) -> Array:
    """Many ``RoadProfile.sample`` at once: ``np.interp``'s arithmetic on the uniform grid,
    each row equal to ``height_at`` of its distances to the bit (tested). Rows of one speed,
    spacing and length share the brackets of their distances: 200 roads of 10 s took 28 ms
    against 65 ms through ``np.interp``, which searches its grid for every row.

    Parameters
    ----------
    profiles : sequence of RoadProfile
        The roads.
    speeds : sequence of float
        Each road's speed (m/s).
    dt, n_steps
        As ``RoadProfile.sample``: every row holds the heights at k dt, k = 0 ... n_steps.

    Returns
    -------
    (len(profiles), n_steps + 1) ndarray
        Heights (m); ConfigError when a drive runs off its road.
    """
    out = np.empty((len(profiles), n_steps + 1))
    alike: dict[tuple[float, float, int], list[int]] = {}
    for i, (profile, speed) in enumerate(zip(profiles, speeds, strict=True)):
        alike.setdefault((float(speed), profile.spacing, profile.heights.size), []).append(i)
    for (speed, spacing, size), rows in alike.items():
        s = np.arange(n_steps + 1) * dt * speed
        length = (size - 1) * spacing
        if s.size and (np.min(s) < 0 or np.max(s) > length * (1 + 1e-12)):
            raise ConfigError(f"road distance {np.max(s):.3f} m: must lie in [0, {length:.3f}] m")
        # j with grid[j] <= s < grid[j + 1], grid = arange(size) * spacing as height_at makes it
        j = np.minimum((s / spacing).astype(np.int64), size - 1)
        j -= j * spacing > s
        j += (j + 1 < size) & ((j + 1) * spacing <= s)
        last = j == size - 1
        after = np.where(last, j, j + 1)
        x0 = j * spacing
        dx = s - x0
        width = np.where(last, 1.0, after * spacing - x0)
        at_sample = (dx == 0) | last  # np.interp returns the sample itself there
        for i in rows:
            heights = profiles[i].heights
            h0 = heights[j]
            out[i] = np.where(at_sample, h0, (heights[after] - h0) / width * dx + h0)
    return out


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
    n_fft, n_samples = _fft_size(road_class, length, spacing, band)
    heights = fft.irfft(_spectrum(road_class, seed, n_fft, spacing, band), n=n_fft)[:n_samples]
    return RoadProfile(np.ascontiguousarray(heights), spacing)


def _spectrum(road_class: str, seed: int, n_fft: int, spacing: float, band: tuple[float, float],
              out: NDArray[np.complex128] | None = None) -> NDArray[np.complex128]:
    """``iso8608_profile``'s half-spectrum for an FFT length (irfft of it: the heights),
    written into ``out`` when given: only its band's bins are written, the rest must be 0."""
    level = class_psd_level(road_class)
    n_min, n_max = band
    dn = 1.0 / (n_fft * spacing)
    n_bins = n_fft // 2 + 1
    # the bins k dn of the band (3 % of them), from a range a little wider than it
    k0, k1 = max(0, int(n_min / dn) - 2), min(n_bins, int(n_max / dn) + 3)
    freqs = np.arange(k0, k1) * dn
    in_band = (freqs >= n_min) & (freqs <= n_max)
    stream = np.random.PCG64(_seed_sequence(seed, road_class.upper()))  # default_rng's generator
    rng = np.random.Generator(stream)
    # bin k's phase is the stream's k-th uniform draw (one 64-bit output each): skipped to k0
    # (PCG64's advance), the same phases as drawing every bin, at 3 % of the cost
    stream.advance(k0)
    phases = rng.uniform(0.0, 2 * np.pi, k1 - k0)
    amplitude = np.sqrt(2 * level * (freqs[in_band] / REFERENCE_FREQUENCY) ** -WAVINESS * dn)
    # irfft of (N/2) A e^{i phi} gives sum_k A_k cos(2 pi n_k s + phi_k); A is 0 outside the band
    spectrum = np.zeros(n_bins, dtype=np.complex128) if out is None else out
    band_bins = spectrum[k0:k1]  # the 3 % of the bins written (zeroing a whole row cost 40 % of this)
    band_bins[:] = 0.0
    band_bins[in_band] = 0.5 * n_fft * amplitude * np.exp(1j * phases[in_band])
    return spectrum


def _fft_size(road_class: str, length: float, spacing: float, band: tuple[float, float]) -> tuple[int, int]:
    """The FFT length (resolving the band's lowest frequency ten times over, whatever the
    length) and the samples of a profile; the inputs checked."""
    class_psd_level(road_class)
    lo, hi = band
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise ConfigError(f"road band = {band!r} cycle/m: must be two finite frequencies 0 < low < high")
    if not np.isfinite(length) or length <= 0:
        raise ConfigError(f"road length = {length!r} m: must be > 0")
    if not np.isfinite(spacing) or not 0 < spacing <= 1 / (2 * band[1]):
        raise ConfigError(f"road spacing = {spacing!r} m: must be in (0, {1 / (2 * band[1]):.3f}] m "
                          "to resolve the band")
    n_samples = int(np.ceil(length / spacing)) + 1
    n_fft = max(n_samples, int(np.ceil(10.0 / (lo * spacing))))
    if n_fft > MAX_FFT:
        raise ConfigError(f"road of {length:g} m, band from {lo:g} cycle/m at {spacing:g} m spacing: {n_fft:.3g} "
                          f"samples, more than {MAX_FFT:.3g}; shorten the road, raise the band's low end or the "
                          "spacing")
    return fft.next_fast_len(n_fft, real=True), n_samples


_Key = tuple[str, int, int]  # a profile's class, seed and FFT length


def _invert_chunks(chunks: list[list[_Key]], n_fft: int, spacing: float, band: tuple[float, float],
                   longest: dict[_Key, int]) -> list[tuple[_Key, Array]]:
    """The profiles of some chunks of keys, a chunk an inverse FFT on this thread, each cut to
    the samples any request takes of it; the spectra in one buffer, used again."""
    spectra = np.zeros((max(len(chunk) for chunk in chunks), n_fft // 2 + 1), dtype=np.complex128)
    made = []
    for chunk in chunks:
        for row, (cls, seed, _) in zip(spectra, chunk):
            _spectrum(cls, seed, n_fft, spacing, band, out=row)
        inverse = fft.irfft(spectra[:len(chunk)], n=n_fft, axis=-1, workers=1)
        made += [(key, inverse[i, :longest[key]].copy()) for i, key in enumerate(chunk)]
    return made


def iso8608_profiles(requests: Sequence[tuple[str, float, int]], *, spacing: float = DEFAULT_SPACING,
                     band: tuple[float, float] = ISO_BAND) -> list[RoadProfile]:
    """Many ``iso8608_profile`` at once: the inverse FFTs of a common length a few rows a
    call, on a thread per core (``fft_workers``). Each profile equal to ``iso8608_profile``
    of its request.

    Parameters
    ----------
    requests : sequence of (str, float, int)
        Road class, length (m) and seed of each profile.
    spacing, band
        As ``iso8608_profile``.

    Returns
    -------
    list of RoadProfile
        In the order of ``requests``.
    """
    # one inverse FFT per class, seed and FFT length: a shorter road of the same class and
    # seed (another speed, another duration) is the start of the same profile
    sizes = [_fft_size(cls, length, spacing, band) for cls, length, _ in requests]
    keys: list[_Key] = [(cls.upper(), seed, n_fft) for (cls, _, seed), (n_fft, _) in zip(requests, sizes)]
    longest: dict[_Key, int] = {}  # the most samples any request takes of it
    for key, (_, n_samples) in zip(keys, sizes):
        longest[key] = max(longest.get(key, 0), n_samples)
    heights: dict[_Key, Array] = {}
    threads = _FFT_WORKERS.get()
    if threads < 1:  # the cores this process may run on (sched_getaffinity is Linux's)
        threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    for n_fft in sorted({key[2] for key in keys}):
        distinct = list(dict.fromkeys(key for key in keys if key[2] == n_fft))
        # a few rows a call, in buffers used again: 200 roads at once were 600 MB of spectra
        # and outputs, first touched in the call (0.72 s cold against 0.31 s warm, 200 C roads)
        rows = max(1, FFT_CHUNK_BYTES // (16 * (n_fft // 2 + 1)))
        chunks = [distinct[start:start + rows] for start in range(0, len(distinct), rows)]
        # each thread its own chunks on one FFT thread: ten chunks of 11 C roads took 0.16 s against
        # 0.24 s each on pocketfft's own 2 threads, and the spectra (Python) overlap an FFT
        shares = [chunks[i::threads] for i in range(min(threads, len(chunks)))]
        if len(shares) == 1:
            heights.update(_invert_chunks(shares[0], n_fft, spacing, band, longest))
        else:
            with ThreadPoolExecutor(len(shares), thread_name_prefix="road_fft") as pool:
                for made in pool.map(partial(_invert_chunks, n_fft=n_fft, spacing=spacing, band=band, longest=longest),
                                     shares):
                    heights.update(made)
    return [RoadProfile(heights[key][:n_samples] if n_samples < longest[key] else heights[key], spacing)
            for key, (_, n_samples) in zip(keys, sizes)]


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
    return drive_profiles([(segments, speed, seed)], spacing=spacing)[0]


def drive_profiles(drives: Sequence[tuple[tuple[DriveSegment, ...], float, int]], *,
                   spacing: float = DEFAULT_SPACING) -> list[RoadProfile]:
    """Many ``drive_profile`` at once, their segments generated by ``iso8608_profiles``.

    Parameters
    ----------
    drives : sequence of (tuple of DriveSegment, float, int)
        Segments, speed (m/s) and seed of each drive.
    spacing : float, optional
        Sample spacing (m).

    Returns
    -------
    list of RoadProfile
        In the order of ``drives``, each equal to ``drive_profile`` of its own.
    """
    requests = []
    for segments, speed, seed in drives:
        if not np.isfinite(speed) or speed <= 0:
            raise ConfigError(f"speed = {speed!r} m/s: must be > 0")
        for segment in segments:
            if not np.isfinite(segment.duration) or segment.duration <= 0:
                raise ConfigError(f"segment duration = {segment.duration!r} s: must be > 0")
            requests.append((segment.road_class, segment.duration * speed, seed))
    profiles = iter(iso8608_profiles(requests, spacing=spacing))
    out = []
    for segments, _, _ in drives:
        pieces: list[Array] = []
        offset = 0.0
        for _segment in segments:
            heights = next(profiles).heights
            heights = heights + (offset - heights[0])
            pieces.append(heights if not pieces else heights[1:])
            offset = heights[-1]
        out.append(RoadProfile(pieces[0] if len(pieces) == 1 else np.concatenate(pieces), spacing))
    return out
