"""A study's full-car runs (``model: full_car``): a batch of cars (``car_simulation.run_cars``),
rows of the same tidy table as the quarter car's.

A car's row holds the quarter car's columns pooled over its four corners (each output's mean
square over the four, its root: what ``score`` prints for a car bag), each corner's own
(``fl.SMA`` ... ``rr.MGD``), the body's heave, pitch and roll accelerations and the seat's
(``heave_acc``, ``pitch_acc``, ``roll_acc``, ``seat_acc``: m/s^2, rad/s^2), and, on the whole
run's row, the seat's ISO 2631-1 total value ``seat_a_v`` (m/s^2) and its comfort class. Each
run is what ``simulate --model full_car`` computes for the same inputs (tested).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from iwm_core import paper
from iwm_core.physics.car import CORNERS
from iwm_core.physics.kernel import GAP_CLOSED, NOT_FINITE, OK
from iwm_core.physics.limits import load_limits
from iwm_core.physics.models import OUTPUT_NAMES
from iwm_core.physics.tracks import CarTracks, drive_tracks
from iwm_core.sim.car_scenario import car_for_law, split_car_keys
from iwm_core.sim.car_simulation import CarRun, CarRunResult, run_cars
from iwm_core.sim.scenario import Scenario, split_overrides
from iwm_core.sim.simulation import segments_for
from iwm_core.study.spec import Case, Group

__all__ = ["CAR_COLUMNS", "CORNER_MODEL", "run_car_group"]

CORNER_MODEL = "dva"  # every corner of a study's car: the paper's DVA quarter (the Table 3 design by default)
BODY_OUTPUTS = ("heave_acc", "pitch_acc", "roll_acc", "seat_acc")
# the columns a car's rows add to the quarter car's (NaN in a quarter car's rows of a mixed study)
CAR_COLUMNS = (*(f"{c}.{o}" for c in CORNERS for o in OUTPUT_NAMES), *BODY_OUTPUTS, "seat_a_v", "comfort")
_STATUS = {OK: "ok", GAP_CLOSED: "gap_closed", NOT_FINITE: "not_finite"}


def _corner_scenario(case: Case) -> Scenario:
    return Scenario(model=CORNER_MODEL, road=case.road, speed_kmh=case.speed_kmh, duration=case.duration,
                    seed=case.seed)


def _run_of(case: Case, tracks: dict[tuple[Any, ...], CarTracks]) -> CarRun:
    """The car run of a case (the design on Table 3 unless the study names one), its tracks shared
    by every case of the same road, speed and seed."""
    scenario = _corner_scenario(case)
    overrides = {**paper.TABLE3, **dict(case.params.values)}
    car = car_for_law(scenario, overrides, case.controller)
    key = (case.road, case.speed_kmh, case.seed, car.geometry.track, car.geometry.wheelbase)
    if key not in tracks:
        tracks[key] = drive_tracks(scenario.drive(), scenario.speed, seed=scenario.seed, track=car.geometry.track,
                                   wheelbase=car.geometry.wheelbase)
    gains = tuple(case.controller_gains().vector()) if case.controller != "passive" else ()
    return CarRun(car, tracks[key], scenario.total_duration, segments_for(scenario.drive(), scenario.dt),
                  case.controller, gains)


def _values(rms: np.ndarray, names: tuple[str, ...], ok: bool) -> dict[str, float]:
    """The row's outputs from one segment's RMS of every output: the corners pooled, each corner's,
    the body's and the seat's (NaN for a run that failed)."""
    by_name = dict(zip(names, rms.tolist()))
    pooled = {o: math.sqrt(sum(by_name[f"{c}.{o}"] ** 2 for c in CORNERS) / len(CORNERS)) for o in OUTPUT_NAMES}
    values = {**pooled, **{k: by_name[k] for k in CAR_COLUMNS[:-2]}}
    return {k: v if ok and math.isfinite(v) else math.nan for k, v in values.items()}


def _rows(case: Case, result: CarRunResult, limits: Any) -> list[dict[str, Any]]:
    status = _STATUS.get(result.status, "failed")
    ok = status == "ok"
    comfort = result.comfort() if ok else None
    parts = [(seg.name, result.segment_rms[j]) for j, seg in enumerate(result.segments)]
    rows = []
    for name, rms in [*(parts if len(parts) > 1 else []), ("all", result.overall)]:
        values = _values(rms, result.names, ok)
        whole = name == "all" and comfort is not None
        rows.append({**case.inputs(), "segment": name, **values,
                     "seat_a_v": comfort.a_v if whole and comfort else math.nan,
                     "comfort": comfort.comfort if whole and comfort else "",
                     # every corner within the paper's 3-sigma limits
                     "stroke_ok": ok and all(limits.stroke_ok(values[f"{c}.SD"]) for c in CORNERS),
                     "gap_ok": ok and all(limits.gap_ok(values[f"{c}.MGD"]) for c in CORNERS), "status": status})
    return rows


def run_car_group(group: Group) -> list[dict[str, Any]]:
    """The rows of every run of a full-car ``group``: one batch of cars.

    Parameters
    ----------
    group : Group
        Cases of ``model: full_car`` sharing a length.

    Returns
    -------
    list of dict
        Each run's segments and its whole run, in the group's order.
    """
    tracks: dict[tuple[Any, ...], CarTracks] = {}
    runs = [_run_of(case, tracks) for case in group.cases]
    results = run_cars(runs)
    limits: dict[tuple[tuple[str, float], ...], Any] = {}  # a study's runs share few designs: each read once
    rows = []
    for case, result in zip(group.cases, results):
        if case.params.values not in limits:
            corner = split_car_keys(dict(case.params.values))[0]
            limits[case.params.values] = load_limits(overrides=split_overrides(CORNER_MODEL, corner)[2])
        rows += _rows(case, result, limits[case.params.values])
    return rows
