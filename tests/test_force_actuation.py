"""Force actuation: damper slots as passive dampers beside ideal actuators, and the ideal
hybrid law (eq. 33's forces) that runs on them.

Oracles: the passive run (a zero actuator force changes nothing, to the last bit; a force
equal to c v converges to the damper at first order in dt), and the ideal hybrid's closed
loop written out by hand as a non-symmetric damping matrix, integrated in the frequency
domain (``test_oracle``'s path for the passive plant).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from iwm_core.control.law_ids import FORCE, HYBRID, HYBRID_IDEAL, SEMI_ACTIVE, actuation_of
from iwm_core.control.spec import Control
from iwm_core.errors import ConfigError
from iwm_core.physics.parameters import DvaParameters
from iwm_core.physics.plant import Plant, PlantConfig
from iwm_core.physics.roads import iso8608_profile
from iwm_core.sim.scenario import for_law
from iwm_core.sim.simulation import run, run_mixed

from .conftest import SPEED
from .test_oracle import eq20_matrices, oracle_rms

GAINS = (600.0, 900.0, 3000.0, 800.0, 500.0)  # c_sp, c_dp, c_sky1, c_sky2, c_grd (N s/m)


def _force_config(params: DvaParameters, srm: object = None) -> PlantConfig:
    return for_law(PlantConfig(params, srm, SPEED), "hybrid-ideal")  # type: ignore[arg-type]


def test_laws_name_their_actuation() -> None:
    assert actuation_of("hybrid-ideal") == actuation_of(HYBRID_IDEAL) == FORCE
    assert {actuation_of(n) for n in ("passive", "skyhook", "groundhook", "hybrid", "clipped-optimal")} == {SEMI_ACTIVE}


def test_zero_actuator_force_is_the_passive_run_to_the_last_bit(dva_table3: DvaParameters, srm: object) -> None:
    # hybrid-ideal with its passive dampers at the design's c_s, c_d and no virtual damper
    # commands zero force: the slot is c v + 0.0, the passive damper's force exactly
    road = iso8608_profile("C", 5 * SPEED, seed=3)
    passive = run(PlantConfig(dva_table3, srm, SPEED), road, duration=5.0)  # type: ignore[arg-type]
    cfg = _force_config(dva_table3, srm)
    ideal = run(cfg, road, duration=5.0,
                control=Control(HYBRID_IDEAL, (dva_table3.c_s, dva_table3.c_d, 0.0, 0.0, 0.0)))
    assert ideal.status == passive.status == 0
    np.testing.assert_array_equal(ideal.outputs, passive.outputs)
    assert ideal.forces is not None and passive.forces is not None
    np.testing.assert_array_equal(ideal.forces, passive.forces)


def _passive_by_force(params: DvaParameters, dt: float, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """The passive dampers' forces c v commanded as actuator forces from each step's start
    (held over the step), beside a passive run; outputs of both."""
    n_steps = int(round(duration / dt))
    heights = iso8608_profile("C", duration * SPEED, seed=5).sample(SPEED, dt, n_steps)
    semi = PlantConfig(params, None, SPEED, dt)
    passive = run(semi, heights, duration=duration).outputs
    plant = Plant(replace(semi, actuation=FORCE), initial_road_height=heights[0])
    c = plant.arrays.passive
    ends = plant.arrays.damper_ends
    out = np.zeros((n_steps, 4))
    for k in range(n_steps):
        v = plant.state[plant.arrays.inv_mass.size:]
        o = plant.step(heights[k], heights[k + 1], np.zeros_like(c), c * (v[ends[:, 0]] - v[ends[:, 1]]))
        out[k] = (o.sprung_mass_acceleration, o.tyre_deflection, o.suspension_deflection,
                  o.magnetic_gap_deformation)
    return out, passive


def test_a_force_equal_to_c_v_converges_to_the_passive_damper_at_first_order(dva: DvaParameters) -> None:
    # a force held over the step differs from the damper's continuous c v by O(dt)
    errors = []
    for dt in (1e-3, 2.5e-4):
        by_force, passive = _passive_by_force(dva, dt, 2.0)
        stride = int(round(1e-3 / dt))  # compare on the common 1 ms grid
        errors.append(np.max(np.abs(by_force[::stride] - passive[::stride]), axis=0) / np.max(np.abs(passive), axis=0))
    coarse, fine = errors
    assert np.all(coarse < 0.1), coarse  # close already at 1 kHz
    assert np.all(fine < coarse / 2.5), (coarse, fine)  # and 4x closer at 4 kHz (first order: 4x)


def ideal_hybrid_matrices(p: DvaParameters, gains: tuple[float, ...]) -> tuple[np.ndarray, ...]:
    """Eq. 20 by hand with the ideal hybrid's slot forces in place of the dampers,
    order [x_b, x_r, x_s, x_k1, x_w1]: F1 = c_sp (v_b - v_k1) + c_sky1 v_b - c_grd v_k1 pushes
    the body down and the axle up, F2 = c_dp (v_s - v_k1) + c_sky2 v_s + c_grd v_k1 the stator
    down and the axle up. A damping matrix no longer symmetric: the actuators inject power."""
    m, _, k, f, outputs = eq20_matrices(p)
    c_sp, c_dp, sky1, sky2, grd = gains
    c = np.array([
        [c_sp + sky1, 0, 0, -c_sp - grd, 0],
        [0, 0, 0, 0, 0],
        [0, 0, c_dp + sky2, -c_dp + grd, 0],
        [-c_sp - sky1, 0, -c_dp - sky2, c_sp + c_dp, 0],
        [0, 0, 0, 0, 0],
    ])
    return m, c, k, f, outputs


def test_ideal_hybrid_time_domain_matches_its_linear_oracle(dva_table3: DvaParameters) -> None:
    # radial force off: the closed loop is then linear and time-invariant but for the force's
    # 1 ms hold; 3 seeds x 300 s of C road, mean square over the seeds
    cfg = _force_config(dva_table3)
    seeds = (11, 12, 13)
    duration = 300.0
    n_steps = int(round(duration / cfg.dt))
    roads = np.stack([iso8608_profile("C", duration * SPEED, seed=s).sample(SPEED, cfg.dt, n_steps) for s in seeds])
    batch = run_mixed([cfg] * 3, roads, [0, 1, 2], duration=duration, controls=[Control(HYBRID_IDEAL, GAINS)] * 3)
    measured = np.sqrt(np.mean(batch.overall ** 2, axis=0))
    oracle = oracle_rms(ideal_hybrid_matrices(dva_table3, GAINS), "C", SPEED)
    spread = np.std(batch.overall, axis=0) / np.sqrt(len(seeds))  # the seeds' standard error
    assert np.all(np.abs(measured - oracle) < np.maximum(3 * spread, 0.05 * oracle)), (measured, oracle, spread)
    # and the law is not the passive design's: the oracle tells them apart by more than that
    passive = oracle_rms(eq20_matrices(dva_table3), "C", SPEED)
    assert np.all(np.abs(passive - oracle) > 0.05 * oracle), (passive, oracle)


def test_only_an_actuator_injects_power(dva_table3: DvaParameters, srm: object) -> None:
    road = iso8608_profile("C", 10 * SPEED, seed=4)
    semi = for_law(PlantConfig(dva_table3, srm, SPEED), "hybrid")  # type: ignore[arg-type]
    hybrid = run(semi, road, duration=10.0, control=Control(HYBRID, GAINS))
    ideal = run(_force_config(dva_table3, srm), road, duration=10.0, control=Control(HYBRID_IDEAL, GAINS))
    for r in (hybrid, ideal):
        assert r.forces is not None and r.velocities is not None and r.status == 0
    assert np.all(hybrid.forces * hybrid.velocities >= 0)  # type: ignore[operator]
    injecting = np.mean(ideal.forces * ideal.velocities < 0, axis=0)  # type: ignore[operator]
    assert np.all(injecting > 0.05), injecting


def test_a_law_on_slots_of_the_other_kind_is_refused(dva_table3: DvaParameters) -> None:
    road = iso8608_profile("C", 1 * SPEED, seed=1)
    semi = for_law(PlantConfig(dva_table3, None, SPEED), "hybrid")
    with pytest.raises(ConfigError, match="law hybrid-ideal commands force slots; the plant's actuation is semi-"):
        run(semi, road, duration=1.0, control=Control(HYBRID_IDEAL, GAINS))
    with pytest.raises(ConfigError, match="law hybrid commands semi-active slots; the plant's actuation is force"):
        run(_force_config(dva_table3), road, duration=1.0, control=Control(HYBRID, GAINS))
    plant = Plant(semi)
    with pytest.raises(ConfigError, match="forces commanded to semi-active dampers"):
        plant.step(0.0, 0.0, plant.arrays.passive, np.array([10.0, 0.0]))
    assert plant.steps == 0
    with pytest.raises(ConfigError, match="actuation = 'active'"):
        PlantConfig(dva_table3, None, SPEED, actuation="active")


def test_table5_runs_the_papers_setting_by_name_with_every_law() -> None:
    import io
    import json
    from contextlib import redirect_stdout

    from iwm_core.cli import table5

    out = io.StringIO()
    with redirect_stdout(out):
        assert table5.main(["--seeds", "2", "--duration", "30", "--json", "--quiet"]) == 0
    res = json.loads(out.getvalue())
    assert res["road"]["seeds"] == [1001, 1002] and res["design"] == "paper Table 3"
    laws = res["laws"]
    assert set(laws) == {"hybrid", "clipped-optimal", "hybrid-ideal"}
    assert laws["hybrid-ideal"]["gains_file"] == "gains_hybrid_ideal.yaml"
    # the shipped gains on two short roads: the ideal hybrid near the paper, the dissipative
    # hybrid at about three quarters (8 roads of 60 s: 0.958 and 0.740, the README's)
    ideal, hybrid = laws["hybrid-ideal"]["worst_ratio"], laws["hybrid"]["worst_ratio"]
    assert ideal > 0.8 and hybrid > 0.6 and ideal > hybrid + 0.1, (ideal, hybrid)
