"""Cuckoo search: Mantegna's step, known optima, feasibility rule; the matching problem."""

from __future__ import annotations

import json
from math import gamma, pi, sin
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from iwm_core.cli import optimize
from iwm_core.errors import ConfigError
from iwm_core.optimize.cuckoo import CuckooSettings, better, cuckoo_search, levy_steps, mantegna_phi
from iwm_core.optimize.matching import VARIABLES, MatchingProblem
from iwm_core.physics.parameters import DvaParameters, read_flat_overrides
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import iso8608_profile
from iwm_core.physics.spectral import stationary_rms
from iwm_core.physics.srm import SrmParameters
from iwm_core.sim.simulation import run_batch

from .conftest import SPEED


def test_mantegna_phi_is_eq_28() -> None:
    beta = 1.5
    expected = (gamma(2.5) * sin(pi * 0.75) / (gamma(1.25) * 1.5 * 2 ** 0.25)) ** (1 / 1.5)
    assert mantegna_phi(beta) == pytest.approx(expected)
    assert mantegna_phi(1.5) == pytest.approx(0.6966, abs=1e-4)  # the value in Yang's code


def test_levy_steps_are_heavy_tailed_with_the_stable_index() -> None:
    steps = levy_steps(np.random.default_rng(0), (400_000,), 1.5)
    # Mantegna's steps follow a symmetric alpha-stable law with index beta: the tail
    # P(|L| > x) ~ x^-beta; fit the log-log slope of the empirical tail
    x = np.abs(steps)
    q = np.quantile(x, [0.99, 0.999])
    slope = np.log((1 - 0.999) / (1 - 0.99)) / np.log(q[1] / q[0])
    assert slope == pytest.approx(-1.5, abs=0.2)
    assert stats.kurtosis(steps) > 10  # far from Gaussian


def test_feasibility_rule() -> None:
    f_new, v_new = np.array([5.0, 1.0, 9.0, 2.0]), np.array([0.0, 0.3, 0.1, 0.0])
    f_old, v_old = np.array([6.0, 0.5, 1.0, 1.0]), np.array([0.0, 0.0, 0.2, 0.0])
    np.testing.assert_array_equal(better(f_new, v_new, f_old, v_old), [True, False, True, False])


