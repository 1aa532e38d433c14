"""A study's runs: a few numpy batches through the kernel, rows of a tidy table.

A row is one run and one segment (``segment`` = "all" for the whole run): the inputs under
the spec's names, the RMS of SMA (m/s^2), TD, SD, MGD (m), the paper's 3-sigma checks, the
run's status, and the improvement in % over the passive run with the same inputs when the
study has it. Each run is what ``simulate`` computes for the same inputs (tested).

A batch holds any mix of roads, speeds, seeds, laws, gains and designs of one model, motor
and length (``spec.Group``); each distinct road is generated once per batch. A group is cut
into as few batches as memory allows, at most MAX_BATCH_BYTES of roads each (each run
counted with its own road, the worst case); on an engine of several workers, into a multiple
of their count, each batch long enough that the engine's measured per-task overhead is at
most 1 % of it (``batches``).
"""

from __future__ import annotations

import math
from dataclasses import replace
from itertools import pairwise
from typing import Any

import numpy as np

from iwm_core.control.gains import make_control
from iwm_core.physics import kernel
from iwm_core.physics.limits import Limits, load_limits
from iwm_core.physics.parameters import apply_overrides, default_parameters
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import drive_profiles, sample_profiles
from iwm_core.sim.scenario import (
    FULL_CAR,
    Scenario,
    default_design_values,
    plant_and_limits,
    split_overrides,
    with_damper_limits,
)
from iwm_core.sim.simulation import run_mixed, segments_for
from iwm_core.study.car_runs import CAR_COLUMNS, run_car_group
from iwm_core.study.engine import Engine
from iwm_core.study.spec import Case, Group, StudySpec

__all__ = ["MAX_BATCH_BYTES", "OUTPUT_KEYS", "batches", "run_group", "run_study"]

OUTPUT_KEYS = ("SMA", "TD", "SD", "MGD")
MAX_BATCH_BYTES = 256 << 20  # of road samples per batch: 1,000 runs of the 30 s drive
TASK_OVERHEADS = 100  # a batch on a cluster: its estimated work at least 100 x the per-task overhead
MIN_TASK_S = 0.1  # and at least 100 ms (Dask's guidance for a task)
# estimated seconds of one run-step on one worker thread (kernel, road, set-up), to size
# batches only: 960 runs of 10 s took 2.2-2.6 s on one worker (benchmarks/sweep_scaling.py)
RUN_STEP_S = 2.5e-7
_STATUS = {kernel.OK: "ok", kernel.GAP_CLOSED: "gap_closed", kernel.NOT_FINITE: "not_finite"}


def _roads(cases: tuple[Case, ...], dt: float) -> tuple[list[int], list[float], np.ndarray]:
    """Each distinct road of the cases, generated in one pass (``roads.drive_profiles``) and
    sampled at its speed; each case's row of them, and each row's speed (m/s)."""
    rows: dict[tuple[Any, ...], int] = {}
    scenarios: list[Scenario] = []
    road_of = []
    for case in cases:
        key = (case.road, case.speed_kmh, case.seed)
        if key not in rows:
            rows[key] = len(scenarios)
            scenarios.append(case.scenario())
        road_of.append(rows[key])
    profiles = drive_profiles([(sc.drive(), sc.speed, sc.seed) for sc in scenarios])
    speeds = [sc.speed for sc in scenarios]
    return road_of, speeds, sample_profiles(profiles, speeds, dt, int(round(scenarios[0].total_duration / dt)))


def run_group(group: Group) -> list[dict[str, Any]]:
    """The rows of every run of ``group``: one kernel batch (of cars: ``car_runs``)."""
    if group.cases[0].model == FULL_CAR:
        return run_car_group(group)
    first = group.cases[0].scenario()
    passive, _ = plant_and_limits(first, split_overrides(first.model, dict(group.cases[0].params.values))[1])
    segments = segments_for(first.drive(), first.dt)
    road_of, speeds, samples = _roads(group.cases, first.dt)
    configs: list[PlantConfig] = []
    controls, limits = [], []
    semi_active = with_damper_limits(passive)
    # a study's runs share few designs (200 seeds: one): each distinct one built once, its
    # config the same object for run_mixed, which then makes its kernel arrays once
    built: dict[tuple[Any, ...], tuple[PlantConfig, Limits]] = {}
    for case, row in zip(group.cases, road_of):
        key = (case.model, case.params.values, case.semi_active, speeds[row])
        if key not in built:
            susp, _, lim = split_overrides(case.model, dict(case.params.values))
            base = semi_active if case.semi_active else passive
            design = {**default_design_values(case.model), **susp}  # params: null is the default design
            built[key] = (replace(base, params=apply_overrides(default_parameters(case.model), design),
                                  speed=speeds[row]), load_limits(overrides=lim))
        config, limit = built[key]
        configs.append(config)
        controls.append(make_control(case.controller, case.controller_gains(), config))
        limits.append(limit)
    batch = run_mixed(configs, samples, road_of, duration=first.total_duration, segments=segments,
                      controls=controls)
    rows = []
    for i, case in enumerate(group.cases):
        status = _STATUS[int(batch.status[i])]
        parts = [(seg.name, batch.segment_rms[i, j]) for j, seg in enumerate(segments)]
        for name, rms in [*(parts if len(parts) > 1 else []), ("all", batch.overall[i])]:
            values = {k: float(v) if status == "ok" and math.isfinite(float(v)) else math.nan
                      for k, v in zip(OUTPUT_KEYS, rms)}
            rows.append({**case.inputs(), "segment": name, **values,
                         "stroke_ok": status == "ok" and limits[i].stroke_ok(values["SD"]),
                         "gap_ok": status == "ok" and limits[i].gap_ok(values["MGD"]), "status": status})
    return rows


