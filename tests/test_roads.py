"""ISO 8608 synthesis: PSD level and slope against G_d(n), band, seeds, errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, signal

from iwm_core.errors import ConfigError
from iwm_core.physics.roads import (
    ISO_BAND,
    PAPER_DRIVE,
    ROAD_CLASSES,
    displacement_psd,
    drive_profile,
    iso8608_profile,
)


def test_class_levels_are_the_standards_geometric_means() -> None:
    assert ROAD_CLASSES["A"] == pytest.approx(16e-6)
    assert ROAD_CLASSES["C"] == pytest.approx(256e-6)
    assert ROAD_CLASSES["H"] == pytest.approx(262144e-6)


@pytest.mark.parametrize("road_class", ["B", "C", "D"])
def test_profile_psd_matches_level_and_slope(road_class: str) -> None:
    spacing = 0.05
    profile = iso8608_profile(road_class, 20_000.0, seed=7, spacing=spacing)
    n, g = signal.welch(profile.heights, fs=1 / spacing, nperseg=int(1000 / spacing))
    band = (n >= 0.02) & (n <= 2.5)
    slope, intercept = np.polyfit(np.log10(n[band]), np.log10(g[band]), 1)
    assert slope == pytest.approx(-2.0, abs=0.05)
    level_at_n0 = 10 ** (intercept + slope * np.log10(0.1))
    assert level_at_n0 == pytest.approx(ROAD_CLASSES[road_class], rel=0.10)
    # total variance equals the band integral of G_d
    expected, _ = integrate.quad(lambda x: displacement_psd(road_class, x), *ISO_BAND)
    assert np.var(profile.heights) == pytest.approx(expected, rel=0.05)


def test_nothing_outside_the_band() -> None:
    spacing = 0.01
    profile = iso8608_profile("C", 5_000.0, seed=3, spacing=spacing)
    spectrum = np.abs(np.fft.rfft(profile.heights)) ** 2
    n = np.fft.rfftfreq(profile.heights.size, spacing)
    above = spectrum[n > 3.5].sum() / spectrum.sum()
    assert above < 1e-4


def test_a_road_is_the_stream_drawn_for_every_bin() -> None:
    # the phases skip the draws below the band (PCG64's advance): the profile is still the
    # one the stream gives drawing a phase for every bin, as the generator always did
    from scipy import fft

    from iwm_core.physics.roads import DEFAULT_SPACING, _fft_size, _seed_sequence, class_psd_level

    for road_class, length, seed in (("C", 167.0, 1), ("B", 500.0, 7), ("E", 30.0, 123)):
        n_fft, n_samples = _fft_size(road_class, length, DEFAULT_SPACING, ISO_BAND)
        n_bins = n_fft // 2 + 1
        dn = 1.0 / (n_fft * DEFAULT_SPACING)
        freqs = np.arange(n_bins) * dn
        in_band = (freqs >= ISO_BAND[0]) & (freqs <= ISO_BAND[1])
        phases = np.random.default_rng(_seed_sequence(seed, road_class)).uniform(0.0, 2 * np.pi, n_bins)
        amplitude = np.sqrt(2 * class_psd_level(road_class) * (freqs[in_band] / 0.1) ** -2.0 * dn)
        spectrum = np.zeros(n_bins, dtype=np.complex128)
        spectrum[in_band] = 0.5 * n_fft * amplitude * np.exp(1j * phases[in_band])
        expected = fft.irfft(spectrum, n=n_fft)[:n_samples]
        np.testing.assert_allclose(iso8608_profile(road_class, length, seed=seed).heights, expected,
                                   rtol=0, atol=1e-15)


def test_same_seed_same_road_other_seed_other_road() -> None:
    a = iso8608_profile("C", 200.0, seed=1)
    b = iso8608_profile("C", 200.0, seed=1)
    c = iso8608_profile("C", 200.0, seed=2)
    np.testing.assert_array_equal(a.heights, b.heights)
    assert np.corrcoef(a.heights, c.heights)[0, 1] < 0.5


def test_profiles_made_in_chunks_are_each_profile_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    # iso8608_profiles runs its inverse FFTs a few rows a call (FFT_CHUNK_BYTES): made in
    # chunks of 2 and 3 rows, with repeats and shorter roads of a longer one's class and seed,
    # every profile is the one made alone, to the bit
    from iwm_core.physics import roads

    requests = [("C", 150.0, 1), ("B", 90.0, 2), ("C", 150.0, 3), ("C", 60.0, 1), ("D", 150.0, 1),
                ("C", 150.0, 1), ("E", 40.0, 9)]
    alone = [iso8608_profile(cls, length, seed=seed).heights for cls, length, seed in requests]
    n_bins = roads._fft_size("C", 150.0, roads.DEFAULT_SPACING, roads.ISO_BAND)[0] // 2 + 1
    for rows in (2, 3):
        monkeypatch.setattr(roads, "FFT_CHUNK_BYTES", rows * 16 * n_bins)
        for made, expected in zip(roads.iso8608_profiles(requests), alone):
            np.testing.assert_array_equal(made.heights, expected)
            assert made.heights.flags.c_contiguous


def test_a_dask_worker_makes_its_roads_on_one_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    # in process the roads' FFTs run on a thread per core, each FFT on one; a worker's kernel
    # runs on one thread (the parallelism is the workers'), its roads too, or two workers on
    # two cores run four FFT threads. The profiles are the same
    import threading

    from iwm_core.physics import roads
    from iwm_core.study.engine import single_threaded

    seen: list[tuple[int, str]] = []
    irfft = roads.fft.irfft

    def spy(*args: object, workers: int, **kwargs: object) -> np.ndarray:
        seen.append((workers, threading.current_thread().name))
        return irfft(*args, workers=workers, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(roads.fft, "irfft", spy)
    requests = [("C", 100.0, 1), ("D", 100.0, 2), ("C", 100.0, 3), ("E", 100.0, 4)]
    n_bins = roads._fft_size("C", 100.0, roads.DEFAULT_SPACING, roads.ISO_BAND)[0] // 2 + 1
    monkeypatch.setattr(roads, "FFT_CHUNK_BYTES", 16 * n_bins)  # a road a call: four calls
    monkeypatch.setattr(roads.os, "sched_getaffinity", lambda _pid: {0, 1})  # two cores
    in_process = roads.iso8608_profiles(requests)
    assert [w for w, _ in seen] == [1, 1, 1, 1]
    assert len({name for _, name in seen}) == 2 and all(name.startswith("road_fft") for _, name in seen)
    here = threading.current_thread().name
    seen.clear()
    with roads.fft_workers(1):
        one_thread = roads.iso8608_profiles(requests)
    assert seen == [(1, here)] * 4
    seen.clear()
    monkeypatch.setattr("distributed.get_worker", lambda: object())  # as on a worker
    import numba

    threads = numba.get_num_threads()
    try:
        on_worker = single_threaded(roads.iso8608_profiles, requests)
    finally:
        numba.set_num_threads(threads)  # this thread's setting: the tests after this one
    assert seen == [(1, here)] * 4
    for a, b, c in zip(in_process, one_thread, on_worker):
        np.testing.assert_array_equal(a.heights, b.heights)
        np.testing.assert_array_equal(a.heights, c.heights)


def test_drive_is_continuous_and_its_segments_are_the_class_profiles() -> None:
    speed = 60 / 3.6
    drive = drive_profile(PAPER_DRIVE, speed, seed=4)
    c_alone = iso8608_profile("C", 10 * speed, seed=4)
    n_seg = c_alone.heights.size
    c_in_drive = drive.heights[n_seg - 1: 2 * n_seg - 1]
    np.testing.assert_allclose(np.diff(c_in_drive), np.diff(c_alone.heights), atol=1e-15)
    jumps = np.abs(np.diff(drive.heights))
    assert jumps.max() < 10 * np.median(jumps) + 1e-3


@pytest.mark.parametrize(("call", "match"), [
    (lambda: iso8608_profile("Z", 100.0, seed=1), "road class"),
    (lambda: iso8608_profile("C", -1.0, seed=1), "length"),
    (lambda: iso8608_profile("C", 100.0, seed=-3), "seed"),
    (lambda: iso8608_profile("C", 100.0, seed=1, spacing=0.5), "spacing"),
    (lambda: drive_profile(PAPER_DRIVE, 0.0, seed=1), "speed"),
    (lambda: iso8608_profile("C", 100.0, seed=1, band=(0.0, 2.83)), "band"),
    (lambda: iso8608_profile("C", 100.0, seed=1, band=(1e-9, 2.83)), "more than"),  # a 2e12-sample FFT
    (lambda: iso8608_profile("C", 1e6, seed=1), "shorten the road"),
])
def test_bad_road_input_names_the_field(call, match: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError, match=match):
        call()


def test_many_roads_sampled_at_once_are_np_interp_to_the_bit() -> None:
    # sample_profiles does np.interp's arithmetic on the uniform grid itself (one bracket
    # search for every road of a speed): each row equal to height_at of its distances, at
    # speeds whose distances fall on samples, between them and at the road's very end
    from iwm_core.physics.roads import RoadProfile, sample_profiles

    rng = np.random.default_rng(7)
    profiles, speeds, steps = [], [], 400
    for spacing in (0.005, 0.0071, 0.05):
        for speed in (5.0, 16.667, 33.1):
            length = steps * 1e-3 * speed * (1.0 + rng.uniform(0.0, 0.3))
            size = int(np.ceil(length / spacing)) + 1
            profiles.append(RoadProfile(rng.standard_normal(size), spacing))
            speeds.append(speed)
    end = RoadProfile(rng.standard_normal(81), 0.005)  # the drive ends on its last sample
    profiles.append(end)
    speeds.append(end.length / (steps * 1e-3))
    made = sample_profiles(profiles, speeds, 1e-3, steps)
    assert made.shape == (len(profiles), steps + 1)
    for row, profile, speed in zip(made, profiles, speeds):
        expected = profile.height_at(np.arange(steps + 1) * 1e-3 * speed)
        np.testing.assert_array_equal(row, expected)
        np.testing.assert_array_equal(profile.sample(speed, 1e-3, steps), expected)
    with pytest.raises(ConfigError, match=r"road distance .* must lie in \[0, 0\.400\] m"):
        sample_profiles([end], [2.0], 1e-3, steps)
