"""``tune``: Pareto tuning of the hybrid skyhook/groundhook coefficients (paper eq. 36).

``--law hybrid`` (default) tunes the semi-active hybrid law (eq. 35, dissipative dampers);
``--law preview`` the preview law's four weights for ``--preview`` s of road ahead (beyond the
paper: a differential evolution of ``--evaluations`` runs, then the fresh-road check; it writes
gains.yaml, the shipped gains with these weights, results.json and results.md);
``--law hybrid-ideal`` the ideal hybrid law (eq. 33's forces, actuators beside passive
dampers), and reports the price of its figures: how often each actuator injects power,
P(F v < 0), and its force RMS beside the passive dampers' on the same road.

Writes into ``--out`` (default: the current directory): pareto.csv and pareto.png (like
Fig. 5, with the clipped-optimal LQR front and the paper's point), gains.yaml (the chosen
design, loadable by ``simulate --gains`` and the controller node), psd.png (like Fig. 8),
time_response.png (like Fig. 7), bound.png (the hybrid and clipped-optimal designs against
the active H2 bound and the paper's point), results.md and results.json (Table 5 beside the
paper, the bound, the sensitivity to the damper ranges and the passive baseline).

The design chosen (``--rule``): "closest" (default), the largest worst ratio of improvement
to the paper's Table 5 improvement over the four indices; "max-min", the largest worst
improvement. It is the better, by the rule, of the four-objective NSGA-II front's best point
and a direct search of the rule (differential evolution).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from iwm_core import paper
from iwm_core.cli.common import (
    MAX_SPEED_KMH,
    CommandParser,
    Phases,
    bounded_float,
    bounded_int,
    jsonable,
    make_out_dir,
    non_negative_int,
    run_command,
)
from iwm_core.control.gains import LQR_KEYS, lqr_vector
from iwm_core.control.law_ids import CLIPPED_OPTIMAL, GAIN_NAMES, LAW_IDS
from iwm_core.control.lqr import LqrWeights
from iwm_core.control.spec import Control
from iwm_core.errors import ConfigError
from iwm_core.optimize.checks import active_bound_report, best_lqr_weights, improvement_on_fresh_roads, sensitivity
from iwm_core.optimize.tuning import (
    PAPER_TARGET,
    RULES,
    ParetoFront,
    TuningProblem,
    best_all_round,
    choose_design,
    clipped_optimal_search,
    lqr_front,
    rule_score,
    tune_hybrid,
)
from iwm_core.physics.limits import Limits, load_limits
from iwm_core.physics.metrics import slot_report
from iwm_core.physics.parameters import apply_overrides, default_parameters, read_flat_overrides
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import RoadProfile, iso8608_profile
from iwm_core.physics.srm import load_srm_parameters
from iwm_core.plots import Trace, plot_bound, plot_front, plot_psd, plot_time_series
from iwm_core.sim.scenario import for_law, with_damper_limits
from iwm_core.sim.simulation import RunResult, run

__all__ = ["TuneRun", "actuator_report", "build_parser", "compute", "main", "summarise", "tuning_road_runs",
           "write_outputs"]
KEYS = paper.OUTPUTS


def build_parser() -> CommandParser:
    p = CommandParser(prog="tune", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("."), metavar="DIR",
                   help="output folder: gains.yaml, results.json/.md and the plots (default: the current one)")
    p.add_argument("--params", type=Path, metavar="FILE",
                   help="passive design (flat YAML); default: the paper's Table 3 optimum")
    p.add_argument("--population", type=bounded_int(0, 2000), default=60, help="in [0, 2000]")
    p.add_argument("--generations", type=bounded_int(0, 10_000), default=40, help="in [0, 10000]")
    p.add_argument("--duration", type=bounded_float(0.0, 600.0, "s", open_low=True), default=30.0, metavar="S",
                   help="seconds of C road per evaluation, in (0, 600] (default 30)")
    p.add_argument("--speed", type=bounded_float(0.0, MAX_SPEED_KMH, "km/h", open_low=True), default=60.0,
                   metavar="KMH", help="vehicle speed, in (0, 250] km/h (default 60, the paper's)")
    p.add_argument("--seed", type=non_negative_int, default=1, help="road and NSGA-II seed")
    p.add_argument("--check-seeds", type=bounded_int(0, 1000), default=8,
                   help="fresh road seeds the chosen design is re-checked on, in [0, 1000]")
    p.add_argument("--check-duration", type=bounded_float(0.0, 3600.0, "s", open_low=True), default=60.0,
                   metavar="S", help="seconds of C road per fresh-seed check, in (0, 3600] (default 60, the check "
                                     "of record)")
    p.add_argument("--rule", choices=tuple(RULES), default="closest",
                   help="how the design is chosen: closest (to Table 5, default) or max-min")
    p.add_argument("--objectives", type=int, choices=(2, 4), default=4,
                   help="NSGA-II objectives: 4 (SMA, TD, SD, MGD; default) or 2 (eq. 36: SMA, TD)")
    p.add_argument("--law", choices=("hybrid", "hybrid-ideal", "preview"), default="hybrid",
                   help="the law tuned: hybrid (semi-active, eq. 35; default), hybrid-ideal (force actuators, "
                        "eq. 33) or preview (the preview LQR's weights, beyond the paper)")
    p.add_argument("--preview", type=bounded_float(0.0, 2.0, "s"), default=0.5, metavar="S",
                   help="--law preview: seconds of road the law sees ahead, in [0, 2] (default 0.5)")
    p.add_argument("--lag", type=bounded_float(0.0, 0.1, "s"), default=0.0, metavar="S",
                   help="--law preview: the dampers' first-order lag (s) tuned and checked with, in [0, 0.1] "
                        "(default 0)")
    p.add_argument("--evaluations", type=bounded_int(20, 100_000), default=400,
                   help="--law preview: runs of the weights' search, in [20, 100000] (default 400)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return p


def _improvement(rms: np.ndarray, passive: np.ndarray) -> np.ndarray:
    """Rows of RMS (m/s^2, m) as improvements over ``passive`` (%), one row per design."""
    return np.asarray(100 * (1 - np.asarray(rms, float).reshape(-1, 4) / passive[None, :]))


def _plot_front(path: Path, t: TuneRun) -> Path:
    evaluated = _improvement(t.front.evaluated_rms, t.passive)
    return plot_front(path, _improvement(t.front.rms, t.passive), _improvement(t.lqr.rms[t.lqr.feasible], t.passive),
                      t.improvement, PAPER_TARGET, evaluated, road=_road_label(t))


def _plot_bound(path: Path, t: TuneRun) -> Path:
    active = np.asarray(t.active.get("sweep_improvement", np.zeros((0, 4))), float)
    clipped = _improvement(t.clipped.rms[t.clipped.feasible], t.passive) if t.clipped is not None else np.zeros((0, 4))
    closest = np.array([t.active["closest_improvement"][k] for k in KEYS]) if t.active else None
    return plot_bound(path, active, _improvement(t.front.rms, t.passive), clipped, t.improvement, closest,
                      PAPER_TARGET, road=_road_label(t))


def _road_label(t: TuneRun) -> str:
    return f"{t.duration:g} s of C road, {t.config.speed * 3.6:g} km/h"  # tune always tunes on class C


def _table5(res: dict[str, Any]) -> str:
    lines = ["| metric | paper passive | paper hybrid | paper improvement | our passive | our hybrid | "
             "our improvement | fresh seeds improvement |", "|---|---|---|---|---|---|---|---|"]
    for k in KEYS:
        lines.append(f"| {k} | {paper.TABLE5['passive'][k]:.4g} | {paper.TABLE5['hybrid'][k]:.4g} | "
                     f"{paper.TABLE5_IMPROVEMENT[k]:.2f} % | {res['passive'][k]:.4g} | {res['hybrid'][k]:.4g} | "
                     f"{res['improvement'][k]:.2f} % | {res['check_improvement'][k]:.2f} % |")
    return "\n".join(lines)


@dataclass(frozen=True)
class TuneRun:
    """What one ``tune`` run computed."""

    config: PlantConfig
    road: RoadProfile
    duration: float  # s of the tuning road
    design: dict[str, float]
    passive: np.ndarray
    front: ParetoFront
    lqr: ParetoFront
    chosen: int  # the front's best point by the rule
    improvement: np.ndarray  # of the design chosen (%)
    all_round_gains: np.ndarray  # the direct search's gains
    all_round: np.ndarray  # and improvements (%)
    check_seeds: list[int]
    check_improvement: np.ndarray
    limits: Limits
    wall: float  # s
    rule: str = "closest"
    chosen_gains: np.ndarray = field(default_factory=lambda: np.zeros(5))
    chosen_from: str = "front"  # or "direct search"
    clipped: ParetoFront | None = None  # clipped-optimal: every LQR weight set the search evaluated
    active: dict[str, Any] = field(default_factory=dict)  # the active H2 bound
    sensitivity: list[dict[str, Any]] = field(default_factory=list)
    check_duration: float = 60.0
    objectives: int = 4
    law: str = "hybrid"
    actuators: list[dict[str, Any]] = field(default_factory=list)  # per damper slot: force RMS, power injected
    clipped_weights: LqrWeights = field(default_factory=LqrWeights)  # the clipped-optimal search's best
    clipped_check: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))  # its fresh-seed improvement (%)

    @property
    def law_config(self) -> PlantConfig:
        """The plant the tuned law runs on (``config`` is the semi-active one of the LQR laws)."""
        return for_law(self.config, self.law)

    @property
    def control(self) -> Control:
        return Control(LAW_IDS[self.law], tuple(map(float, self.chosen_gains)))

    @property
    def gains(self) -> dict[str, float]:
        return dict(zip(GAIN_NAMES, map(float, self.chosen_gains)))


def compute(args: argparse.Namespace) -> TuneRun:
    """NSGA-II front, LQR front, the chosen design and its check on fresh roads."""
    if args.population < 4 or args.generations < 1:
        raise ConfigError("--population must be >= 4 and --generations >= 1")
    design = read_flat_overrides(args.params) if args.params else paper.TABLE3
    params = apply_overrides(default_parameters("dva"), design)
    limits = load_limits()
    config = with_damper_limits(PlantConfig(params, load_srm_parameters(), args.speed / 3.6))
    road = iso8608_profile("C", args.duration * config.speed, seed=args.seed)
    problem = TuningProblem(for_law(config, args.law), road, args.duration, limits, LAW_IDS[args.law])
    semi_active = TuningProblem(config, road, args.duration, limits)  # the clipped-optimal law's
    start = time.perf_counter()
    phases = Phases("tune", args.quiet)

    def progress(gen: int, total: int, front_size: int) -> None:
        phases.say(f"NSGA-II generation {gen:3d}/{total}, front {front_size:3d} points")

    with phases.phase(f"passive reference, {args.duration:g} s of C road"):
        passive = problem.passive()
    front = tune_hybrid(problem, population=args.population, generations=args.generations, seed=args.seed,
                        progress=progress, objectives=args.objectives)
    if len(front.rms) == 0:
        raise ConfigError(f"no feasible {args.law} design found: relax the limits or widen the search")
    with phases.phase(f"clipped-optimal: full-state LQR weights searched by the {args.rule} rule "
                      "(differential evolution)"):
        clipped = clipped_optimal_search(semi_active, passive, seed=args.seed, rule=args.rule,
                                         progress=lambda done, total: phases.step(done, total, "runs"))
        clipped_weights = best_lqr_weights(clipped, passive, args.rule)
        lqr = lqr_front(semi_active, np.geomspace(0.05, 20, 14), clipped_weights)
    chosen, improvement = choose_design(front, passive, args.rule)
    with phases.phase(f"direct search of the gains by the {args.rule} rule (differential evolution)"):
        all_round_gains, all_round = best_all_round(problem, passive, seed=args.seed, rule=args.rule,
                                                    progress=lambda done, total: phases.step(done, total, "runs"))
    chosen_gains, chosen_from = front.gains[chosen], "front"
    if rule_score(all_round, args.rule)[0] > rule_score(improvement, args.rule)[0]:
        chosen_gains, improvement, chosen_from = all_round_gains, all_round, "direct search"
    phases.say(f"chosen from the {chosen_from}")
    seeds = [args.seed + 1000 + i for i in range(args.check_seeds)]
    with phases.phase(f"check on {len(seeds)} fresh roads of {args.check_duration:g} s"):
        check_imp = improvement_on_fresh_roads(problem.config, Control(problem.law, tuple(map(float, chosen_gains))),
                                          seeds, args.check_duration)
        clipped_control = Control(CLIPPED_OPTIMAL, tuple(lqr_vector(config, clipped_weights)))
        clipped_check = improvement_on_fresh_roads(config, clipped_control, seeds, args.check_duration)
    with phases.phase("the active H2 bound (linearised plant, weights swept)"):
        active = active_bound_report(config, args.seed)
    with phases.phase("sensitivity to what the paper left open"):
        variants = sensitivity(problem, tuple(map(float, chosen_gains)))
    return TuneRun(config, road, args.duration, design, passive, front, lqr, chosen, improvement, all_round_gains,
                   all_round, seeds, check_imp, limits, time.perf_counter() - start, args.rule, chosen_gains,
                   chosen_from, clipped, active, variants, args.check_duration, args.objectives, args.law,
                   clipped_weights=clipped_weights, clipped_check=clipped_check)


def tuning_road_runs(t: TuneRun) -> dict[str, RunResult]:
    """The passive design and the chosen law on the tuning road, recorded: what the time and
    PSD plots show and the slots' report is made of (run once for both)."""
    config = t.law_config
    return {label: run(config, t.road, duration=t.duration, control=control)
            for label, control in (("passive", Control()), (t.law, t.control))}


