"""The time-domain plant against independent frequency-domain oracles.

The oracle here writes eqs. 19 and 20 out as M, C, K matrices by hand (not through the
model assembly) and integrates |H|^2 G_z over the ISO band with a direct solve at each
frequency. The project's own spectral path and the integrator must both agree with it.
"""

from __future__ import annotations

import io
import json
from contextlib import redirect_stdout

import numpy as np
import pytest

from iwm_core.cli import simulate
from iwm_core.physics.parameters import DvaParameters, TraditionalParameters, default_parameters
from iwm_core.physics.roads import ISO_BAND, ROAD_CLASSES
from iwm_core.physics.spectral import stationary_rms

from .conftest import SPEED


def eq20_matrices(p: DvaParameters) -> tuple[np.ndarray, ...]:
    """Eq. 20 by hand, order [x_b, x_r, x_s, x_k1, x_w1]; road force k_t x_z on the wheel."""
    m = np.diag([p.m_b, p.m_r, p.m_s, p.m_k1, p.m_w1])
    k = np.array([
        [p.k_s, 0, 0, -p.k_s, 0],
        [0, p.k_b, -p.k_b, 0, 0],
        [0, -p.k_b, p.k_b + p.k_d, -p.k_d, 0],
        [-p.k_s, 0, -p.k_d, p.k_s + p.k_d + p.k_sa, -p.k_sa],
        [0, 0, 0, -p.k_sa, p.k_sa + p.k_t],
    ])
    c = np.array([
        [p.c_s, 0, 0, -p.c_s, 0],
        [0, 0, 0, 0, 0],
        [0, 0, p.c_d, -p.c_d, 0],
        [-p.c_s, 0, -p.c_d, p.c_s + p.c_d, 0],
        [0, 0, 0, 0, 0],
    ])
    f = np.array([0, 0, 0, 0, p.k_t])
    # outputs: body acc, TD (wheel - road), SD (body - axle), MGD (rotor - stator)
    return m, c, k, f, (0, 4, (0, 3), (1, 2))


def eq19_matrices(p: TraditionalParameters) -> tuple[np.ndarray, ...]:
    """Eq. 19 by hand, order [x_b, x_sa, x_wa]."""
    m = np.diag([p.m_b, p.m_sa, p.m_wa])
    k = np.array([[p.k_s, -p.k_s, 0], [-p.k_s, p.k_s + p.k_sa, -p.k_sa], [0, -p.k_sa, p.k_sa + p.k_t]])
    c = np.array([[p.c_s, -p.c_s, 0], [-p.c_s, p.c_s, 0], [0, 0, 0]])
    f = np.array([0, 0, p.k_t])
    return m, c, k, f, (0, 2, (0, 1), (2, 1))


def oracle_rms(matrices: tuple, road_class: str, speed: float) -> np.ndarray:
    m, c, k, f, (body, tyre, sd, mgd) = matrices
    freqs = np.geomspace(ISO_BAND[0] * speed, ISO_BAND[1] * speed, 6000)
    h = np.zeros((4, freqs.size), complex)
    for j, fr in enumerate(freqs):
        w = 2 * np.pi * fr
        x = np.linalg.solve(-w * w * m + 1j * w * c + k, f.astype(complex))
        h[:, j] = [-w * w * x[body], x[tyre] - 1, x[sd[0]] - x[sd[1]], x[mgd[0]] - x[mgd[1]]]
    g = ROAD_CLASSES[road_class] * (freqs / speed / 0.1) ** -2 / speed
    return np.sqrt(np.trapezoid(np.abs(h) ** 2 * g, freqs, axis=1))


@pytest.mark.parametrize("model", ["traditional", "dva"])
@pytest.mark.parametrize("road_class", ["B", "C", "D"])
def test_spectral_path_equals_hand_written_oracle(model: str, road_class: str) -> None:
    p = default_parameters(model)
    mats = eq20_matrices(p) if isinstance(p, DvaParameters) else eq19_matrices(p)  # type: ignore[arg-type]
    np.testing.assert_allclose(stationary_rms([p], None, SPEED, road_class)[0],
                               oracle_rms(mats, road_class, SPEED), rtol=2e-3)


def test_oracle_agrees_with_the_independent_check_in_the_notes() -> None:
    # NOTES.md: traditional C 1.425 / 0.00400 / 0.0090 / 8.34e-5; DVA C 1.195 / 0.00320 / 0.0086 / 2.24e-5
    trad = oracle_rms(eq19_matrices(default_parameters("traditional")), "C", SPEED)  # type: ignore[arg-type]
    dva = oracle_rms(eq20_matrices(default_parameters("dva")), "C", SPEED)  # type: ignore[arg-type]
    np.testing.assert_allclose(trad, [1.425, 0.00400, 0.0090, 8.34e-5], rtol=0.01)
    np.testing.assert_allclose(dva, [1.195, 0.00320, 0.0086, 2.24e-5], rtol=0.01)


def _simulate_json(*args: str) -> dict:
    out = io.StringIO()
    with redirect_stdout(out):
        assert simulate.main([*args, "--json"]) == 0
    return json.loads(out.getvalue())


@pytest.mark.parametrize("model", ["traditional", "dva"])
def test_time_domain_simulate_matches_oracle_within_5_percent(model: str) -> None:
    # 3 seeds x 400 s of C road at 60 km/h, radial force off; mean square averaged over seeds
    runs = [_simulate_json("--model", model, "--road", "C", "--duration", "400", "--seed", str(s),
                           "--no-radial-force", "--design", "table1") for s in (1, 2, 3)]  # the oracle's Table 1
    keys = ("SMA", "TD", "SD", "MGD")
    measured = np.sqrt([np.mean([r[k] ** 2 for r in runs]) for k in keys])
    p = default_parameters(model)
    mats = eq20_matrices(p) if isinstance(p, DvaParameters) else eq19_matrices(p)  # type: ignore[arg-type]
    np.testing.assert_allclose(measured, oracle_rms(mats, "C", SPEED), rtol=0.05)


@pytest.mark.parametrize("speed_kmh", [30.0, 120.0])
def test_any_speed_matches_the_oracle(speed_kmh: float) -> None:
    # the road's temporal band moves with speed (0.011-2.83 cycle/m): at 120 km/h up to 94 Hz
    runs = [_simulate_json("--road", "C", "--duration", "300", "--seed", str(s), "--speed", str(speed_kmh),
                           "--no-radial-force", "--design", "table1") for s in (4, 5)]
    measured = np.sqrt([np.mean([r[k] ** 2 for r in runs]) for k in ("SMA", "TD", "SD", "MGD")])
    p = default_parameters("dva")
    np.testing.assert_allclose(measured, oracle_rms(eq20_matrices(p), "C", speed_kmh / 3.6),  # type: ignore[arg-type]
                               rtol=0.05)
