"""Parameter studies on Dask: the same rows serially, in process and on two processes, and
each run what ``simulate`` computes for it."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from iwm_core.cli import simulate as simulate_cli
from iwm_core.cli import sweep as sweep_cli
from iwm_core.errors import ConfigError
from iwm_core.optimize.matching import MatchingProblem
from iwm_core.physics.parameters import default_parameters
from iwm_core.study.batches import EngineBatches
from iwm_core.study.engine import Engine
from iwm_core.study.runs import run_study
from iwm_core.study.spec import load_spec, parse_spec

TABLE3 = {"k_s": 23192.0, "c_s": 1680.0, "k_d": 43179.0, "c_d": 1440.0}


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("study")
    (folder / "table3.yaml").write_text(yaml.safe_dump(TABLE3))
    spec = {"road": ["C", "drive"], "speed_kmh": [50.0, 70.0], "seed": {"count": 2, "first": 4}, "duration": 2.0,
            "params": [None, "table3.yaml"], "controller": ["passive", "hybrid"],
            "gains": [None, {"c_sky1": 1500.0}]}
    (folder / "spec.yaml").write_text(yaml.safe_dump(spec))
    return folder / "spec.yaml"


@pytest.fixture(scope="module")
def serial_rows(spec_file: Path) -> list[dict[str, object]]:
    with Engine("none", quiet=True) as engine:
        return run_study(load_spec(spec_file), engine)


def _same(a: list[dict[str, object]], b: list[dict[str, object]]) -> bool:
    def key(v: object) -> object:
        return "nan" if isinstance(v, float) and math.isnan(v) else v
    return [{k: key(v) for k, v in r.items()} for r in a] == [{k: key(v) for k, v in r.items()} for r in b]


def test_the_study_is_the_product_of_the_spec(serial_rows: list[dict[str, object]], spec_file: Path) -> None:
    spec = load_spec(spec_file)
    # 2 roads x 2 speeds x 2 seeds x 2 designs x (passive + hybrid with 2 gains sets)
    assert len(spec.cases) == 2 * 2 * 2 * 2 * 3
    # rows: C runs have "all" only, drive runs their three segments and "all"
    assert len(serial_rows) == 24 * 1 + 24 * 4
    assert {r["seed"] for r in serial_rows} == {4, 5}
    drive = [r for r in serial_rows if r["road"] == "drive"]
    assert {r["segment"] for r in drive} == {"B", "C", "D", "all"}


def test_in_process_and_two_process_clusters_give_exactly_the_serial_rows(
        serial_rows: list[dict[str, object]], spec_file: Path) -> None:
    with Engine.in_process(2) as engine:
        assert engine.workers == 2
        threads = run_study(load_spec(spec_file), engine)
    with Engine(None, 2, quiet=True) as engine:
        assert "2 single-threaded worker process" in engine.where
        processes = run_study(load_spec(spec_file), engine)
    assert _same(threads, serial_rows) and _same(processes, serial_rows)


@pytest.mark.parametrize("controller,params,gains", [("passive", None, None), ("hybrid", "table3.yaml", None),
                                                     ("hybrid", None, {"c_sky1": 1500.0})])
def test_each_run_is_what_simulate_computes(serial_rows: list[dict[str, object]], spec_file: Path,
                                            capfd: pytest.CaptureFixture[str], controller: str,
                                            params: str | None, gains: dict[str, float] | None) -> None:
    args = ["--road", "drive", "--speed", "70", "--duration", "2", "--seed", "5", "--controller", controller, "--json"]
    if params:
        args += ["--params", str(spec_file.parent / params)]
    if gains:
        gains_file = spec_file.parent / "gains.yaml"
        from iwm_core.control.gains import load_gains

        shipped = load_gains()
        gains_file.write_text(yaml.safe_dump({**dict(zip(("c_sp", "c_dp", "c_sky1", "c_sky2", "c_grd"),
                                                         shipped.vector())), **gains}))
        args += ["--gains", str(gains_file)]
    assert simulate_cli.main(args) == 0
    offline = json.loads(capfd.readouterr().out)
    label = "c_sky1=1500" if gains else ""
    rows = {r["segment"]: r for r in serial_rows if r["road"] == "drive" and r["speed_kmh"] == 70.0
            and r["seed"] == 5 and r["controller"] == controller and r["params"] == (params or "")
            and r["gains"] == label}
    assert set(rows) == {"B", "C", "D", "all"}
    for key in ("SMA", "TD", "SD", "MGD"):
        assert rows["all"][key] == offline[key], key
        for seg in offline["segments"]:
            assert rows[seg["road"]][key] == seg[key]
        if controller != "passive":
            assert rows["all"][f"{key}_improvement_pct"] == pytest.approx(offline["improvement_percent"][key],
                                                                          rel=1e-12)
    assert rows["all"]["stroke_ok"] is True and rows["all"]["status"] == "ok"


def test_sweep_writes_the_table_and_plots(spec_file: Path, tmp_path: Path,
                                          serial_rows: list[dict[str, object]]) -> None:
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    out = tmp_path / "out"
    assert sweep_cli.main([str(spec_file), "--out", str(out), "--scheduler", "none", "--quiet"]) == 0
    assert _same(pq.read_table(out / "results.parquet").to_pylist(), serial_rows)
    assert pacsv.read_csv(out / "results.csv").num_rows == len(serial_rows)
    for name in ("rms_vs_speed.png", "improvement.png", "seed_spread.png"):
        assert (out / name).stat().st_size > 5000, name
    summary = json.loads((out / "study.json").read_text())
    assert summary["runs"] == 48 and summary["batches"] >= 1 and summary["task_overhead_s"] == 0.0


@pytest.mark.parametrize("spec,field", [
    ({"raod": "C"}, "unknown key 'raod'"),
    ({"road": "Q"}, "road = 'Q'"),
    ({"speed_kmh": [60.0, -1.0]}, "speed_kmh = -1.0"),
    ({"seed": {"count": 0}}, "seed count = 0"),
    ({"seed": [1, "two"]}, "seed = 'two'"),
    ({"params": {"k_x": 1.0}}, "unknown parameter 'k_x'"),
    ({"params": "missing.yaml"}, "missing.yaml"),
    ({"controller": "fuzzy"}, "controller = 'fuzzy'"),
    ({"gains": {"c_up": 1.0}}, "gains key 'c_up'"),
    ({"duration": 1e9}, "duration = 1000000000.0"),
    ({"road": []}, "road is an empty list"),
    ({"model": "full_car", "controller": "clipped-optimal"}, "controller = 'clipped-optimal'"),
    ({"model": "dva", "controller": "modal-skyhook"}, "a law of the full car only"),
    ({"model": "dva", "controller": "hybrid-ideal"}, "force actuators; a study runs it for model full_car"),
    ({"model": "full_car", "params": {"car.mass": -1.0}}, "mass"),
    ({"seed": {"count": 10000}, "speed_kmh": [10.0, 20.0, 30.0, 40.0, 50.0, 60.0], "controller": ["passive", "hybrid"]},
     "more than 100000"),
])
def test_bad_spec_entries_are_one_line_naming_the_key_before_any_work(tmp_path: Path, spec: dict[str, object],
                                                                      field: str,
                                                                      capfd: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "out"
    assert sweep_cli.main([str(path), "--out", str(out), "--scheduler", "none"]) == 2
    err = capfd.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err and err.startswith("sweep: error:"), err
    assert not out.exists()  # nothing done
    with pytest.raises(ConfigError):
        parse_spec(spec, tmp_path)


def test_time_domain_optimiser_on_the_engine_matches_the_serial_path() -> None:
    from iwm_core.optimize.cuckoo import CuckooSettings, cuckoo_search
    from iwm_core.physics.srm import load_srm_parameters

    base = default_parameters("dva")
    srm = load_srm_parameters()
    settings = CuckooSettings(nests=8, iterations=3, seed=2)
    kwargs = {"evaluator": "time", "seed": 2, "segment_duration": 1.0}
    serial = MatchingProblem(base, srm, 60 / 3.6, 0.056, **kwargs)  # type: ignore[arg-type]
    with Engine.in_process(2) as engine:
        batches = EngineBatches(engine)
        spread = MatchingProblem(base, srm, 60 / 3.6, 0.056, batches=batches, **kwargs)  # type: ignore[arg-type]
        np.testing.assert_array_equal(spread.baseline, serial.baseline)
        a = cuckoo_search(serial, serial.lower, serial.upper, settings)
        b = cuckoo_search(spread, spread.lower, spread.upper, settings)
        assert batches.calls > 3
        assert batches.scattered == 1  # the drive sent to the workers once, not with every task
    # the engine closed, the same runner runs serially (optimize scores the paper's design so,
    # after its search): the drive is its own again, not a handle of the closed cluster
    x = np.array([a.best_x])
    np.testing.assert_array_equal(spread.raw_rms(x), serial.raw_rms(x))
    assert batches.scattered == 2
    np.testing.assert_array_equal(a.best_x, b.best_x)
    assert a.best_objective == b.best_objective and a.evaluations == b.evaluations


def _sizes(spec: dict[str, object], workers: int, overhead: float) -> list[int]:
    from iwm_core.study.runs import batches

    return [len(g.cases) for g in batches(parse_spec(spec).groups(), workers, overhead)]


def test_a_cluster_gets_batches_sized_from_its_measured_task_overhead() -> None:
    from iwm_core.study.runs import MAX_BATCH_BYTES, MIN_TASK_S, RUN_STEP_S, TASK_OVERHEADS

    small = {"road": "C", "duration": 10.0, "seed": {"count": 480}, "controller": ["passive", "hybrid"]}
    large = {"road": "C", "duration": 30.0, "seed": {"count": 5000}, "controller": ["passive", "hybrid"]}
    # in process: as few batches as memory allows (256 MB of roads: 1,118 runs of 30 s)
    assert _sizes(small, 1, 0.0) == [960]
    assert len(_sizes(large, 1, 0.0)) == math.ceil(10_000 / (MAX_BATCH_BYTES // (8 * 30_001))) == 9
    # 2 workers, 12 ms a task: 960 runs of 10 s are ~2.4 s of work, one batch a worker
    assert _sizes(small, 2, 0.012) == [480, 480]
    # 10,000 runs of 30 s (~75 s of work): a multiple of the workers, each >= 100 x 12 ms
    sizes = _sizes(large, 2, 0.012)
    assert len(sizes) % 2 == 0 and len(sizes) > 9 and sum(sizes) == 10_000
    assert min(sizes) * 30_001 * RUN_STEP_S >= TASK_OVERHEADS * 0.012
    assert len(_sizes(large, 2, 0.0)) > len(sizes)  # a cheaper task: more, smaller batches
    assert min(_sizes(large, 2, 0.0)) * 30_001 * RUN_STEP_S >= MIN_TASK_S  # never under 100 ms
    # an engine whose tasks cost a second: one batch a worker, or memory's 9 made 10 for two
    # workers; never more batches than runs
    assert _sizes(small, 2, 1.0) == [480, 480]
    assert _sizes(large, 2, 1.0) == [1000] * 10
    assert _sizes({"road": "C", "duration": 1.0, "seed": 1, "controller": ["passive", "hybrid"]}, 3, 0.0) == [1, 1]


def test_an_engine_measures_its_task_overhead_once() -> None:
    with Engine("none") as serial:
        assert serial.task_overhead() == 0.0
    with Engine.in_process(2) as engine:
        first = engine.task_overhead()
        assert 0.0 < first < 5.0
        assert engine.task_overhead() == first  # measured once


def test_a_car_study_runs_each_car_as_simulate_does_and_pools_its_corners(
        tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    # model: full_car: the car's rows add its corners, body, seat and comfort; each car run equals
    # simulate's; beside the quarter car in one study, NaN in the quarter car's rows
    spec = parse_spec({"model": "full_car", "road": "drive", "seed": 3, "duration": 0.5,
                       "params": [None, {"car.pitch_inertia": 2200.0}], "controller": ["passive", "hybrid"]},
                      tmp_path)
    mixed = parse_spec({"model": ["dva", "full_car"], "road": "C", "duration": 0.2}, tmp_path)
    with Engine("none", quiet=True) as engine:
        rows, both = run_study(spec, engine), run_study(mixed, engine)
    cars = {(r["params"], r["controller"], r["segment"]): r for r in rows}
    quarter, car = (r for r in both if r["model"] == "dva"), [r for r in both if r["model"] == "full_car"]
    assert len(cars) == 2 * 2 * 4 and all(math.isnan(r["fl.SMA"]) and r["comfort"] == "" for r in quarter)
    assert len(car) == 1 and car[0]["fl.SMA"] > 0 and car[0]["comfort"]
    (tmp_path / "body.yaml").write_text(yaml.safe_dump({"car.pitch_inertia": 2200.0}))
    assert simulate_cli.main(["--model", "full_car", "--road", "drive", "--seed", "3", "--duration", "0.5",
                              "--controller", "hybrid", "--params", str(tmp_path / "body.yaml"), "--json"]) == 0
    offline = json.loads(capfd.readouterr().out)
    run = cars[("car.pitch_inertia=2200", "hybrid", "all")]
    for corner, values in offline["controlled"]["corners"].items():
        for key, value in values.items():
            assert run[f"{corner}.{key}"] == value, (corner, key)
    for key in ("heave_acc", "pitch_acc", "roll_acc", "seat_acc"):
        assert run[key] == offline["controlled"]["body"][key]
    assert run["seat_a_v"] == offline["controlled"]["comfort"]["a_v"]
    assert run["comfort"] == offline["controlled"]["comfort"]["comfort"]
    # the pooled columns: each output's mean square over the four corners
    for key in ("SMA", "TD", "SD", "MGD"):
        pooled = math.sqrt(sum(v[key] ** 2 for v in offline["controlled"]["corners"].values()) / 4)
        assert run[key] == pytest.approx(pooled, rel=1e-14)
        base = cars[("car.pitch_inertia=2200", "passive", "all")]
        assert run[f"{key}_improvement_pct"] == pytest.approx(100 * (1 - run[key] / base[key]), rel=1e-12)
    assert {r["segment"] for r in cars.values()} == {"B", "C", "D", "all"}
    assert cars[("", "hybrid", "C")]["SMA"] != cars[("car.pitch_inertia=2200", "hybrid", "C")]["SMA"]


def test_a_batch_of_cars_on_threads_is_the_cars_run_one_by_one() -> None:
    from iwm_core.physics.roads import DriveSegment
    from iwm_core.physics.tracks import drive_tracks
    from iwm_core.sim.car_scenario import car_for_law
    from iwm_core.sim.car_simulation import CarRun, run_car, run_cars
    from iwm_core.sim.scenario import Scenario

    runs = []
    for seed, law in [(1, "passive"), (2, "hybrid"), (3, "skyhook"), (4, "modal-skyhook")]:
        car = car_for_law(Scenario(road="C", duration=0.3, seed=seed), {}, law)
        tracks = drive_tracks((DriveSegment("C", 0.3),), car.speed, seed=seed, track=car.geometry.track,
                              wheelbase=car.geometry.wheelbase)
        runs.append(CarRun(car, tracks, 0.3, None, law, (578.1, 513.7, 4433.7, 1844.6, 340.2) if seed > 1 else ()))
    batch = run_cars(runs, threads=2)
    for r, result in zip(runs, batch):
        alone = run_car(r.config, r.tracks, r.duration, r.segments, r.law, r.gains)
        np.testing.assert_array_equal(result.outputs, alone.outputs)


def test_a_study_runs_each_law_on_its_own_shipped_gains_as_simulate_does(tmp_path: Path,
                                                                        capfd: pytest.CaptureFixture[str]) -> None:
    # hybrid-ideal's shipped gains are its own file (gains_hybrid_ideal.yaml), not the hybrid's; a
    # study runs it for the car (force actuators at every corner), as simulate --model full_car does
    spec = parse_spec({"model": "full_car", "road": "C", "seed": 2, "duration": 0.5, "controller": ["hybrid-ideal"]},
                      tmp_path)
    with Engine("none", quiet=True) as engine:
        row = run_study(spec, engine)[0]
    assert simulate_cli.main(["--model", "full_car", "--road", "C", "--seed", "2", "--duration", "0.5",
                              "--controller", "hybrid-ideal", "--json"]) == 0
    offline = json.loads(capfd.readouterr().out)["controlled"]
    for corner, values in offline["corners"].items():
        for key, value in values.items():
            assert row[f"{corner}.{key}"] == value, (corner, key)
