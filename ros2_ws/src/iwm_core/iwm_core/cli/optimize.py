"""``optimize``: cuckoo-search matching of suspension and absorber (paper sec. 3).

With no arguments it runs the paper's configuration (200 nests, 100 iterations, roads
B, C, D at 60 km/h) and writes into ``--out`` (default: the current directory):
convergence.csv / convergence.png (like Fig. 2), best_params.yaml (flat, for
``simulate --params`` and the plant node), results.md and results.json.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from iwm_core import paper
from iwm_core.cli.common import (
    MAX_SPEED_KMH,
    MAX_WORKERS,
    CommandParser,
    Phases,
    bounded_float,
    bounded_int,
    jsonable,
    make_out_dir,
    non_negative_int,
    run_command,
)
from iwm_core.errors import ConfigError
from iwm_core.optimize.baseline import DeResult, run_differential_evolution
from iwm_core.optimize.cuckoo import CuckooResult, CuckooSettings, Generation, cuckoo_search
from iwm_core.optimize.matching import EVALUATORS, VARIABLES, MatchingProblem
from iwm_core.physics.limits import load_limits
from iwm_core.physics.parameters import DvaParameters, default_parameters
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import PAPER_DRIVE, drive_profile
from iwm_core.physics.srm import load_srm_parameters
from iwm_core.plots import plot_convergence
from iwm_core.sim.simulation import run_batch, segments_for
from iwm_core.study.batches import EngineBatches
from iwm_core.study.engine import Engine

__all__ = ["OptimizeRun", "build_parser", "compute", "main", "summarise", "write_outputs"]


def build_parser() -> CommandParser:
    p = CommandParser(prog="optimize", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("."), metavar="DIR", help="output folder")
    p.add_argument("--nests", type=bounded_int(2, 10_000), default=200, metavar="N", help="in [2, 10000]")
    p.add_argument("--iterations", type=bounded_int(1, 10_000), default=100, metavar="N", help="in [1, 10000]")
    p.add_argument("--pa", type=bounded_float(0.0, 1.0, ""), default=0.25, help="discovery probability p_a in [0, 1]")
    p.add_argument("--alpha", type=bounded_float(0.0, 100.0, "", open_low=True), default=None,
                   help="Lévy step factor in (0, 100] (default 1.0 with --step-scale best, 0.01 with span)")
    p.add_argument("--beta", type=bounded_float(1.0, 2.0, ""), default=1.5, help="Lévy exponent in [1, 2]")
    p.add_argument("--step-scale", choices=("span", "best"), default="best",
                   help="best: Yang and Deb's reference step alpha x L x (X - X_best) (default); "
                        "span: a fixed step alpha x L x the bounds' span")
    p.add_argument("--seed", type=non_negative_int, default=1, help="optimiser and road seed")
    p.add_argument("--evaluator", choices=EVALUATORS, default="spectral",
                   help="spectral: exact stationary RMS (default); time: the 30 s drive through "
                        "the nonlinear plant")
    p.add_argument("--speed", type=bounded_float(0.0, MAX_SPEED_KMH, "km/h", open_low=True), default=60.0,
                   metavar="KMH", help="vehicle speed, in (0, 250] km/h (default 60, the paper's)")
    p.add_argument("--stroke-limit", type=bounded_float(0.0, 1.0, "m", open_low=True), default=None, metavar="M",
                   help="maximum suspension stroke f_sd (default: limits.yaml)")
    p.add_argument("--no-radial-force", action="store_true", help="without the SRM's unbalanced radial force")
    p.add_argument("--no-compare", action="store_true",
                   help="skip differential evolution on the same budget")
    p.add_argument("--quiet", action="store_true", help="no per-generation progress")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="with --evaluator time: a running Dask scheduler (tcp://host:8786) that evaluates each "
                        "generation's candidates; 'local': a local cluster (--workers); default: in this process")
    p.add_argument("--workers", type=bounded_int(1, MAX_WORKERS), default=None, metavar="N",
                   help="worker processes of --scheduler local (default: one per CPU)")
    return p


def _verify(problem: MatchingProblem, before: DvaParameters, after: DvaParameters,
            seed: int) -> dict[str, Any]:
    """Before/after on the paper's drive through the nonlinear plant (Table 4's layout)."""
    config = PlantConfig(before, problem.srm, problem.speed)
    road = drive_profile(PAPER_DRIVE, problem.speed, seed=seed)
    segs = segments_for(PAPER_DRIVE, config.dt)
    rms = run_batch(config, [before, after], road, duration=30.0, segments=segs).segment_rms
    return {road_class: {"before": dict(zip(paper.OUTPUTS, map(float, rms[0, r]))),
                         "after": dict(zip(paper.OUTPUTS, map(float, rms[1, r])))}
            for r, road_class in enumerate(problem.roads)}


def _plot(path: Path, cs: list[Generation], de: DeResult | None) -> Path:
    de_evals = de.population * np.arange(2, len(de.history) + 2, dtype=float) if de is not None and de.history else None
    return plot_convergence(path, np.array([g.evaluations for g in cs]), np.array([g.best_objective for g in cs]),
                            np.array([g.mean_objective for g in cs]), de_evals,
                            np.asarray(de.history) if de_evals is not None and de is not None else None)


def _markdown(res: dict[str, Any]) -> str:
    before, after = res["before"], res["after"]
    lines = ["# Optimal matching results", "",
             f"Evaluator: {res['evaluator']}; {res['settings']['nests']} nests x "
             f"{res['settings']['iterations']} iterations; {res['evaluations']} evaluations in "
             f"{res['wall_time_s']:.1f} s; stroke limit {res['stroke_limit_m']} m.", "",
             "## Parameters (Table 3)", "",
             "| parameter | before | after (this run) | paper after |", "|---|---|---|---|"]
    for v in VARIABLES:
        lines.append(f"| {v} | {before[v]:.0f} | {after[v]:.0f} | {paper.TABLE3[v]:.0f} |")
    lines += ["", f"Objective S: before 1.000, after {res['objective']:.4f} (feasible: "
                  f"{res['violation'] == 0}); the paper's Table 3 scores {res['paper_objective']:.4f} "
                  "on this objective.", "",
              "## RMS before/after on the paper's drive, nonlinear plant (Table 4)", "",
              "| road | metric | before | after | change | paper before | paper after |",
              "|---|---|---|---|---|---|---|"]
    for road, rows in res["verification"].items():
        for k in paper.OUTPUTS:
            b, a = rows["before"][k], rows["after"][k]
            pb, pa = paper.TABLE4[(road, "before")][k], paper.TABLE4[(road, "after")][k]
            lines.append(f"| {road} | {k} | {b:.4g} | {a:.4g} | {100 * (a / b - 1):+.1f} % | {pb:.4g} | {pa:.4g} |")
    if res.get("differential_evolution"):
        de = res["differential_evolution"]
        lines += ["", "## Same budget, scipy differential evolution", "",
                  f"DE best {de['best_score']:.5f} after {de['evaluations']} evaluations; "
                  f"cuckoo search {res['objective']:.5f} after {res['evaluations']}."]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class OptimizeRun:
    """What one ``optimize`` run computed."""

    problem: MatchingProblem
    settings: CuckooSettings
    base: DvaParameters
    result: CuckooResult
    de: DeResult | None
    wall: float  # s


def compute(args: argparse.Namespace) -> OptimizeRun:
    """Cuckoo search (and, unless --no-compare, DE on the same budget) for the parsed options."""
    settings = CuckooSettings(nests=args.nests, iterations=args.iterations, pa=args.pa,
                              alpha=args.alpha, beta=args.beta, seed=args.seed, step_scale=args.step_scale)
    stroke = args.stroke_limit or load_limits().stroke_limit
    srm = None if args.no_radial_force else load_srm_parameters()
    base = default_parameters("dva")
    assert isinstance(base, DvaParameters)
    engine = None
    if args.scheduler is not None or args.workers is not None:
        if args.evaluator != "time":
            raise ConfigError("--scheduler and --workers spread the time evaluator: give --evaluator time "
                              "(the spectral one takes seconds in process)")
        engine = Engine(None if args.scheduler in (None, "local") else args.scheduler, args.workers,
                        quiet=True)
        if not args.quiet:
            print(f"optimize: candidates evaluated on {engine.where}", file=sys.stderr, flush=True)
    problem = MatchingProblem(base, srm, args.speed / 3.6, stroke, evaluator=args.evaluator, seed=args.seed,
                              batches=EngineBatches(engine) if engine is not None else None)
    try:
        return _search(args, settings, problem, base)
    finally:
        if engine is not None:
            engine.close()


def _search(args: argparse.Namespace, settings: CuckooSettings, problem: MatchingProblem,
            base: DvaParameters) -> OptimizeRun:
    start = time.perf_counter()

    def progress(g: Generation) -> None:
        if not args.quiet:
            state = "feasible" if g.best_violation <= 0 else f"violation {g.best_violation:.3g}"
            print(f"optimize: generation {g.index:3d}/{settings.iterations}  best S = "
                  f"{g.best_objective:.5f} ({state})  evaluations {g.evaluations}  "
                  f"{time.perf_counter() - start:6.1f} s", file=sys.stderr, flush=True)

    result = cuckoo_search(problem, problem.lower, problem.upper, settings, progress)
    wall = time.perf_counter() - start
    de = None
    if not args.no_compare:
        if not args.quiet:
            print(f"optimize: differential evolution on the same {result.evaluations} evaluations",
                  file=sys.stderr, flush=True)
        phases = Phases("optimize", args.quiet)
        with phases.phase("differential evolution"):
            de = run_differential_evolution(problem, problem.lower, problem.upper,
                                            evaluations=result.evaluations, population=settings.nests,
                                            seed=args.seed,
                                            progress=lambda done, total, _: phases.step(done, total, "evaluations"))
    return OptimizeRun(problem, settings, base, result, de, wall)


def summarise(run: OptimizeRun, evaluator: str, seed: int) -> dict[str, Any]:
    """The run as a JSON-ready dict (results.json)."""
    problem, result, de = run.problem, run.result, run.de
    after = problem.params_of(result.best_x)
    paper_objective = float(problem.evaluate(np.array([[paper.TABLE3[v] for v in VARIABLES]])).objective[0])
    return {
        "evaluator": evaluator, "settings": asdict(run.settings), "wall_time_s": run.wall,
        "evaluations": result.evaluations, "objective": result.best_objective,
        "violation": result.best_violation, "stroke_limit_m": problem.stroke_limit,
        "before": {v: getattr(run.base, v) for v in VARIABLES},
        "after": {v: getattr(after, v) for v in VARIABLES},
        "paper_objective": paper_objective,
        "verification": _verify(problem, run.base, after, seed),
        "differential_evolution": None if de is None else {
            "best_score": de.best_score, "evaluations": de.evaluations,
            "best_x": dict(zip(VARIABLES, map(float, de.best_x)))},
    }


def write_outputs(out: Path, run: OptimizeRun, res: dict[str, Any]) -> None:
    """convergence.csv (and _de.csv), convergence.png, best_params.yaml, results.json/.md."""
    with open(out / "convergence.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["generation", "evaluations", "best_objective", "best_violation", "mean_objective"])
        for g in run.result.history:
            writer.writerow([g.index, g.evaluations, g.best_objective, g.best_violation, g.mean_objective])
    if run.de is not None:
        with open(out / "convergence_de.csv", "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(["de_generation", "evaluations", "best_score"])
            for i, score in enumerate(run.de.history, start=1):
                writer.writerow([i, (i + 1) * run.de.population, score])
    _plot(out / "convergence.png", run.result.history, run.de)
    (out / "best_params.yaml").write_text(
        "# optimize: cuckoo-search optimum (N/m, N s/m); use with simulate --params\n"
        + yaml.safe_dump({v: round(float(res["after"][v]), 3) for v in VARIABLES}, sort_keys=False),
        encoding="utf-8")
    (out / "results.json").write_text(json.dumps(jsonable(res), indent=2), encoding="utf-8")
    (out / "results.md").write_text(_markdown(res), encoding="utf-8")


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    make_out_dir(args.out)
    run = compute(args)
    res = summarise(run, args.evaluator, args.seed)
    write_outputs(args.out, run, res)
    print(_markdown(res))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_command("optimize", lambda: _main(argv))


if __name__ == "__main__":
    sys.exit(main())
