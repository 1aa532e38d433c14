"""``tune``: Pareto tuning of the hybrid skyhook/groundhook coefficients (paper eq. 36).

Writes into ``--out`` (default: the current directory): pareto.csv and pareto.png (like
Fig. 5, with the clipped-optimal LQR front and the paper's point), gains.yaml (the chosen
design, loadable by ``simulate --gains`` and the controller node), psd.png (like Fig. 8),
time_response.png (like Fig. 7), results.md and results.json (Table 5 beside the paper).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .. import paper
from ..control import LQR_KEYS
from ..errors import ConfigError
from ..laws import GAIN_NAMES, HYBRID
from ..limits import Limits, load_limits
from ..lqr import LqrWeights
from ..parameters import apply_overrides, default_parameters, read_flat_overrides
from ..plant import PlantConfig
from ..plots import Trace, plot_psd, plot_time_series
from ..roads import RoadProfile, iso8608_profile
from ..scenario import with_damper_limits
from ..simulation import Control, run
from ..srm import load_srm_parameters
from ..tuning import ParetoFront, TuningProblem, best_all_round, choose_design, lqr_front, tune_hybrid
from .common import CommandParser, jsonable, make_out_dir, non_negative_int, positive_float, run_command

__all__ = ["TuneRun", "build_parser", "compute", "main", "summarise", "write_outputs"]
KEYS = paper.OUTPUTS


def build_parser() -> CommandParser:
    p = CommandParser(prog="tune", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("."), metavar="DIR")
    p.add_argument("--params", type=Path, metavar="FILE",
                   help="passive design (flat YAML); default: the paper's Table 3 optimum")
    p.add_argument("--population", type=non_negative_int, default=60)
    p.add_argument("--generations", type=non_negative_int, default=40)
    p.add_argument("--duration", type=positive_float("s"), default=30.0, metavar="S",
                   help="seconds of C road per evaluation (default 30)")
    p.add_argument("--speed", type=positive_float("km/h"), default=60.0, metavar="KMH")
    p.add_argument("--seed", type=non_negative_int, default=1, help="road and NSGA-II seed")
    p.add_argument("--check-seeds", type=non_negative_int, default=8,
                   help="fresh road seeds the chosen design is re-checked on (10 s each)")
    p.add_argument("--quiet", action="store_true")
    return p


def _plot_front(path: Path, hybrid: ParetoFront, lqr: ParetoFront, passive: np.ndarray, chosen: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def imp(rms: np.ndarray) -> np.ndarray:
        return np.asarray(100 * (1 - rms / passive[None, :]))

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    ev = imp(hybrid.evaluated_rms[np.all(np.isfinite(hybrid.evaluated_rms), axis=1)])
    ax.scatter(ev[:, 0], ev[:, 1], s=3, c="0.8", label="hybrid, all evaluated")
    h = imp(hybrid.rms)
    ax.plot(h[:, 0], h[:, 1], "o-", ms=3, label="hybrid Pareto front (NSGA-II)")
    q = imp(lqr.rms)
    ax.plot(q[lqr.feasible, 0], q[lqr.feasible, 1], "s--", ms=3, label="clipped-optimal (LQR) front")
    ax.plot(h[chosen, 0], h[chosen, 1], "r*", ms=14, label="chosen: max of the worst improvement")
    ax.plot(paper.TABLE5_IMPROVEMENT["SMA"], paper.TABLE5_IMPROVEMENT["TD"], "kx", ms=10, mew=2,
            label="paper Table 5")
    ax.plot(0, 0, "k+", ms=10, label="passive (optimised)")
    ax.set_xlabel("SMA improvement over passive (%)")
    ax.set_ylabel("TD improvement over passive (%)")
    ax.set_title("Pareto front, C road 60 km/h (cf. paper Fig. 5)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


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
    chosen: int
    improvement: np.ndarray
    all_round_gains: np.ndarray
    all_round: np.ndarray
    check_seeds: list[int]
    check_improvement: np.ndarray
    limits: Limits
    wall: float  # s

    @property
    def gains(self) -> dict[str, float]:
        return dict(zip(GAIN_NAMES, map(float, self.front.gains[self.chosen])))


def compute(args: argparse.Namespace) -> TuneRun:
    """NSGA-II front, LQR front, the chosen design and its check on fresh roads."""
    if args.population < 4 or args.generations < 1:
        raise ConfigError("--population must be >= 4 and --generations >= 1")
    design = read_flat_overrides(args.params) if args.params else paper.TABLE3
    params = apply_overrides(default_parameters("dva"), design)
    limits = load_limits()
    config = with_damper_limits(PlantConfig(params, load_srm_parameters(), args.speed / 3.6))
    road = iso8608_profile("C", args.duration * config.speed, seed=args.seed)
    problem = TuningProblem(config, road, args.duration, limits)
    start = time.perf_counter()

    def progress(gen: int, total: int, front_size: int) -> None:
        if not args.quiet:
            print(f"tune: generation {gen:3d}/{total}  front {front_size:3d} points  "
                  f"{time.perf_counter() - start:6.1f} s", file=sys.stderr, flush=True)

    passive = problem.passive()
    front = tune_hybrid(problem, population=args.population, generations=args.generations, seed=args.seed,
                        progress=progress)
    if len(front.rms) == 0:
        raise ConfigError("no feasible hybrid design found: relax the limits or widen the search")
    lqr = lqr_front(problem, np.geomspace(0.05, 20, 14), LqrWeights(rho_mgd=2.0))
    chosen, improvement = choose_design(front, passive)
    all_round_gains, all_round = best_all_round(problem, passive, seed=args.seed)
    seeds = [args.seed + 1000 + i for i in range(args.check_seeds)]
    check_imp = _check_on_fresh_roads(config, tuple(map(float, front.gains[chosen])), seeds)
    return TuneRun(config, road, args.duration, design, passive, front, lqr, chosen, improvement, all_round_gains,
                   all_round, seeds, check_imp, limits, time.perf_counter() - start)


def _check_on_fresh_roads(config: PlantConfig, gains: tuple[float, ...], seeds: list[int]) -> np.ndarray:
    """Improvement (%) of the chosen gains over passive on fresh 10 s C roads (seeds not tuned on)."""
    if not seeds:
        return np.full(4, np.nan)
    check: dict[str, list[np.ndarray]] = {"passive": [], "hybrid": []}
    for s in seeds:
        r = iso8608_profile("C", 10 * config.speed, seed=s)
        check["passive"].append(run(config, r, duration=10.0, record=False).overall.as_array())
        check["hybrid"].append(run(config, r, duration=10.0, record=False,
                                   control=Control(HYBRID, gains)).overall.as_array())
    ms = {k: np.sqrt(np.mean(np.square(v), axis=0)) for k, v in check.items()}
    return 100 * (1 - ms["hybrid"] / ms["passive"])  # type: ignore[no-any-return]


def summarise(t: TuneRun) -> dict[str, Any]:
    """The run as a JSON-ready dict (results.json)."""
    front, lqr = t.front, t.lqr
    return {
        "passive_design": t.design, "gains": t.gains, "rule": "max over the feasible front of the smallest "
        "improvement among SMA, TD, SD, MGD", "wall_time_s": t.wall,
        "passive": dict(zip(KEYS, map(float, t.passive))),
        "hybrid": dict(zip(KEYS, map(float, front.rms[t.chosen]))),
        "improvement": dict(zip(KEYS, map(float, t.improvement))),
        "check_seeds": t.check_seeds, "check_improvement": dict(zip(KEYS, map(float, t.check_improvement))),
        "limits": {"stroke_limit_m": t.limits.stroke_limit, "gap_limit_m": t.limits.gap_limit},
        "constraints_met": bool(front.feasible[t.chosen]),
        "paper_improvement": paper.TABLE5_IMPROVEMENT,
        "best_all_round": {"gains": dict(zip(GAIN_NAMES, map(float, t.all_round_gains))),
                           "improvement": dict(zip(KEYS, map(float, t.all_round)))},
        "lqr_front": [{"rho_td": float(w), **dict(zip(KEYS, map(float, r))), "feasible": bool(f)}
                      for w, r, f in zip(lqr.gains, lqr.rms, lqr.feasible)],
    }


def _markdown(t: TuneRun, res: dict[str, Any]) -> str:
    return (f"# Hybrid tuning results\n\nChosen by: {res['rule']}. Constraints met: {res['constraints_met']}. "
            f"{len(t.front.rms)} front points; {t.wall:.1f} s.\n\nGains (N s/m): "
            + ", ".join(f"{k} = {v:.0f}" for k, v in t.gains.items()) + "\n\n" + _table5(res) + "\n\n"
            "Best all-round hybrid design by a direct search (maximise the worst of the four improvements): "
            + ", ".join(f"{k} {v:.1f} %" for k, v in res["best_all_round"]["improvement"].items()) + "\n")


def write_outputs(out: Path, t: TuneRun, res: dict[str, Any]) -> None:
    """pareto.csv/png, psd.png, time_response.png, gains.yaml, results.json/.md."""
    with open(out / "pareto.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["law", *GAIN_NAMES, "lqr_rho_td", *KEYS, "feasible", "chosen"])
        for i, (g, r) in enumerate(zip(t.front.gains, t.front.rms)):
            writer.writerow(["hybrid", *g, "", *r, True, i == t.chosen])
        for w, r, ok in zip(t.lqr.gains, t.lqr.rms, t.lqr.feasible):
            writer.writerow(["clipped-optimal", *[""] * 5, w, *r, ok, False])
    _plot_front(out / "pareto.png", t.front, t.lqr, t.passive, t.chosen)
    config = t.config
    dampers = config.model.damper_names
    traces = []
    for label, control in (("passive", Control()), ("hybrid", Control(HYBRID, tuple(t.gains.values())))):
        r = run(config, t.road, duration=t.duration, control=control)
        traces.append(Trace(label, r.times, r.outputs, r.times, r.coefficients, dampers))
    plot_time_series(traces, out / "time_response.png", title="Time responses, tuning road (cf. paper Fig. 7)")
    plot_psd(traces, out / "psd.png", title="PSD of the responses, tuning road (cf. paper Fig. 8)")
    _write_gains(out / "gains.yaml", t.gains, res)
    (out / "results.json").write_text(json.dumps(jsonable(res), indent=2), encoding="utf-8")
    (out / "results.md").write_text(_markdown(t, res), encoding="utf-8")


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    make_out_dir(args.out)
    t = compute(args)
    res = summarise(t)
    write_outputs(args.out, t, res)
    print(_markdown(t, res))
    return 0


def _write_gains(path: Path, gains: dict[str, float], res: dict[str, Any]) -> None:
    lqr = LqrWeights(rho_mgd=2.0)
    body = {**{k: round(v, 1) for k, v in gains.items()},
            **dict(zip(LQR_KEYS, (1.0, lqr.rho_mgd, lqr.rho_sd, lqr.r)))}
    header = ("# tune: hybrid gains (N s/m) chosen on the Pareto front by the rule:\n"
              f"#   {res['rule']}\n"
              "# improvements against passive (%): " + ", ".join(f"{k} {v:.1f}" for k, v in res["improvement"].items())
              + "\n# lqr_*: weights of the clipped-optimal reference law\n")
    path.write_text(header + yaml.safe_dump(body, sort_keys=False), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    return run_command("tune", lambda: _main(argv))


if __name__ == "__main__":
    sys.exit(main())