def batches(groups: tuple[Group, ...], workers: int, overhead: float = 0.0) -> tuple[Group, ...]:
    """The groups cut into kernel batches.

    Parameters
    ----------
    groups : tuple of Group
        The study's groups (``StudySpec.groups``).
    workers : int
        The engine's workers; 1: in process.
    overhead : float, optional
        The engine's per-task overhead (s, ``Engine.task_overhead``).

    Returns
    -------
    tuple of Group
        At most MAX_BATCH_BYTES of roads each. With more than one worker, each group in a
        multiple of ``workers`` batches (one each at least, while it has the runs), as many
        as keep each batch's estimated work (RUN_STEP_S a run-step) at least
        max(MIN_TASK_S, TASK_OVERHEADS x overhead): the overhead at most 1 %, the rest
        spread over the workers as they free up, and the progress line moving.
    """
    out = []
    task_s = max(MIN_TASK_S, TASK_OVERHEADS * overhead)
    for group in groups:
        scenario = group.cases[0].scenario()
        steps = scenario.total_duration / scenario.dt + 1
        pieces = math.ceil(len(group.cases) / max(1, int(MAX_BATCH_BYTES // (8 * steps))))
        if workers > 1:
            # whole runs a batch, so the smallest batch of an even cut has them too
            by_work = len(group.cases) // math.ceil(task_s / (steps * RUN_STEP_S))
            pieces = max(workers * math.ceil(pieces / workers), workers * max(1, by_work // workers))
            pieces = min(len(group.cases), pieces)
        bounds = np.linspace(0, len(group.cases), pieces + 1).astype(int)
        out += [group.cases[a:b] for a, b in pairwise(bounds.tolist()) if b > a]
    return tuple(Group(i, cases) for i, cases in enumerate(out))


def _add_improvements(rows: list[dict[str, Any]]) -> None:
    """``<output>_improvement_pct`` against the passive run with the same inputs (NaN when
    the study has no such run); a study with cars has the car's columns in every row (NaN in a
    quarter car's) and the seat's a_v improvement too."""
    same = ("model", "road", "speed_kmh", "seed", "duration", "params", "segment")
    cars = any(r["model"] == FULL_CAR for r in rows)
    if cars:
        for r in rows:
            for k in CAR_COLUMNS:
                r.setdefault(k, "" if k == "comfort" else math.nan)
    passive = {tuple(r[k] for k in same): r for r in rows if r["controller"] == "passive"}
    for r in rows:
        base = passive.get(tuple(r[k] for k in same))
        for k in (*OUTPUT_KEYS, *(("seat_a_v",) if cars else ())):
            ok = base is not None and math.isfinite(base[k]) and base[k] > 0 and math.isfinite(r[k])
            r[f"{k}_improvement_pct"] = 100.0 * (base[k] - r[k]) / base[k] if ok and base else math.nan


def run_study(spec: StudySpec, engine: Engine, groups: tuple[Group, ...] | None = None) -> list[dict[str, Any]]:
    """Every run of the study, on ``engine``, as rows in the spec's order: in ``groups`` when
    given (its batches, as ``batches`` cuts them), else in the engine's cut."""
    if groups is None:
        groups = batches(spec.groups(), engine.workers, engine.task_overhead())
    per_group = engine.map(run_group, groups, label=f"sweep: {len(spec.cases)} runs in {len(groups)} batches")
    by_case = {}
    for group, group_rows in zip(groups, per_group):
        n = len(group_rows) // len(group.cases)  # rows per run: its segments and "all"
        for i, case in enumerate(group.cases):
            by_case[case] = group_rows[i * n:(i + 1) * n]
    rows = [row for case in spec.cases for row in by_case[case]]
    _add_improvements(rows)
    return rows
