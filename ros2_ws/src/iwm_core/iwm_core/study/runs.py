"""A study's runs: each group one numpy batch through the kernel, rows of a tidy table.

A row is one run and one segment (``segment`` = "all" for the whole run): the inputs under
the spec's names, the RMS of SMA (m/s^2), TD, SD, MGD (m), the paper's 3-sigma checks, the
run's status, and the improvement in % over the passive run with the same inputs when the
study has it. Each run is what ``simulate`` computes for the same inputs (tested).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from iwm_core.control.gains import make_control
from iwm_core.physics import kernel
from iwm_core.physics.limits import load_limits
from iwm_core.physics.parameters import apply_overrides, default_parameters
from iwm_core.physics.scenario import build_scenario, split_overrides, with_damper_limits
from iwm_core.physics.simulation import run_batch
from iwm_core.study.engine import Engine
from iwm_core.study.spec import Group, StudySpec

__all__ = ["OUTPUT_KEYS", "run_group", "run_study"]

OUTPUT_KEYS = ("SMA", "TD", "SD", "MGD")
_STATUS = {kernel.OK: "ok", kernel.GAP_CLOSED: "gap_closed", kernel.NOT_FINITE: "not_finite"}


def run_group(group: Group) -> list[dict[str, Any]]:
    """The rows of every run of ``group`` (one road, one law): one kernel batch."""
    first = group.cases[0]
    srm_only = split_overrides(first.model, dict(first.params.values))[1]
    built = build_scenario(first.scenario(), srm_only)
    config = with_damper_limits(built.config) if first.semi_active else built.config
    candidates, controls, limits = [], [], []
    for case in group.cases:
        susp, _, lim = split_overrides(case.model, dict(case.params.values))
        params = apply_overrides(default_parameters(case.model), susp)
        candidates.append(params)
        controls.append(make_control(case.controller, case.controller_gains(), replace(config, params=params)))
        limits.append(load_limits(overrides=lim))
    batch = run_batch(config, candidates, built.road, duration=built.scenario.total_duration,
                      segments=built.segments, controls=controls)
    rows = []
    for i, case in enumerate(group.cases):
        status = _STATUS[int(batch.status[i])]
        parts = [(seg.name, batch.segment_rms[i, j]) for j, seg in enumerate(built.segments)]
        for name, rms in [*(parts if len(parts) > 1 else []), ("all", batch.overall[i])]:
            values = {k: float(v) if status == "ok" and math.isfinite(float(v)) else math.nan
                      for k, v in zip(OUTPUT_KEYS, rms)}
            rows.append({**case.inputs(), "segment": name, **values,
                         "stroke_ok": status == "ok" and limits[i].stroke_ok(values["SD"]),
                         "gap_ok": status == "ok" and limits[i].gap_ok(values["MGD"]), "status": status})
    return rows


def _add_improvements(rows: list[dict[str, Any]]) -> None:
    """``<output>_improvement_pct`` against the passive run with the same inputs (NaN when
    the study has no such run)."""
    same = ("model", "road", "speed_kmh", "seed", "duration", "params", "segment")
    passive = {tuple(r[k] for k in same): r for r in rows if r["controller"] == "passive"}
    for r in rows:
        base = passive.get(tuple(r[k] for k in same))
        for k in OUTPUT_KEYS:
            ok = base is not None and math.isfinite(base[k]) and base[k] > 0 and math.isfinite(r[k])
            r[f"{k}_improvement_pct"] = 100.0 * (base[k] - r[k]) / base[k] if ok and base else math.nan


def run_study(spec: StudySpec, engine: Engine) -> list[dict[str, Any]]:
    """Every run of the study, on ``engine``, as rows in the spec's order."""
    groups = spec.groups()
    per_group = engine.map(run_group, groups, label=f"sweep: {len(spec.cases)} runs in {len(groups)} batches")
    by_case = {}
    for group, group_rows in zip(groups, per_group):
        n = len(group_rows) // len(group.cases)  # rows per run: its segments and "all"
        for i, case in enumerate(group.cases):
            by_case[case] = group_rows[i * n:(i + 1) * n]
    rows = [row for case in spec.cases for row in by_case[case]]
    _add_improvements(rows)
    return rows