def _sphere(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    centre = np.array([0.3, -1.2, 2.0])
    return np.sum((x - centre) ** 2, axis=1), np.zeros(len(x))


def _constrained(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # min x0 + x1 s.t. x0^2 + x1^2 >= 1 on [0, 2]^2: optimum on the arc, f = 1 at (1,0) or (0,1)
    return x[:, 0] + x[:, 1], np.maximum(1 - (x[:, 0] ** 2 + x[:, 1] ** 2), 0.0)


def test_finds_the_sphere_optimum_and_is_reproducible() -> None:
    settings = CuckooSettings(nests=25, iterations=150, alpha=0.05, step_scale="span", seed=3)
    lo, hi = np.full(3, -5.0), np.full(3, 5.0)
    a = cuckoo_search(_sphere, lo, hi, settings)
    b = cuckoo_search(_sphere, lo, hi, settings)
    np.testing.assert_allclose(a.best_x, [0.3, -1.2, 2.0], atol=0.02)
    np.testing.assert_array_equal(a.best_x, b.best_x)
    assert [g.best_objective for g in a.history] == sorted((g.best_objective for g in a.history), reverse=True)


def test_respects_the_constraint_and_reaches_its_boundary() -> None:
    r = cuckoo_search(_constrained, np.zeros(2), np.full(2, 2.0), CuckooSettings(nests=30, iterations=120, seed=1))
    assert r.best_violation == 0.0
    assert r.best_objective == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize(("field", "value"), [("nests", 2), ("pa", 1.5), ("beta", 2.5), ("alpha", 0.0)])
def test_bad_settings_name_the_field(field: str, value: float) -> None:
    with pytest.raises(ConfigError, match=field):
        CuckooSettings(**{field: value})


def test_small_search_improves_the_suspension_objective(dva: DvaParameters, srm: SrmParameters) -> None:
    problem = MatchingProblem(dva, srm, SPEED, 0.056)
    base = problem.evaluate(problem.x_of(dva)[None])
    assert base.objective[0] == pytest.approx(1.0)
    r = cuckoo_search(problem, problem.lower, problem.upper, CuckooSettings(nests=20, iterations=8, seed=2))
    assert r.best_violation == 0.0 and r.best_objective < 0.95  # Table 1 design scores 1
    rms = problem.evaluate(r.best_x[None]).rms[0]
    assert np.all(rms[:, [0, 1, 3]] < problem.baseline[:, [0, 1, 3]])  # SMA, TD, MGD down on B, C, D
    assert 3 * rms[:, 2].max() <= 0.056 + 1e-12  # stroke respected


def test_spectral_path_matches_long_time_domain_runs(dva: DvaParameters, srm: SrmParameters) -> None:
    # the fast exact path (radial force linearised) against the nonlinear plant, 2 x 300 s
    problem = MatchingProblem(dva, srm, SPEED, 0.056)
    xs = np.array([problem.x_of(dva), [14_000, 1800, 22_000, 700], [30_000, 3000, 80_000, 3000]])
    candidates = [problem.params_of(x) for x in xs]
    spectral = stationary_rms(candidates, srm, SPEED, "C")
    cfg = PlantConfig(dva, srm, SPEED)
    ms = np.mean([run_batch(cfg, candidates, iso8608_profile("C", 300 * SPEED, seed=s),
                            duration=300.0).overall ** 2 for s in (11, 12)], axis=0)
    np.testing.assert_allclose(np.sqrt(ms), spectral, rtol=0.05)


def test_time_evaluator_agrees_with_spectral_on_ranking(dva: DvaParameters, srm: SrmParameters) -> None:
    xs = np.array([[24_000, 2200, 50_000, 2000], [14_000, 1800, 22_000, 700], [36_000, 3900, 90_000, 3900]])
    spectral = MatchingProblem(dva, srm, SPEED, 0.056).evaluate(xs).objective
    timed = MatchingProblem(dva, srm, SPEED, 0.056, evaluator="time").evaluate(xs).objective
    assert list(np.argsort(spectral)) == list(np.argsort(timed))
    np.testing.assert_allclose(timed, spectral, rtol=0.08)


def test_optimize_command_writes_its_outputs(tmp_path: Path) -> None:
    assert optimize.main(["--out", str(tmp_path), "--nests", "12", "--iterations", "4", "--quiet"]) == 0
    for name in ("convergence.csv", "convergence.png", "best_params.yaml", "results.md", "results.json"):
        assert (tmp_path / name).stat().st_size > 0
    best = read_flat_overrides(tmp_path / "best_params.yaml")
    assert set(best) == set(VARIABLES)
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["objective"] < 1.0 and data["differential_evolution"]["evaluations"] > 0
    assert len((tmp_path / "convergence.csv").read_text().splitlines()) == 4 + 2


def test_optimize_on_a_local_cluster_writes_what_it_writes_in_process(tmp_path: Path) -> None:
    # the time evaluator on two worker processes: the same search and outputs as in process,
    # and the paper's design scored after the cluster closed (that once raised TypeError)
    common = ["--evaluator", "time", "--nests", "4", "--iterations", "1", "--no-compare", "--quiet"]
    assert optimize.main(["--out", str(tmp_path / "serial"), *common]) == 0
    assert optimize.main(["--out", str(tmp_path / "cluster"), *common, "--workers", "2"]) == 0
    for name in ("best_params.yaml", "convergence.csv"):
        assert (tmp_path / "cluster" / name).read_bytes() == (tmp_path / "serial" / name).read_bytes()


def test_optimize_refuses_bad_settings(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert optimize.main(["--out", str(tmp_path), "--pa", "3"]) == 2
    assert "pa" in capsys.readouterr().err


def test_reference_step_variant_finds_the_sphere_optimum() -> None:
    settings = CuckooSettings(nests=25, iterations=150, alpha=1.0, step_scale="best", seed=3)
    r = cuckoo_search(_sphere, np.full(3, -5.0), np.full(3, 5.0), settings)
    np.testing.assert_allclose(r.best_x, [0.3, -1.2, 2.0], atol=0.02)
    with pytest.raises(ConfigError, match="step_scale"):
        CuckooSettings(step_scale="huge")
