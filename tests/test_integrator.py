"""The fixed-step integrator: convergence, one step for node, run and batch, fail-safes."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from iwm_core.errors import ConfigError, SimulationError
from iwm_core.physics import kernel
from iwm_core.physics.parameters import DvaParameters
from iwm_core.physics.plant import DamperLimits, Plant, PlantConfig
from iwm_core.physics.roads import PAPER_DRIVE, drive_profile, iso8608_profile
from iwm_core.physics.srm import SrmParameters
from iwm_core.sim.simulation import run, run_batch, segments_for

from .conftest import SPEED


def test_halving_the_step_changes_every_rms_by_well_under_one_percent(
        dva: DvaParameters, srm: SrmParameters) -> None:
    road = drive_profile(PAPER_DRIVE, SPEED, seed=1)
    results = []
    for dt in (1e-3, 5e-4):
        cfg = PlantConfig(dva, srm, SPEED, dt=dt)
        results.append(run(cfg, road, duration=30.0, segments=segments_for(PAPER_DRIVE, dt),
                           record=False))
    for coarse, fine in zip(results[0].segment_rms, results[1].segment_rms):
        np.testing.assert_allclose(coarse.as_array(), fine.as_array(), rtol=0.003)


def test_plant_step_is_the_run_loops_step(dva: DvaParameters, srm: SrmParameters) -> None:
    cfg = PlantConfig(dva, srm, SPEED)
    road = iso8608_profile("C", 40.0, seed=2).sample(SPEED, cfg.dt, 2000)
    whole = run(cfg, road, duration=2.0)
    plant = Plant(cfg, initial_road_height=road[0])
    stepped = np.array([[o.sprung_mass_acceleration, o.tyre_deflection, o.suspension_deflection,
                         o.magnetic_gap_deformation]
                        for o in (plant.step(road[k], road[k + 1], cfg.model.damper_coefficients)
                                  for k in range(2000))])
    np.testing.assert_array_equal(stepped, whole.outputs)


def test_batch_rows_equal_single_runs(dva: DvaParameters, srm: SrmParameters) -> None:
    cfg = PlantConfig(dva, srm, SPEED)
    road = drive_profile(PAPER_DRIVE, SPEED, seed=3)
    segs = segments_for(PAPER_DRIVE, cfg.dt)
    candidates = [replace(dva, c_s=c) for c in (1200.0, 2200.0, 3200.0)]
    batch = run_batch(cfg, candidates, road, duration=30.0, segments=segs)
    for i, p in enumerate(candidates):
        single = run(replace(cfg, params=p), road, duration=30.0, segments=segs, record=False)
        np.testing.assert_array_equal(batch.segment_rms[i],
                                      np.array([r.as_array() for r in single.segment_rms]))


def test_radial_force_raises_gap_deformation(dva: DvaParameters, srm: SrmParameters) -> None:
    road = iso8608_profile("C", 200.0, seed=5)
    on = run(PlantConfig(dva, srm, SPEED), road, duration=10.0, record=False).overall
    off = run(PlantConfig(dva, None, SPEED), road, duration=10.0, record=False).overall
    assert 1.05 < on.MGD / off.MGD < 1.30  # the paper's MGD sits 10-15 % above the linear model
    assert on.SMA == pytest.approx(off.SMA, rel=0.01)


def test_closing_gap_stops_the_run_and_keeps_what_was_recorded(
        dva: DvaParameters, srm: SrmParameters) -> None:
    weak_bearing = replace(dva, k_b=3e5, k_d=1e4)  # a soft rotor suspension on a rough road
    weak_motor = replace(srm, stiffness_margin=0.99, i_ref=2.0)
    road = iso8608_profile("F", 200.0, seed=1)
    result = run(PlantConfig(weak_bearing, weak_motor, SPEED), road, duration=10.0)
    assert result.status == kernel.GAP_CLOSED
    assert result.failure_time is not None and 0 < result.failure_time < 10
    assert result.outputs.shape[0] == result.steps_done
    assert np.all(np.isfinite(result.outputs))
    assert not np.isfinite(result.overall.SMA)


def test_plant_step_refuses_a_closed_gap_and_keeps_its_state(dva: DvaParameters, srm: SrmParameters) -> None:
    plant = Plant(PlantConfig(dva, srm, SPEED))
    plant.state[1] = 2 * srm.l_g  # rotor pushed through the gap
    before = plant.state.copy()
    with pytest.raises(SimulationError, match="air gap closed"):
        plant.step(0.0, 0.0, np.array([2200.0, 2000.0]))
    np.testing.assert_array_equal(plant.state, before)
    assert plant.steps == 0


def test_commanded_coefficients_are_clipped_to_the_damper_range(dva: DvaParameters) -> None:
    limits = DamperLimits(c_min=(500.0, 300.0), c_max=(4000.0, 3000.0), f_max=(np.inf, np.inf))
    road = np.linspace(0, 0.01, 11)
    cfg = PlantConfig(replace(dva, c_s=1e9, c_d=1e-9), None, SPEED, limits=limits)
    result = run(cfg, road, duration=0.01)
    np.testing.assert_array_equal(result.coefficients, np.tile([4000.0, 300.0], (10, 1)))
    plant = Plant(cfg)
    plant.step(0.0, 0.001, np.array([1e9, -5.0]))  # the node's path clips the same way
    reference = Plant(cfg)
    reference.step(0.0, 0.001, np.array([4000.0, 300.0]))
    np.testing.assert_array_equal(plant.state, reference.state)


def test_too_long_a_step_is_refused(dva: DvaParameters) -> None:
    with pytest.raises(ConfigError, match="too long for the fastest mode"):
        Plant(PlantConfig(dva, None, SPEED, dt=5e-3))


@pytest.mark.parametrize("model", ["traditional", "dva"])
def test_a_batchs_step_rates_are_each_plants_own_eigenvalues(model: str, srm: SrmParameters) -> None:
    # a study checks its runs' step in one eigenvalue call (fastest_rates); each rate is the
    # spectral radius of that plant's own linearised matrix, built from its model's K (the SRM's
    # peak negative stiffness between rotor and stator) and damper incidence
    from iwm_core.physics.parameters import apply_overrides, default_parameters
    from iwm_core.physics.plant import KernelArrays, fastest_rates

    base = default_parameters(model)
    rng = np.random.default_rng(7)
    configs = [PlantConfig(apply_overrides(base, {"k_s": base.k_s * f, "c_s": base.c_s * g}),
                           srm if model == "dva" else None, SPEED, limits=DamperLimits((300.0,) * len(limits),
                                                                                      limits, (1e9,) * len(limits)))
               for f, g in rng.uniform(0.3, 3.0, (12, 2))
               for limits in [(5000.0,) if model == "traditional" else (5000.0, float("inf"))]]
    arrays = [KernelArrays.from_config(c, check=False) for c in configs]
    rates = fastest_rates(arrays, configs[0].model)
    for config, a, rate in zip(configs, arrays, rates):
        m, n = config.model, config.model.n_dof
        c_hi = np.where(np.isfinite(a.c_max), a.c_max, a.passive)
        peak = a.stiffness_summary.peak if a.stiffness_summary is not None else 0.0
        matrix = np.zeros((2 * n, 2 * n))
        matrix[:n, n:] = np.eye(n)
        matrix[n:, :n] = -a.inv_mass[:, None] * m.stiffness_matrix(extra_rotor_stator=-peak)
        matrix[n:, n:] = -a.inv_mass[:, None] * ((m.damper_incidence.T * c_hi) @ m.damper_incidence)
        assert rate == pytest.approx(np.abs(np.linalg.eigvals(matrix)).max(), rel=1e-12)


def test_a_batch_with_one_step_too_long_is_refused_naming_the_run(dva: DvaParameters) -> None:
    configs = [PlantConfig(dva, None, SPEED, dt=2e-3), PlantConfig(replace(dva, k_t=dva.k_t * 1e3), None, SPEED,
                                                                   dt=2e-3)]
    road = iso8608_profile("C", 20.0, seed=1)
    with pytest.raises(ConfigError, match=r"too long for the fastest mode of this parameter set \(run 2 of 2\)"):
        from iwm_core.sim.simulation import run_mixed
        run_mixed(configs, road.sample(SPEED, 2e-3, 100)[None, :], [0, 0], duration=0.2)


def _energy(p: DvaParameters, state: np.ndarray) -> float:
    x, v = state[:5], state[5:]
    m = np.array([p.m_b, p.m_r, p.m_s, p.m_k1, p.m_w1])
    from iwm_core.physics.models import build_model

    k = build_model(p).stiffness_matrix()
    return float(0.5 * v @ (m * v) + 0.5 * x @ k @ x)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), c_sp=st.floats(0.0, 6000.0), c_dp=st.floats(0.0, 4000.0))
def test_free_motion_never_gains_energy(dva: DvaParameters, seed: int, c_sp: float, c_dp: float) -> None:
    # road at rest, radial force off: the dampers can only take energy out (an oracle
    # independent of the force bookkeeping in the kernel)
    plant = Plant(PlantConfig(dva, None, SPEED))
    rng = np.random.default_rng(seed)
    plant.state[:] = rng.normal(0, 1e-3, 10)
    plant.state[5:] *= 100
    energies = [_energy(dva, plant.state)]
    for _ in range(300):
        plant.step(0.0, 0.0, np.array([c_sp, c_dp]))
        energies.append(_energy(dva, plant.state))
    assert np.all(np.diff(energies) <= 1e-9 * energies[0])


def test_a_mixed_batch_gives_each_run_what_it_gives_alone() -> None:
    # one batch of three runs, each its own speed, road, seed, design and law: each equal to
    # its own run to the last bit (the kernel advances candidates independently)
    from iwm_core.control.gains import load_gains, make_control
    from iwm_core.sim.scenario import Scenario, build_scenario, with_damper_limits
    from iwm_core.sim.simulation import run_mixed

    cases = [("A", 40.0, 1, "passive", 1500.0), ("C", 80.0, 2, "hybrid", 1680.0), ("C", 60.0, 2, "skyhook", 1200.0)]
    configs, roads, controls, alone = [], [], [], []
    for road, speed, seed, law, c_s in cases:
        built = build_scenario(Scenario(model="dva", road=road, speed_kmh=speed, duration=2.0, seed=seed))
        base = built.config if law == "passive" else with_damper_limits(built.config)
        config = replace(base, params=replace(base.params, c_s=c_s))
        control = make_control(law, load_gains(), config)
        configs.append(config)
        controls.append(control)
        roads.append(built.road.sample(config.speed, config.dt, 2000))
        alone.append(run(config, built.road, duration=2.0, control=control, record=False))
    batch = run_mixed(configs, np.stack(roads), [0, 1, 2], duration=2.0, controls=controls)
    for i, single in enumerate(alone):
        np.testing.assert_array_equal(batch.overall[i], single.overall.as_array())
    with pytest.raises(ConfigError, match="one of the 3 roads"):
        run_mixed(configs, np.stack(roads), [0, 1, 3], duration=2.0, controls=controls)
    with pytest.raises(ConfigError, match="one motor"):
        run_mixed([configs[0], replace(configs[1], srm=None)], np.stack(roads), [0, 1], duration=2.0)



def test_a_run_does_not_depend_on_its_block_of_lanes() -> None:
    # the kernel's blocks are a layout, not a model: any block size (1, uneven, all in one)
    # gives every run the same bits, with laws mixed in a block, a delayed state and a run
    # that fails part-way (its road turns NaN) beside runs that go on
    from iwm_core.control.gains import load_gains, make_control
    from iwm_core.physics.plant import KernelArrays
    from iwm_core.sim.scenario import Scenario, build_scenario, with_damper_limits
    from iwm_core.sim.simulation import Segment, _execute

    built = build_scenario(Scenario(model="dva", road="D", speed_kmh=80.0, duration=1.0, seed=4))
    limited = with_damper_limits(built.config)
    laws = ["passive", "hybrid", "skyhook", "groundhook", "hybrid", "hybrid", "skyhook"]
    configs = [built.config if law == "passive" else replace(limited, params=replace(limited.params, c_s=c))
               for law, c in zip(laws, np.linspace(900.0, 3000.0, len(laws)))]
    controls = [replace(make_control(law, load_gains(), c), delay_steps=2) for law, c in zip(laws, configs)]
    road = built.road.sample(limited.speed, limited.dt, 1000)
    broken = road.copy()
    broken[600:] = np.nan
    roads, road_of = np.stack([road, broken]), np.array([0, 0, 1, 0, 0, 1, 0])
    arrays = [KernelArrays.from_config(c) for c in configs]
    segments = (Segment("a", 0, 300), Segment("b", 300, 1000))
    results = [_execute(arrays, roads, road_of, limited.dt, segments, controls, True, block)
               for block in (1, 3, 7, 64)]
    assert list(results[0][2]) == [kernel.OK, kernel.OK, kernel.NOT_FINITE, kernel.OK, kernel.OK,
                                   kernel.NOT_FINITE, kernel.OK]
    assert list(results[0][3]) == [1000, 1000, 600, 1000, 1000, 600, 1000]  # a failed step counts
    for other in results[1:]:
        for mine, theirs in zip(results[0], other):
            np.testing.assert_array_equal(theirs, mine)
