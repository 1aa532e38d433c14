"""Damper laws: dissipativity and clipping for any finite input, hand-computed cases."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from iwm_core import paper
from iwm_core.cli import simulate, tune
from iwm_core.control.gains import load_gains, make_control
from iwm_core.control.laws import CLIPPED_OPTIMAL, GROUNDHOOK, HYBRID, PASSIVE, SKYHOOK, V_EPS, command_coefficients
from iwm_core.control.spec import Control
from iwm_core.errors import ConfigError
from iwm_core.physics.limits import load_damper_limits
from iwm_core.physics.parameters import DvaParameters, apply_overrides
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import iso8608_profile
from iwm_core.physics.srm import SrmParameters
from iwm_core.sim.simulation import run

from .conftest import SPEED

IDX = np.array([0, 3, 4, 1, 2], dtype=np.int64)  # DVA: body, axle, wheel, rotor, stator
C_MIN = np.array([300.0, 200.0])
C_MAX = np.array([6000.0, 4000.0])
PASSIVE_C = np.array([1680.0, 1440.0])


def command(law: int, gains: np.ndarray, vb: float, vs: float, va: float) -> np.ndarray:
    v = np.zeros(5)
    v[0], v[2], v[3] = vb, vs, va
    out = np.zeros(2)
    command_coefficients(law, gains, np.zeros(5), v, 0.0, IDX, PASSIVE_C, C_MIN, C_MAX, out)
    return out


velocity = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False)
gain = st.floats(min_value=0.0, max_value=1e5, allow_nan=False)


@settings(max_examples=400, deadline=None)
@given(law=st.sampled_from([PASSIVE, SKYHOOK, GROUNDHOOK, HYBRID]), vb=velocity, vs=velocity, va=velocity,
       g=st.lists(gain, min_size=5, max_size=5))
def test_any_finite_input_gives_a_clipped_dissipative_coefficient(law: int, vb: float, vs: float, va: float,
                                                                  g: list[float]) -> None:
    c = command(law, np.array(g), vb, vs, va)
    assert np.all(np.isfinite(c))
    assert np.all(c >= C_MIN) and np.all(c <= C_MAX)
    # a coefficient >= 0 means the damper force c * v_rel always opposes the relative motion
    for coeff, v_rel in zip(c, (vb - va, vs - va)):
        assert coeff * v_rel * v_rel >= 0


@settings(max_examples=200, deadline=None)
@given(x=st.lists(st.floats(-1.0, 1.0), min_size=5, max_size=5), v=st.lists(velocity, min_size=5, max_size=5),
       k=st.lists(st.floats(-1e7, 1e7), min_size=22, max_size=22))
def test_clipped_optimal_is_clipped_too(x: list[float], v: list[float], k: list[float]) -> None:
    out = np.zeros(2)
    command_coefficients(CLIPPED_OPTIMAL, np.array(k), np.array(x), np.array(v), 0.01, IDX, PASSIVE_C,
                         C_MIN, C_MAX, out)
    assert np.all(np.isfinite(out)) and np.all(out >= C_MIN) and np.all(out <= C_MAX)


def test_zero_relative_velocity_gives_no_nan_and_no_spike() -> None:
    gains = np.array([500.0, 800.0, 3000.0, 400.0, 300.0])
    c = command(HYBRID, gains, 0.3, 0.0, 0.3)  # v_sp = 0 exactly, v_dp = -0.3
    assert np.all(np.isfinite(c))
    assert c[0] in (C_MIN[0], C_MAX[0]) or C_MIN[0] <= c[0] <= C_MAX[0]
    tiny = command(HYBRID, gains, 0.3 + 1e-9, 0.0, 0.3)
    assert abs(tiny[0] * 1e-9) < 1e-4  # whatever the coefficient, the force is negligible


def test_hybrid_hand_computed_case() -> None:
    gains = np.array([500.0, 800.0, 3000.0, 400.0, 300.0])
    vb, vs, va = 0.4, 0.1, -0.2
    v_sp, v_dp = vb - va, vs - va
    # mu = F v / (v^2 + V_EPS^2) with the eq. 35 force F
    mu1 = (500 * v_sp + 3000 * vb - 300 * va) * v_sp / (v_sp**2 + V_EPS**2)
    mu2 = (800 * v_dp + 400 * vs + 300 * va) * v_dp / (v_dp**2 + V_EPS**2)
    np.testing.assert_allclose(command(HYBRID, gains, vb, vs, va), [mu1, mu2], rtol=1e-12)
    assert mu1 == pytest.approx(500 + (1200 + 60) / 0.6, rel=1e-5)  # eq. 35 without the regulariser


def test_skyhook_and_groundhook_switch_as_eqs_30_and_32() -> None:
    gains = np.array([500.0, 800.0, 3000.0, 400.0, 300.0])
    on = command(SKYHOOK, gains, 0.4, 0.1, -0.2)  # v_sp v_b > 0, v_dp v_s > 0
    np.testing.assert_allclose(on, [500 + 3000 * 0.4 / 0.6, 800 + 400 * 0.1 / 0.3], rtol=1e-4)
    off = command(SKYHOOK, gains, 0.1, 0.1, 0.3)  # v_sp v_b < 0, v_dp v_s < 0
    np.testing.assert_array_equal(off, C_MIN)
    ground = command(GROUNDHOOK, gains, 0.4, 0.1, -0.2)  # -v_sp v_a > 0, v_dp v_a < 0
    np.testing.assert_allclose(ground, [500 + 300 * 0.2 / 0.6, C_MIN[1]], rtol=1e-4)


def test_passive_is_the_model_coefficient_within_range() -> None:
    np.testing.assert_array_equal(command(PASSIVE, np.zeros(5), 1.0, 2.0, 3.0), PASSIVE_C)


def test_hybrid_reduces_sma_against_passive_by_at_least_20_percent(dva: DvaParameters, srm: SrmParameters) -> None:
    params = apply_overrides(dva, paper.TABLE3)
    cfg = PlantConfig(params, srm, SPEED, limits=load_damper_limits(("suspension", "absorber")))
    road = iso8608_profile("C", 20 * SPEED, seed=77)  # not the tuning seed
    passive = run(cfg, road, duration=20.0, record=False).overall
    hybrid = run(cfg, road, duration=20.0, record=False, control=make_control("hybrid", load_gains(), cfg)).overall
    assert hybrid.SMA < 0.80 * passive.SMA
    assert hybrid.TD < passive.TD and hybrid.SD < passive.SD and hybrid.MGD < passive.MGD


def test_one_step_control_delay_costs_little(dva: DvaParameters, srm: SrmParameters) -> None:
    params = apply_overrides(dva, paper.TABLE3)
    cfg = PlantConfig(params, srm, SPEED, limits=load_damper_limits(("suspension", "absorber")))
    road = iso8608_profile("C", 20 * SPEED, seed=5)
    gains = load_gains().vector()
    now = run(cfg, road, duration=20.0, record=False, control=Control(HYBRID, gains)).overall
    late = run(cfg, road, duration=20.0, record=False, control=Control(HYBRID, gains, delay_steps=1)).overall
    assert late.SMA == pytest.approx(now.SMA, rel=0.05)  # the node graph's one-tick round trip


def test_bad_gains_file_names_the_field(tmp_path: Path) -> None:
    bad = tmp_path / "g.yaml"
    bad.write_text("c_sp: -1\nc_dp: 1\nc_sky1: 1\nc_sky2: 1\nc_grd: 1\n")
    with pytest.raises(ConfigError, match="c_sp"):
        load_gains(bad)
    bad.write_text("c_sp: 1\n")
    with pytest.raises(ConfigError, match="c_dp is missing"):
        load_gains(bad)


def test_simulate_reports_improvement_for_every_controller() -> None:
    for controller in ("skyhook", "groundhook", "hybrid", "clipped-optimal"):
        out = io.StringIO()
        with redirect_stdout(out):
            assert simulate.main(["--road", "C", "--controller", controller, "--json"]) == 0
        data = json.loads(out.getvalue())
        assert set(data["improvement_percent"]) == {"SMA", "TD", "SD", "MGD"}
        assert data["controller"] == controller


def test_tune_command_writes_front_gains_and_plots(tmp_path: Path) -> None:
    assert tune.main(["--out", str(tmp_path), "--population", "12", "--generations", "3", "--duration", "10",
                      "--check-seeds", "1", "--quiet"]) == 0
    for name in ("pareto.csv", "pareto.png", "gains.yaml", "psd.png", "time_response.png", "results.md"):
        assert (tmp_path / name).stat().st_size > 0
    gains = load_gains(tmp_path / "gains.yaml")
    assert gains.c_sky1 >= 0
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["constraints_met"] is True


def test_clipped_optimal_hand_computed_case() -> None:
    # per damper d, force = -(K_x x + K_v v + k_z z); the layout is [K_x (5), K_v (5), k_z]
    k = np.zeros(22)
    k[5 + 0] = 2000.0  # damper 0: skyhook-like force -2000 v_b
    k[11 + 10] = 1e5  # damper 1: force -1e5 z
    x, v, z = np.zeros(5), np.zeros(5), 0.004
    v[0], v[3], v[2] = 0.5, 0.1, -0.1  # body, axle, stator
    out = np.zeros(2)
    command_coefficients(CLIPPED_OPTIMAL, k, x, v, z, IDX, PASSIVE_C, C_MIN, C_MAX, out)
    v_sp, v_dp = 0.5 - 0.1, -0.1 - 0.1
    expected0 = min(max(-2000 * 0.5 * v_sp / (v_sp**2 + V_EPS**2), C_MIN[0]), C_MAX[0])  # opposes: c_min
    expected1 = min(max(-1e5 * z * v_dp / (v_dp**2 + V_EPS**2), C_MIN[1]), C_MAX[1])  # 2000 N s/m
    np.testing.assert_allclose(out, [expected0, expected1], rtol=1e-12)
    assert out[0] == C_MIN[0] and out[1] == pytest.approx(2000.0, rel=1e-4)