def actuator_report(t: TuneRun, runs: dict[str, RunResult]) -> list[dict[str, Any]]:
    """``metrics.slot_report`` of the chosen law against the passive design on the tuning road."""
    law, passive = runs[t.law], runs["passive"]
    assert law.forces is not None and law.velocities is not None and passive.forces is not None
    return slot_report(t.law_config.model.damper_names, law.forces, law.velocities, passive.forces)


def summarise(t: TuneRun) -> dict[str, Any]:
    """The run as a JSON-ready dict (results.json)."""
    lqr = t.lqr

    def ratio(improvement: Any) -> float:
        return float(rule_score(np.array([improvement[k] for k in KEYS]), "closest")[0])

    closest_clipped = None
    if t.clipped is not None and t.clipped.feasible.any():
        i, imp = choose_design(t.clipped, t.passive, "closest")
        closest_clipped = {"weights": dict(zip(("rho_td", "rho_mgd", "rho_sd", "r"), map(float, t.clipped.gains[i]))),
                           "improvement": dict(zip(KEYS, map(float, imp))),
                           "ratio": float(rule_score(imp[None], "closest")[0])}
    improvement = dict(zip(KEYS, map(float, t.improvement)))
    hybrid_rms = t.passive * (1 - t.improvement / 100)
    return {
        "law": t.law, "actuation": t.law_config.actuation, "actuators": t.actuators,
        "passive_design": t.design, "gains": t.gains, "rule": RULES[t.rule], "rule_id": t.rule,
        "chosen_from": t.chosen_from, "wall_time_s": t.wall,
        "ratio_to_paper": {"chosen": ratio(improvement),
                           "chosen_fresh_seeds": ratio(dict(zip(KEYS, map(float, t.check_improvement)))),
                           "clipped_optimal": closest_clipped["ratio"] if closest_clipped else None,
                           "clipped_optimal_fresh_seeds": ratio(dict(zip(KEYS, map(float, t.clipped_check)))),
                           "active_bound": t.active.get("closest_ratio")},
        "clipped_optimal_closest": closest_clipped,
        "clipped_optimal_check_improvement": dict(zip(KEYS, map(float, t.clipped_check))),
        "active_bound": {k: v for k, v in t.active.items() if k != "sweep_improvement"},
        "sensitivity": t.sensitivity, "check_duration_s": t.check_duration,
        "passive": dict(zip(KEYS, map(float, t.passive))),
        "improvement": improvement,
        "hybrid": dict(zip(KEYS, map(float, hybrid_rms))),
        "check_seeds": t.check_seeds, "check_improvement": dict(zip(KEYS, map(float, t.check_improvement))),
        "limits": {"stroke_limit_m": t.limits.stroke_limit, "gap_limit_m": t.limits.gap_limit},
        "constraints_met": bool(t.limits.stroke_ok(hybrid_rms[2]) and t.limits.gap_ok(hybrid_rms[3])),
        "paper_improvement": paper.TABLE5_IMPROVEMENT,
        "best_all_round": {"gains": dict(zip(GAIN_NAMES, map(float, t.all_round_gains))),
                           "improvement": dict(zip(KEYS, map(float, t.all_round)))},
        "lqr_front": [{"rho_td": float(w), **dict(zip(KEYS, map(float, r))), "feasible": bool(f)}
                      for w, r, f in zip(lqr.gains, lqr.rms, lqr.feasible)],
    }


