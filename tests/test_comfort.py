"""ISO 2631-1 weightings against the standard's tabulated values, VDV and the comfort classes."""

from __future__ import annotations

import numpy as np
import pytest

from iwm_core.errors import ConfigError
from iwm_core.physics.comfort import comfort_class, ride_comfort, vdv, weighted, weighting_response

# ISO 2631-1:1997 Table 3 (Wk, Wd) and Table 4 (We): the weighting factor x 1000 at the one-third-octave bands
BANDS = (0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0,
         10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0)
TABLE = {
    "Wk": (31.2, 48.6, 79.0, 121, 182, 263, 352, 418, 459, 477, 482, 484, 494, 531, 631, 804, 967, 1039, 1054, 1036,
           988, 902, 768, 636, 513, 405, 314, 246, 186, 132),
    "Wd": (62.4, 97.3, 158, 243, 365, 530, 713, 853, 944, 992, 1011, 1008, 968, 890, 776, 642, 512, 409, 323, 253,
           202, 161, 125, 100, 80.0, 63.2, 49.4, 38.8, 29.5, 21.1),
    "We": (62.5, 97.5, 159, 245, 368, 536, 723, 862, 939, 941, 880, 772, 632, 512, 409, 323, 253, 202, 160, 125,
           100, 80.1, 62.5, 50.0, 39.9, 31.6, 24.7, 19.4, 14.8, 10.5),
}


@pytest.mark.parametrize("name", sorted(TABLE))
def test_weighting_matches_the_standard_table(name: str) -> None:
    # the table rounds to 3 digits; the filters reproduce it to 0.5 %
    np.testing.assert_allclose(np.abs(weighting_response(name, BANDS)), np.array(TABLE[name]) / 1000, rtol=5e-3)


def test_weighting_a_sine_scales_it_by_the_response() -> None:
    dt, f = 1e-3, 5.0
    t = np.arange(20_000) * dt  # 20 s, a whole number of periods
    out = weighted(np.sin(2 * np.pi * f * t), dt, "Wk")
    gain = abs(weighting_response("Wk", f))
    assert np.sqrt(np.mean(out ** 2)) == pytest.approx(gain / np.sqrt(2), rel=1e-9)


def test_vdv_of_a_sine_is_analytic() -> None:
    # (integral of (A sin)^4 over T)^(1/4) = A (3 T / 8)^(1/4)
    dt, amplitude, duration = 1e-4, 0.8, 10.0
    t = np.arange(int(duration / dt)) * dt
    assert vdv(amplitude * np.sin(2 * np.pi * 2.0 * t), dt) == pytest.approx(amplitude * (3 * duration / 8) ** 0.25,
                                                                               rel=1e-6)


def test_comfort_classes_overlap_as_printed() -> None:
    assert comfort_class(0.2) == "not uncomfortable"
    assert comfort_class(0.4) == "a little uncomfortable"
    assert comfort_class(0.55) == "a little uncomfortable to fairly uncomfortable"
    assert comfort_class(1.4) == "uncomfortable to very uncomfortable"
    assert comfort_class(3.0) == "extremely uncomfortable"
    with pytest.raises(ConfigError, match="a_v"):
        comfort_class(float("nan"))


def test_ride_comfort_sums_the_axes_with_the_k_factors() -> None:
    dt = 1e-3
    t = np.arange(10_000) * dt
    rc = ride_comfort(np.sin(2 * np.pi * 4 * t), np.sin(2 * np.pi * 1 * t), np.zeros_like(t), dt)
    expected = np.hypot(abs(weighting_response("Wk", 4.0)), 0.63 * abs(weighting_response("We", 1.0))) / np.sqrt(2)
    assert rc.a_v == pytest.approx(expected, rel=1e-6)
    assert rc.weighted_rms["pitch"] == 0.0
    with pytest.raises(ConfigError, match="weighting 'Wz'"):
        weighting_response("Wz", 1.0)
