"""The full car (issue 36) against its oracles.

- a symmetric car (a = b, four equal corners, one road under all four wheels) moves in heave
  alone, each corner equal to the quarter car of a quarter of its mass (1e-9);
- the assembly against the textbook full-car stiffness written out by hand;
- the time-domain run against the frequency-domain response of the same linear car (1 %);
- the tracks' coherence and PSD against the model's, the rear wheels a wheelbase behind.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from iwm_core import paper
from iwm_core.control.gains import load_gains, make_control
from iwm_core.errors import ConfigError
from iwm_core.physics.car import CarGeometry, full_car_mechanism, quarter_mechanism
from iwm_core.physics.car_spectral import car_state_space, stationary_car_rms, stationary_comfort
from iwm_core.physics.models import build_model
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import DriveSegment, displacement_psd, iso8608_profile
from iwm_core.physics.tracks import coherence, drive_tracks, track_pair
from iwm_core.sim.car_simulation import CarConfig, _output_rows, car_output_names, run_car, run_car_inputs
from iwm_core.sim.scenario import Scenario, build_scenario, for_law, plant_and_limits
from iwm_core.sim.simulation import run

SPEED = 60.0 / 3.6


def _corner(radial: bool = True, road: str = "C", duration: float = 4.0) -> tuple[PlantConfig, object]:
    built = build_scenario(Scenario(road=road, duration=duration, radial_force=radial), dict(paper.TABLE3))
    return built.config, built.road


@pytest.mark.parametrize("law", ["passive", "hybrid", "skyhook", "modal-skyhook"])
def test_symmetric_car_is_four_quarter_cars(law: str) -> None:
    config, road = _corner()
    # in heave alone the modal skyhook asks each suspension damper c_sp v_sp + c_sky1 v_b: the
    # hybrid's suspension branch without its groundhook term, so both run with c_grd = 0
    quarter_law = "hybrid" if law == "modal-skyhook" else law
    corner = for_law(config, quarter_law)
    control = make_control(quarter_law, load_gains(), corner)
    gains = control.gains if law != "modal-skyhook" else (*control.gains[:4], 0.0)
    control = replace(control, gains=gains)
    quarter = run(corner, road, duration=4.0, control=control)
    geometry = CarGeometry(mass=4 * corner.params.m_b, a=1.35, b=1.35)
    z = road.sample(corner.speed, corner.dt, 4000)
    car = run_car_inputs(CarConfig.uniform(geometry, corner), np.tile(z, (4, 1)), law=law, gains=gains)
    assert car.status == 0 and car.steps_done == 4000
    scale = np.max(np.abs(quarter.outputs), axis=0)
    for c in range(4):
        np.testing.assert_allclose(car.outputs[:, 4 * c:4 * c + 4] / scale, quarter.outputs / scale, rtol=0,
                                   atol=1e-9)
    assert np.all(car.signal("pitch_acc") == 0.0) and np.all(car.signal("roll_acc") == 0.0)


def test_quarter_mechanism_is_the_lumped_model() -> None:
    model = build_model(_corner()[0].params)
    mech = quarter_mechanism(model)
    np.testing.assert_array_equal(mech.stiffness_matrix(-1e5), model.stiffness_matrix(-1e5))
    np.testing.assert_array_equal(mech.road_matrix()[:, 0], model.road_force_vector())
    np.testing.assert_array_equal(mech.damper_rows, model.damper_incidence)


def test_full_car_stiffness_against_the_textbook_body_block() -> None:
    # the body's 3 x 3 block and its coupling to corner fl's axle, written out as the textbook
    # 7-DOF car gives them (Jazar, Vehicle Dynamics, ch. 14): sum k, sum k x, sum k x^2, sum k y^2
    config = _corner()[0]
    g = CarGeometry(a=1.1, b=1.6, track=1.5)
    mech = full_car_mechanism(g, [config.model] * 4)
    k = config.params.k_s
    x = np.array([g.a, g.a, -g.b, -g.b])
    y = np.array([g.track / 2, -g.track / 2, g.track / 2, -g.track / 2])
    body = np.array([[4 * k, k * x.sum(), k * y.sum()],
                     [k * x.sum(), k * (x * x).sum(), k * (x * y).sum()],
                     [k * y.sum(), k * (x * y).sum(), k * (y * y).sum()]])
    stiffness = mech.stiffness_matrix()
    np.testing.assert_allclose(stiffness[:3, :3], body, rtol=1e-12, atol=1e-9 * k)
    axle = mech.coordinates.index("fl.axle")
    np.testing.assert_allclose(stiffness[:3, axle], [-k, -k * g.a, -k * g.track / 2], rtol=1e-12)
    assert mech.n_dof == 19 and len(mech.damper_names) == 8
    np.testing.assert_array_equal(mech.inertia[:3], [g.mass, g.pitch_inertia, g.roll_inertia])


def test_time_domain_car_matches_the_frequency_domain_within_1_percent() -> None:
    config, _ = plant_and_limits(Scenario(road="C", radial_force=False), dict(paper.TABLE3))
    geometry = CarGeometry()
    car = CarConfig.uniform(geometry, config)
    a, b, c, d = car_state_space(car.mechanism, *_output_rows(car.mechanism, geometry))
    oracle = stationary_car_rms(a, b, c, d, SPEED, "C", geometry.track, geometry.wheelbase)
    squares = []
    for seed in (1, 2, 3):
        tracks = track_pair("C", 150.0 * SPEED, seed=seed, track=geometry.track, wheelbase=geometry.wheelbase)
        squares.append(run_car(car, tracks, 150.0).overall ** 2)
    measured = np.sqrt(np.mean(squares, axis=0))
    np.testing.assert_allclose(measured, oracle, rtol=0.01)
    names = car_output_names()
    # the car pitches and rolls, and the rear corners differ from the front (less mass over them)
    assert oracle[names.index("pitch_acc")] > 0.1 and oracle[names.index("roll_acc")] > 0.1
    assert oracle[names.index("rl.SMA")] > 1.1 * oracle[names.index("fl.SMA")]


def test_comfort_of_a_run_matches_the_frequency_domain() -> None:
    config, _ = plant_and_limits(Scenario(road="C", radial_force=False), dict(paper.TABLE3))
    geometry = CarGeometry()
    car = CarConfig.uniform(geometry, config)
    a, b, c, d = car_state_space(car.mechanism, *_output_rows(car.mechanism, geometry))
    names = car_output_names()
    seat = {"vertical": names.index("seat_acc"), "roll": names.index("roll_acc"), "pitch": names.index("pitch_acc")}
    oracle = stationary_comfort(a, b, c, d, seat, SPEED, "C", geometry.track, geometry.wheelbase)
    tracks = track_pair("C", 200.0 * SPEED, seed=7, track=geometry.track, wheelbase=geometry.wheelbase)
    comfort = run_car(car, tracks, 200.0).comfort()
    for axis in ("vertical", "roll", "pitch"):
        assert comfort.weighted_rms[axis] == pytest.approx(oracle[axis], rel=0.02)
    assert comfort.a_v == pytest.approx(oracle["a_v"], rel=0.02)


@pytest.mark.parametrize("road_class", ["B", "C", "D"])
def test_tracks_have_the_model_coherence_and_the_iso_psd(road_class: str) -> None:
    tracks = track_pair(road_class, 5000.0, seed=3, track=1.6, wheelbase=2.7)
    fs = 1 / tracks.left.spacing
    n, msc = signal.coherence(tracks.left.heights, tracks.right.heights, fs=fs, nperseg=1 << 13)
    band = (n > 0.05) & (n < 2.5)
    np.testing.assert_allclose(msc[band], coherence(road_class, n[band], 1.6) ** 2, atol=0.06)
    for side in (tracks.left, tracks.right):
        f, psd = signal.welch(side.heights, fs=fs, nperseg=1 << 13)
        inside = (f > 0.05) & (f < 2.5)
        assert np.median(psd[inside] / displacement_psd(road_class, f[inside])) == pytest.approx(1.0, abs=0.03)
    # the left track is the quarter car's road of that class and seed
    np.testing.assert_allclose(tracks.left.heights[:1000], iso8608_profile(road_class, 5002.7, seed=3).heights[:1000],
                               rtol=0, atol=1e-15)


def test_rear_wheels_meet_the_front_tracks_a_wheelbase_later() -> None:
    tracks = track_pair("C", 200.0, seed=2, track=1.6, wheelbase=2.7)
    dt = 1e-3
    z = tracks.wheel_inputs(SPEED, dt, 5000)
    lag = int(round(2.7 / (SPEED * dt)))  # 162 steps at 60 km/h
    np.testing.assert_array_equal(z[2, lag:], z[0, :-lag])
    np.testing.assert_array_equal(z[3, lag:], z[1, :-lag])
    assert not np.allclose(z[0], z[1])  # left and right differ
    odd = tracks.wheel_inputs(17.0, dt, 3000)  # 2.7 m is not a whole number of steps at 17 m/s
    np.testing.assert_allclose(odd[2], tracks.left.height_at(np.arange(3001) * 17.0 * dt), rtol=0, atol=1e-15)


def test_drive_tracks_join_their_classes() -> None:
    tracks = drive_tracks([DriveSegment("B", 2.0), DriveSegment("C", 2.0)], SPEED, seed=1, track=1.6, wheelbase=2.7)
    assert tracks.left.length == pytest.approx(4.0 * SPEED + 2.7, abs=0.02)
    assert np.max(np.abs(np.diff(tracks.left.heights))) < 5e-4  # no step at the joint


def test_bad_car_inputs_are_refused_naming_the_field() -> None:
    with pytest.raises(ConfigError, match=r"car\.pitch_inertia"):
        CarGeometry(pitch_inertia=-1.0)
    with pytest.raises(ConfigError, match=r"car\.seat_y"):
        CarGeometry(seat_y=2.0)
    with pytest.raises(ConfigError, match=r"unknown car parameter 'car\.mas'"):
        CarGeometry.from_mapping({"car.mas": 1.0})
    with pytest.raises(ConfigError, match=r"none for F-H"):
        track_pair("F", 100.0, seed=1, track=1.6, wheelbase=2.7)
    config = _corner()[0]
    with pytest.raises(ConfigError, match=r"car law 'clipped-optimal'"):
        run_car_inputs(CarConfig.uniform(CarGeometry(), config), np.zeros((4, 11)), law="clipped-optimal")
    with pytest.raises(ConfigError, match=r"wheel inputs of shape"):
        run_car_inputs(CarConfig.uniform(CarGeometry(), config), np.zeros((3, 11)))


def test_simulate_full_car_reports_corners_body_and_comfort(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from iwm_core.cli import simulate

    assert simulate.main(["--model", "full_car", "--road", "C", "--duration", "3", "--controller", "modal-skyhook",
                          "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["design"] == "table3" and data["corner_model"] == "dva"
    assert set(data["controlled"]["corners"]) == {"fl", "fr", "rl", "rr"}
    assert data["controlled"]["comfort"]["a_v"] < data["passive"]["comfort"]["a_v"]
    assert data["controlled"]["improvement_percent"]["body"]["heave_acc"] > 10
    assert data["gains"]["c_heave"] == pytest.approx(4 * data["gains"]["c_sky1"])
    assert simulate.main(["--controller", "modal-skyhook"]) == 2
    assert "a law of the full car" in capsys.readouterr().err


@pytest.mark.parametrize("law", ["passive", "modal-skyhook"])
def test_the_node_plant_and_commander_step_as_the_offline_run(law: str) -> None:
    from iwm_core.sim.car_commander import CarCommander
    from iwm_core.sim.car_plant import CarPlant

    corner = for_law(_corner()[0], "hybrid")
    geometry = CarGeometry()
    car = CarConfig.uniform(geometry, corner)
    tracks = track_pair("C", 60.0, seed=4, track=geometry.track, wheelbase=geometry.wheelbase)
    z = tracks.wheel_inputs(corner.speed, corner.dt, 2000)
    gains = load_gains().vector()
    offline = run_car_inputs(car, z, law=law, gains=gains)
    plant, commander = CarPlant(car), CarCommander(car, law, gains)
    plant.reset(z[:, 0])
    n = plant.mechanism.n_dof
    rows = []
    for k in range(2000):
        coefficients = commander.command(plant.state[:n], plant.state[n:], z[:, k])
        rows.append(plant.step(z[:, k], z[:, k + 1], coefficients).values)
        np.testing.assert_array_equal(plant.damper_step().coefficients, offline.coefficients[k])
    np.testing.assert_allclose(np.array(rows), offline.outputs, rtol=0, atol=1e-12)
    assert plant.model.damper_names[:2] == ("fl.suspension", "fl.absorber")