def _markdown(t: TuneRun, res: dict[str, Any]) -> str:
    r = res["ratio_to_paper"]
    active = res["active_bound"]
    lines = [f"# Tuning results: law {t.law} ({res['actuation']} dampers)\n\n"
             f"Chosen by: {res['rule']} (from the {res['chosen_from']}). "
             f"Constraints met: {res['constraints_met']}. {len(t.front.rms)} front points "
             f"({'four' if t.objectives == 4 else 'two'} objectives); {t.wall:.1f} s.\n",
             "Gains (N s/m): " + ", ".join(f"{k} = {v:.0f}" for k, v in t.gains.items()) + "\n", _table5(res), "",
             f"Fresh seeds: {len(t.check_seeds)} C roads of {t.check_duration:g} s (seeds "
             f"{', '.join(map(str, t.check_seeds)) or '-'}), improvement from the mean square over the seeds.\n",
             "Worst ratio of improvement to the paper's improvement over the four indices (1 = Table 5 reached "
             "in every index at once):\n", "| design | ratio |", "|---|---|",
             f"| {t.law}, chosen (tuning road) | {r['chosen']:.3f} |",
             f"| {t.law}, chosen (fresh seeds) | {r['chosen_fresh_seeds']:.3f} |"]
    if r["clipped_optimal"] is not None:
        lines.append(f"| clipped-optimal, full-state LQR weights searched (tuning road) | {r['clipped_optimal']:.3f} |")
        lines.append(f"| clipped-optimal, the same weights (fresh seeds) | {r['clipped_optimal_fresh_seeds']:.3f} |")
    if active:
        lines.append(f"| active H2 bound, ideal actuators, linearised plant | {active['closest_ratio']:.3f} |")
        lines.append("\nThe active bound's point closest to Table 5: "
                     + ", ".join(f"{k} {v:.1f} %" for k, v in active["closest_improvement"].items())
                     + (". The paper's point lies inside the bound: a controller acting at the two damper "
                        "locations can reach it on this model." if active["paper_inside"] else
                        ". The paper's point lies outside the bound: no controller acting at the two damper "
                        "locations reaches it on this model."))
    if t.actuators:
        lines += ["\nEach damper slot on the tuning road: its force RMS beside the passive damper's, and how often "
                  "it injects power (F v < 0: only an actuator can):\n",
                  "| slot | force RMS (N) | passive damper's (N) | P(F v < 0) |", "|---|---|---|---|"]
        lines += [f"| {a['slot']} | {a['force_rms_N']:.1f} | {a['passive_force_rms_N']:.1f} | "
                  f"{a['power_injected_fraction']:.3f} |" for a in t.actuators]
    lines += ["\nSensitivity of the chosen gains' improvement (tuning road, %) to what the paper left open:\n",
              "| variant | SMA | TD | SD | MGD |", "|---|---|---|---|---|"]
    lines += [f"| {row['variant']} | " + " | ".join(f"{row[k]:+.1f}" for k in KEYS) + " |"
              for row in res["sensitivity"]]
    return "\n".join(lines) + "\n"


