"""The semi-active ceiling: its adjoint gradient, its discretisation against the kernel, and
the bound it is (no semi-active trajectory on the same road beats it)."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stdout

import numpy as np
import pytest

from iwm_core.cli import ceiling as ceiling_cli
from iwm_core.control import ceiling
from iwm_core.control.bounds import active_model
from iwm_core.control.gains import load_gains, make_control
from iwm_core.physics.parameters import DvaParameters
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import iso8608_profile
from iwm_core.physics.srm import SrmParameters
from iwm_core.sim.scenario import for_law
from iwm_core.sim.simulation import run

from .conftest import SPEED


def _model(params: DvaParameters, srm: SrmParameters, duration: float, dt: float, seed: int) -> ceiling.CeilingModel:
    heights = iso8608_profile("C", duration * SPEED, seed=seed).sample(SPEED, dt, int(round(duration / dt)))
    return ceiling.ceiling_model(active_model(params, srm, SPEED, "C"), heights, dt)


def test_the_adjoint_gradient_is_the_finite_difference(dva_table3: DvaParameters, srm: SrmParameters) -> None:
    model = _model(dva_table3, srm, 0.5, 1e-3, seed=2)
    n = model.steps
    coeff = np.random.default_rng(0).uniform(300.0, 3000.0, (n, 2))
    m = model.a.shape[0]
    states, outputs, out_grad, grad = np.zeros((n, m)), np.zeros((n, 4)), np.zeros((n, 4)), np.zeros((n, 2))
    weights = np.array([1.0, 3e5, 2e4, 1e9])  # any smooth objective: sum_i w_i mean(y_i^2)

    def value(c: np.ndarray) -> float:
        return float(weights @ ceiling.mean_squares(model, c))

    ceiling._forward(model.a, model.b, model.g, model.c, model.d, model.rel, model.road_velocity, coeff, states,
                     outputs)
    out_grad[:] = 2.0 * outputs * weights / n
    ceiling._backward(model.a, model.b, model.c, model.d, model.rel, coeff, states, out_grad, grad)
    for k, j in ((3, 0), (50, 1), (250, 0), (400, 1)):
        bump = np.zeros_like(coeff)
        bump[k, j] = 1e-2
        fd = (value(coeff + bump) - value(coeff - bump)) / 2e-2
        assert grad[k, j] == pytest.approx(fd, rel=1e-5, abs=1e-14)


def test_the_discretised_passive_plant_is_the_kernel_within_one_percent(dva_table3: DvaParameters,
                                                                       srm: SrmParameters) -> None:
    # linearised radial force, force sampled at the step's start every 0.25 ms: against the
    # kernel's RK4 of the nonlinear plant with the dampers' continuous c v, on the same road
    duration, dt = 5.0, 2.5e-4
    model = _model(dva_table3, srm, duration, dt, seed=6)
    passive = np.tile([dva_table3.c_s, dva_table3.c_d], (model.steps, 1))
    linear = np.sqrt(ceiling.mean_squares(model, passive))
    kernel = run(PlantConfig(dva_table3, srm, SPEED), iso8608_profile("C", duration * SPEED, seed=6),
                 duration=duration).overall.as_array()
    np.testing.assert_allclose(linear, kernel, rtol=0.01)


def test_no_semi_active_trajectory_beats_the_ceiling_on_its_road(dva_table3: DvaParameters,
                                                                srm: SrmParameters) -> None:
    duration, sub = 2.0, 2
    model = _model(dva_table3, srm, duration, 1e-3 / sub, seed=1)
    config = for_law(PlantConfig(dva_table3, srm, SPEED), "hybrid")
    road = iso8608_profile("C", duration * SPEED, seed=1)
    lo, hi = np.array(config.damper_limits.c_min), np.array(config.damper_limits.c_max)
    passive = np.tile([dva_table3.c_s, dva_table3.c_d], (model.steps, 1))
    target = ceiling.mean_squares(model, passive) * 0.7 ** 2  # 30 % better in every index

    def trajectory(law: str) -> np.ndarray:
        result = run(config, road, duration=duration, control=make_control(law, load_gains(), config))
        return np.repeat(result.coefficients, sub, axis=0)

    def objective(c: np.ndarray) -> float:
        return float(np.sum((ceiling.mean_squares(model, c) / target) ** ceiling.P_NORM) ** (1 / ceiling.P_NORM))

    best = ceiling.optimise_ceiling(model, trajectory("hybrid"), lo, hi, target, iterations=60)
    assert best.iterations > 10
    assert np.all(best.coefficients >= lo - 1e-9) and np.all(best.coefficients <= hi + 1e-9)
    assert best.objective == pytest.approx(objective(best.coefficients), rel=1e-9)
    rng = np.random.default_rng(3)
    others = {"hybrid": trajectory("hybrid"), "clipped-optimal": trajectory("clipped-optimal"),
              "skyhook": trajectory("skyhook"), "passive": passive, "soft": np.tile(lo, (model.steps, 1)),
              "hard": np.tile(hi, (model.steps, 1)), **{f"random {i}": rng.uniform(lo, hi, (model.steps, 2))
                                                         for i in range(3)}}
    for name, c in others.items():
        assert objective(c) > best.objective, name
    assert objective(others["hybrid"]) > 1.02 * best.objective  # it moved well beyond its start


def test_ceiling_command_reports_the_bound_beside_the_hybrid() -> None:
    out = io.StringIO()
    with redirect_stdout(out):
        assert ceiling_cli.main(["--duration", "1", "--iterations", "15", "--substeps", "1", "--json",
                                 "--quiet"]) == 0
    res = json.loads(out.getvalue())
    ratios = res["ratio_to_paper"]
    assert ratios["ceiling: the best trajectory"] > ratios["hybrid (shipped gains), as a trajectory"]
    assert set(res["improvement"]["ceiling: the best trajectory"]) == {"SMA", "TD", "SD", "MGD"}
