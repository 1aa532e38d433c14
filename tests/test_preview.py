"""The preview law: its design two ways, its bound, the sensor, and the kernel's late steps and damper lag."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from iwm_core import paper
from iwm_core.control.bounds import active_model
from iwm_core.control.gains import PreviewWeights, load_gains, make_control, preview_control, tuned_preview
from iwm_core.control.law_ids import CLIPPED_OPTIMAL, HYBRID
from iwm_core.control.preview import (
    augmented_preview_gains,
    feedforward,
    height_weights,
    prediction,
    preview_gains,
    preview_rms,
    sampled_model,
)
from iwm_core.control.spec import Control
from iwm_core.errors import ConfigError
from iwm_core.optimize.tuning import rule_score
from iwm_core.physics.parameters import apply_overrides, default_parameters
from iwm_core.physics.plant import DamperLimits, Plant, PlantConfig
from iwm_core.physics.preview_sensor import PreviewSensor, sensed_heights
from iwm_core.physics.roads import iso8608_profile
from iwm_core.physics.srm import load_srm_parameters
from iwm_core.sim.scenario import with_damper_limits
from iwm_core.sim.simulation import run_mixed

SPEED = 60 / 3.6
RHO, R = (0.5, 0.5, 1.0), 1e-2


@pytest.fixture(scope="module")
def table3() -> PlantConfig:
    return with_damper_limits(PlantConfig(apply_overrides(default_parameters("dva"), paper.TABLE3),
                                          load_srm_parameters(), SPEED))


@pytest.fixture(scope="module")
def sampled(table3: PlantConfig):  # type: ignore[no-untyped-def]
    model = active_model(table3.params, table3.srm, SPEED)
    return model, sampled_model(model, table3.dt), model.rms(model.passive_gain()[None])[0]


def test_riccati_preview_gains_equal_the_augmented_state_solution(sampled) -> None:  # type: ignore[no-untyped-def]
    _, sm, passive = sampled
    k, kw = preview_gains(sm, RHO, R, passive, 40)
    k_aug, kw_aug = augmented_preview_gains(sm, RHO, R, passive, 40)
    assert np.max(np.abs(k - k_aug)) <= 1e-9 * np.max(np.abs(k))
    assert np.max(np.abs(kw - kw_aug)) <= 1e-9 * np.max(np.abs(kw))
    # and so the bound computed from either
    assert np.allclose(preview_rms(sm, k, kw), preview_rms(sm, k_aug, kw_aug), rtol=1e-9, atol=0)


def test_the_sampled_lqr_without_preview_is_the_continuous_one(sampled) -> None:  # type: ignore[no-untyped-def]
    model, sm, passive = sampled
    continuous = model.rms(model.lqr(RHO[0], RHO[1], RHO[2], R, passive)[None])[0]
    k, kw = preview_gains(sm, RHO, R, passive, 0)
    assert np.allclose(preview_rms(sm, k, kw), continuous, rtol=0.03)
    # the passive dampers through the same sampled evaluation: the continuous passive RMS within 2 %
    assert np.allclose(preview_rms(sm, -model.passive_gain(), kw), passive, rtol=0.02)


def test_preview_lowers_the_bound_and_saturates(sampled) -> None:  # type: ignore[no-untyped-def]
    _, sm, passive = sampled
    cost = []
    for n in (0, 50, 200, 400):
        k, kw = preview_gains(sm, RHO, R, passive, n)
        rms = preview_rms(sm, k, kw)
        cost.append(float(np.sum(np.array([1.0, *RHO]) * (rms / passive) ** 2)))
    assert cost[0] > cost[1] > cost[2] >= cost[3]
    assert cost[2] - cost[3] < 0.05 * (cost[0] - cost[2])  # the road 0.2 s ahead tells most of what there is


def test_height_weights_are_the_velocity_preview_on_heights() -> None:
    rng = np.random.default_rng(3)
    kw, z, dt = rng.normal(size=(30, 2)), rng.normal(size=31), 1e-3
    on_velocity = kw.T @ (np.diff(z) / dt)
    assert np.allclose(height_weights(kw, dt) @ z, on_velocity, rtol=1e-12, atol=1e-9)
    run = feedforward(np.concatenate([z, np.full(5, z[-1])]), height_weights(kw, dt), 4)
    assert np.allclose(run[0, :2], on_velocity) and np.array_equal(run[:, 2], z[:5])


def test_prediction_is_the_plants_step() -> None:
    # no radial force and no damping force: the sampled linear model is the plant itself, so one
    # predicted step equals the plant's RK4 step (at 10 us, RK4's error is ~1e-9 of the motion)
    params = apply_overrides(default_parameters("dva"), paper.TABLE3)
    config = PlantConfig(params, None, SPEED, dt=1e-5, limits=DamperLimits((0.0, 0.0), (0.0, 0.0), (1e9, 1e9)))
    sm = sampled_model(active_model(params, None, SPEED), config.dt)
    n = len(build := config.model.bodies)
    block = prediction(params, sm).reshape(2 * n, 2 * n + 2 + 2)
    plant = Plant(config)
    rng = np.random.default_rng(1)
    plant.state[:] = np.concatenate([rng.normal(scale=1e-3, size=n), rng.normal(scale=1e-1, size=n)])
    state = plant.state.copy()
    plant.step(0.0010, 0.0011, np.zeros(2))
    predicted = block @ np.concatenate([state, [0.0, 0.0], [0.0010, 0.0011]])
    assert len(build) == 5
    assert np.allclose(predicted, plant.state, rtol=1e-8, atol=1e-12)


def test_sensor_heights() -> None:
    road = np.sin(np.arange(1000) * 0.01)
    exact = sensed_heights(road, PreviewSensor(preview_m=1.0), SPEED, 1e-3, 50)
    assert np.array_equal(exact[:1000], road) and np.all(exact[1000:] == road[-1])
    shifted = sensed_heights(road, PreviewSensor(offset_m=3 * SPEED * 1e-3), SPEED, 1e-3, 0)
    assert np.allclose(shifted[:990], road[3:993], atol=1e-12)  # the road 3 steps on, placed here
    coarse = sensed_heights(road, PreviewSensor(spacing_steps=10), SPEED, 1e-3, 0)
    assert np.array_equal(coarse[::10], road[::10])
    assert np.allclose(coarse[:990], road[:990], atol=1.3e-3)  # linear between points: h^2 max|f''| / 8
    noisy = sensed_heights(np.zeros(100_001), PreviewSensor(noise_m=1e-3, seed=4), SPEED, 1e-3, 0)
    assert abs(np.std(noisy) - 1e-3) < 2e-5
    for bad in ({"preview_m": -1.0}, {"noise_m": np.nan}, {"spacing_steps": 0}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            PreviewSensor(**bad)  # type: ignore[arg-type]


def _c_roads(config: PlantConfig, seeds: tuple[int, ...], duration: float) -> np.ndarray:
    n = int(round(duration / config.dt))
    return np.stack([iso8608_profile("C", duration * SPEED, seed=s).sample(SPEED, config.dt, n) for s in seeds])


def _rms(config: PlantConfig, roads: np.ndarray, control: Control, duration: float) -> np.ndarray:
    batch = run_mixed([config] * len(roads), roads, list(range(len(roads))), duration=duration,
                      controls=[control] * len(roads))
    return np.sqrt(np.mean(batch.overall ** 2, axis=0))


def test_every_step_late_is_a_one_step_delay(table3: PlantConfig) -> None:
    roads = _c_roads(table3, (7,), 3.0)
    hybrid = make_control("hybrid", load_gains(), table3)
    late = _rms(table3, roads, replace(hybrid, late_share=1.0), 3.0)
    assert np.array_equal(late, _rms(table3, roads, replace(hybrid, delay_steps=1), 3.0))
    assert not np.array_equal(late, _rms(table3, roads, hybrid, 3.0))


def test_a_late_full_state_command_is_covered_by_its_prediction(table3: PlantConfig) -> None:
    roads = _c_roads(table3, (11, 12), 10.0)
    clipped = make_control("clipped-optimal", load_gains(), table3)
    fresh = _rms(table3, roads, clipped, 10.0)
    predicted = _rms(table3, roads, replace(clipped, late_share=0.05, late_seed=2), 10.0)
    n_state = 2 * (2 * 5 + 1)
    stale = _rms(table3, roads, Control(CLIPPED_OPTIMAL, clipped.gains[:n_state] + (0.0,) * (len(clipped.gains)
                                                                                         - n_state)), 10.0)
    assert np.allclose(stale, fresh)  # without late steps the prediction is never applied
    held = _rms(table3, roads, replace(clipped, law=HYBRID, gains=load_gains().vector(), late_share=0.05,
                                       late_seed=2), 10.0)
    assert np.all(np.isfinite(held))
    # 5 % of steps late: the prediction keeps MGD within 1 % of the fresh run
    assert abs(predicted[3] / fresh[3] - 1) < 0.01


def test_damper_lag(table3: PlantConfig) -> None:
    roads = _c_roads(table3, (5,), 5.0)
    hybrid = make_control("hybrid", load_gains(), table3)
    ideal = _rms(table3, roads, hybrid, 5.0)
    assert np.allclose(_rms(replace(table3, damper_lag_s=1e-9), roads, hybrid, 5.0), ideal, rtol=1e-9)
    lagged = _rms(replace(table3, damper_lag_s=0.01), roads, hybrid, 5.0)
    assert np.all(np.isfinite(lagged)) and not np.allclose(lagged, ideal, rtol=1e-3)
    passive = Control()
    assert np.array_equal(_rms(replace(table3, damper_lag_s=0.01), roads, passive, 5.0),
                          _rms(table3, roads, passive, 5.0))  # constant commands: nothing to lag
    with pytest.raises(ConfigError, match="damper_lag_s"):
        replace(table3, damper_lag_s=-1.0)


def test_preview_law_beats_every_law_without_preview(table3: PlantConfig) -> None:
    roads = _c_roads(table3, (21, 22), 10.0)
    passive = _rms(table3, roads, Control(), 10.0)
    shipped = load_gains()

    def worst(control: Control) -> float:
        return float(rule_score(100 * (1 - _rms(table3, roads, control, 10.0) / passive)[None], "closest")[0])

    preview = worst(preview_control(table3, shipped.preview))
    assert preview > 1.0
    assert preview > worst(make_control("clipped-optimal", shipped, table3)) + 0.2
    none = worst(preview_control(table3, replace(shipped.preview, preview_s=0.0)))
    assert preview > none + 0.2
    noisy = worst(preview_control(table3, shipped.preview, PreviewSensor(preview_m=0.5 * SPEED, noise_m=1e-3)))
    assert preview - noisy < 0.1


def test_preview_weights_refuse_bad_values() -> None:
    with pytest.raises(ConfigError, match="preview_s"):
        PreviewWeights(preview_s=5.0)
    with pytest.raises(ConfigError, match="preview_r"):
        PreviewWeights(r=0.0)


def test_the_controllers_window_of_the_sensed_road() -> None:
    from iwm_core.loop.road_ahead import AheadBuffer

    dt_ns = 1_000_000
    buffer = AheadBuffer(dt_ns, keep_steps=10)
    heights, whole = buffer.window(0, 3)
    assert not whole and list(heights) == [0.0, 0.0, 0.0]  # nothing sensed yet
    assert buffer.add(np.arange(0, 5, dtype=np.int64) * dt_ns, np.arange(5.0))
    assert buffer.add(np.arange(3, 8, dtype=np.int64) * dt_ns, np.arange(3.0, 8.0))  # overlapping: the new part
    heights, whole = buffer.window(2, 4)
    assert whole and list(heights) == [2.0, 3.0, 4.0, 5.0]
    heights, whole = buffer.window(6, 4)
    assert not whole and list(heights) == [6.0, 7.0, 7.0, 7.0]  # past the sensed: the last height held
    assert not buffer.add(np.arange(20, 22, dtype=np.int64) * dt_ns, np.zeros(2))  # a gap
    assert not buffer.add(np.array([8 * dt_ns + 1]), np.zeros(1))  # off the grid
    assert not buffer.add(np.array([8 * dt_ns]), np.array([np.nan]))
    assert buffer.refused == 3
    for k in range(8, 60):
        assert buffer.add(np.array([k * dt_ns]), np.array([float(k)]))
    assert list(buffer.window(55, 3)[0]) == [55.0, 56.0, 57.0] and buffer.first > 0  # passed road dropped


def test_the_tuned_schedule_and_the_shipped_weights_agree(tmp_path) -> None:  # type: ignore[no-untyped-def]
    shipped = load_gains().preview
    weights, tuned = tuned_preview(shipped.preview_s)
    assert tuned and weights == shipped  # config/gains.yaml's preview_* are the schedule's entry at its preview
    lagged, tuned = tuned_preview(0.5, 0.01)
    assert tuned and lagged != shipped and lagged.r > shipped.r  # a lagged damper is asked for less
    fallback, tuned = tuned_preview(0.123)
    assert not tuned and fallback == replace(shipped, preview_s=0.123)
    own = tmp_path / "schedule.yaml"
    own.write_text("tuned:\n  - {preview_s: 0.2, lag_s: 0, rho_td: 1, rho_sd: 2, rho_mgd: 3, r: 4}\n")
    assert tuned_preview(0.2, path=own) == (PreviewWeights(1.0, 2.0, 3.0, 4.0, 0.2), True)