def write_outputs(out: Path, t: TuneRun, res: dict[str, Any], runs: dict[str, RunResult] | None = None) -> None:
    """pareto.csv/png, psd.png, time_response.png, gains.yaml, results.json/.md."""
    with open(out / "pareto.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["law", *GAIN_NAMES, "lqr_rho_td", *KEYS, "feasible", "chosen"])
        for i, (g, r) in enumerate(zip(t.front.gains, t.front.rms)):
            writer.writerow([t.law, *g, "", *r, True, i == t.chosen])
        for w, r, ok in zip(t.lqr.gains, t.lqr.rms, t.lqr.feasible):
            writer.writerow(["clipped-optimal", *[""] * 5, w, *r, ok, False])
    _plot_front(out / "pareto.png", t)
    _plot_bound(out / "bound.png", t)
    dampers = t.law_config.model.damper_names
    traces = [Trace(label, r.times, r.outputs, r.times, r.coefficients, dampers)
              for label, r in (runs or tuning_road_runs(t)).items()]
    plot_time_series(traces, out / "time_response.png", title="Time responses, tuning road (cf. paper Fig. 7)")
    plot_psd(traces, out / "psd.png", title="PSD of the responses, tuning road (cf. paper Fig. 8)")
    _write_gains(out / "gains.yaml", t.gains, res, t.clipped_weights)
    (out / "results.json").write_text(json.dumps(jsonable(res), indent=2), encoding="utf-8")
    (out / "results.md").write_text(_markdown(t, res), encoding="utf-8")


def _tune_preview(args: argparse.Namespace) -> dict[str, Any]:
    """``--law preview``: the weights' search on the tuning road, its check on fresh roads, the files."""
    from iwm_core.control.gains import PREVIEW_KEYS, load_gains, preview_control
    from iwm_core.optimize.tuning import preview_search

    design = read_flat_overrides(args.params) if args.params else paper.TABLE3
    config = with_damper_limits(PlantConfig(apply_overrides(default_parameters("dva"), design),
                                            load_srm_parameters(), args.speed / 3.6, damper_lag_s=args.lag))
    problem = TuningProblem(config, iso8608_profile("C", args.duration * config.speed, seed=args.seed),
                            args.duration, load_limits())
    phases = Phases("tune", args.quiet)
    with phases.phase(f"passive reference, {args.duration:g} s of C road"):
        passive = problem.passive()
    with phases.phase(f"preview law, {args.preview:g} s ahead: its weights searched by the {args.rule} rule "
                      f"(differential evolution, {args.evaluations} runs)"):
        weights, improvement = preview_search(problem, passive, args.preview, evaluations=args.evaluations,
                                              seed=args.seed, rule=args.rule,
                                              progress=lambda done, total: phases.step(done, total, "runs"))
    seeds = [args.seed + 1000 + i for i in range(args.check_seeds)]
    with phases.phase(f"check on {len(seeds)} fresh roads of {args.check_duration:g} s"):
        check = improvement_on_fresh_roads(config, preview_control(config, weights), seeds, args.check_duration) \
            if seeds else np.full(4, np.nan)
    values = (weights.rho_td, weights.rho_sd, weights.rho_mgd, weights.r, weights.preview_s)
    res = {"law": "preview", "rule": args.rule, "preview_s": args.preview, "damper_lag_s": args.lag,
           "tuning_road_s": args.duration,
           "weights": dict(zip(PREVIEW_KEYS, map(float, values))),
           "improvement": dict(zip(KEYS, map(float, improvement))), "check_seeds": seeds,
           "check_duration_s": args.check_duration, "check_improvement": dict(zip(KEYS, map(float, check))),
           "check_worst_ratio": float(rule_score(check[None], "closest")[0]) if seeds else None,
           "command": " ".join(["tune", *sys.argv[1:]])}
    shipped = load_gains()
    body = {**{k: float(getattr(shipped, k)) for k in GAIN_NAMES},
            **dict(zip(LQR_KEYS, (shipped.lqr.rho_td, shipped.lqr.rho_mgd, shipped.lqr.rho_sd, shipped.lqr.r))),
            **{k: float(f"{v:.4g}") for k, v in res["weights"].items()}}
    header = (f"# tune --law preview: the preview law's weights ({args.preview:g} s ahead) by the rule {args.rule}\n"
              f"#   (written by: {res['command']}); the other gains are the shipped ones\n"
              "# improvements against passive (%), tuning road: "
              + ", ".join(f"{k} {v:.1f}" for k, v in res["improvement"].items())
              + f"\n#   fresh seeds ({len(seeds)} C roads of {args.check_duration:g} s): "
              + ", ".join(f"{k} {v:.1f}" for k, v in res["check_improvement"].items()) + "\n")
    (args.out / "gains.yaml").write_text(header + yaml.safe_dump(body, sort_keys=False), encoding="utf-8")
    (args.out / "results.json").write_text(json.dumps(jsonable(res), indent=2), encoding="utf-8")
    lines = [f"Preview law, {args.preview:g} s of road ahead, weights " + ", ".join(
        f"{k} {v:.4g}" for k, v in res["weights"].items() if k != "preview_s"), "",
        "| road | SMA | TD | SD | MGD | worst ratio to Table 5 |", "|---|---|---|---|---|---|",
        f"| tuning road ({args.duration:g} s, seed {args.seed}) | "
        + " | ".join(f"{improvement[i]:.2f} %" for i in range(4))
        + f" | {float(rule_score(improvement[None], 'closest')[0]):.3f} |"]
    if seeds:
        lines.append(f"| {len(seeds)} fresh roads of {args.check_duration:g} s | "
                     + " | ".join(f"{check[i]:.2f} %" for i in range(4)) + f" | {res['check_worst_ratio']:.3f} |")
    (args.out / "results.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return res


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    make_out_dir(args.out)
    if args.law == "preview":
        _tune_preview(args)
        return 0
    t = compute(args)
    runs = tuning_road_runs(t)
    t = replace(t, actuators=actuator_report(t, runs))
    res = summarise(t)
    res["command"] = " ".join(["tune", *(sys.argv[1:] if argv is None else argv)])
    write_outputs(args.out, t, res, runs)
    print(_markdown(t, res))
    return 0


def _write_gains(path: Path, gains: dict[str, float], res: dict[str, Any], lqr: LqrWeights) -> None:
    body = {**{k: round(v, 1) for k, v in gains.items()},
            **dict(zip(LQR_KEYS, (float(f"{w:.4g}") for w in (lqr.rho_td, lqr.rho_mgd, lqr.rho_sd, lqr.r))))}
    header = (f"# tune: {res['law']} gains (N s/m) chosen (from the {res['chosen_from']}) by the rule:\n"
              f"#   {res['rule']}\n"
              f"#   (written by: {res['command']})\n"
              "# improvements against passive (%), tuning road: "
              + ", ".join(f"{k} {v:.1f}" for k, v in res["improvement"].items())
              + f"\n#   fresh seeds ({len(res['check_seeds'])} C roads of {res['check_duration_s']:g} s): "
              + ", ".join(f"{k} {v:.1f}" for k, v in res["check_improvement"].items())
              + "\n# lqr_*: the clipped-optimal law's full-state LQR weights, searched by the same rule; fresh seeds: "
              + ", ".join(f"{k} {v:.1f}" for k, v in res["clipped_optimal_check_improvement"].items()) + "\n")
    path.write_text(header + yaml.safe_dump(body, sort_keys=False), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    return run_command("tune", lambda: _main(argv))


if __name__ == "__main__":
    sys.exit(main())
