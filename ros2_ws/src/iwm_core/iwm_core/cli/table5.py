"""``table5``: the paper's Table 5 setting, every law with its shipped gains, on fresh roads.

The setting of the paper's Table 5 by name: its Table 3 passive design, C roads at 60 km/h.
Runs the passive design, the semi-active hybrid (``config/gains.yaml``), the clipped-optimal
law (its LQR weights there too) and the ideal hybrid on force actuators
(``config/gains_hybrid_ideal.yaml``) on ``--seeds`` roads of ``--duration`` s that no tuning
used (1001-1008 by default), and prints each law's improvement over passive, from the mean
square over the seeds, and its worst ratio to the paper's. ``--bound`` adds the active H2
bound (the linearised plant, ideal actuators, full-state LQR closest to Table 5, about
2 min); the semi-active ceiling is ``ceiling``'s (one road, full preview, minutes).

Beyond the paper, ``--preview S ...`` adds the preview law (dissipative: clipped to what each
damper can give) seeing S s of road ahead, with the weights tuned for S (``config/preview_weights.yaml``,
``tune --law preview``; the shipped ones where none were), for each damper lag of
``--lag`` (s) and, with ``--noise M``, with M m RMS height error in the preview; ``--late P``
adds each full-state law with a share P of the steps applying the answer to the step before
(its prediction); ``--bound`` then also gives the ideal-actuator bound with each preview.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from iwm_core import paper
from iwm_core.cli.common import CommandParser, Phases, bounded_float, bounded_int, jsonable, run_command
from iwm_core.control.bounds import active_model, refine_closest, sweep_active
from iwm_core.control.gains import default_gains_file, load_gains, make_control, preview_control, tuned_preview
from iwm_core.control.spec import Control
from iwm_core.optimize.tuning import PAPER_TARGET, rule_score
from iwm_core.physics.parameters import apply_overrides, default_parameters
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.preview_sensor import PreviewSensor
from iwm_core.physics.roads import iso8608_profile
from iwm_core.physics.srm import load_srm_parameters
from iwm_core.sim.scenario import for_law, with_damper_limits
from iwm_core.sim.simulation import run_mixed

__all__ = ["LAWS", "build_parser", "compute", "main"]
KEYS = paper.OUTPUTS
LAWS = {"hybrid": "semi-active, eq. 35 (shipped)",
        "clipped-optimal": "semi-active, full-state LQR clipped",
        "hybrid-ideal": "eq. 33's forces on force actuators"}


def build_parser() -> CommandParser:
    p = CommandParser(prog="table5", description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=bounded_int(1, 100), default=8, help="fresh roads, seeds 1001... (default 8)")
    p.add_argument("--duration", type=bounded_float(0.0, 600.0, "s", open_low=True), default=60.0, metavar="S",
                   help="seconds of C road per seed, in (0, 600] (default 60)")
    p.add_argument("--bound", action="store_true", help="also the active H2 bound (about 2 min; with --preview, "
                                                        "the bound with each preview too)")
    p.add_argument("--preview", type=bounded_float(0.0, 2.0, "s"), nargs="+", default=[], metavar="S",
                   help="also the preview law seeing S s of road ahead, each in [0, 2] (default none)")
    p.add_argument("--lag", type=bounded_float(0.0, 0.1, "s"), nargs="+", default=[0.0], metavar="S",  # 0 first
                   help="the dampers' first-order lag (s) of the preview rows, each in [0, 0.1] (default 0)")
    p.add_argument("--noise", type=bounded_float(0.0, 0.01, "m"), default=0.0, metavar="M",
                   help="also each preview row with M m RMS error in the previewed heights, in [0, 0.01] (default 0)")
    p.add_argument("--late", type=bounded_float(0.0, 0.5, ""), default=0.0, metavar="P",
                   help="also the full-state laws with a share P of late steps, in [0, 0.5] (default 0)")
    p.add_argument("--plot", type=Path, metavar="FILE",
                   help="with --preview: draw the worst ratio against the preview length (PNG)")
    p.add_argument("--ceiling", type=bounded_float(0.0, 10.0, ""), metavar="R",
                   help="the semi-active ceiling's worst ratio to draw on --plot (what `ceiling` prints)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return p


def compute(seeds: list[int], duration: float, bound: bool, phases: Phases, preview: list[float] | None = None,
            lags: list[float] | None = None, noise: float = 0.0, late: float = 0.0) -> dict[str, Any]:
    """Improvements (%) over passive of each law on the fresh roads, and their worst ratios."""
    params = apply_overrides(default_parameters("dva"), paper.TABLE3)
    srm = load_srm_parameters()
    base = PlantConfig(params, srm, 60.0 / 3.6)
    n_steps = int(round(duration / base.dt))
    with phases.phase(f"{len(seeds)} C roads of {duration:g} s (seeds {seeds[0]}-{seeds[-1]})"):
        roads = np.stack([iso8608_profile("C", duration * base.speed, seed=s).sample(base.speed, base.dt, n_steps)
                          for s in seeds])

    def mean_square(config: PlantConfig, control: Control) -> Any:
        batch = run_mixed([config] * len(seeds), roads, list(range(len(seeds))), duration=duration,
                          controls=[control] * len(seeds))
        return np.mean(batch.overall ** 2, axis=0)

    rows: dict[str, dict[str, Any]] = {}
    with phases.phase(f"passive and {len(LAWS)} laws, {len(seeds)} runs each"):
        squares = {}
        for law in ("passive", *LAWS):
            # passive on the semi-active plant (dampers.yaml's f_max): the baseline tune measures against
            config = for_law(base, law) if law != "passive" else with_damper_limits(base)
            squares[law] = mean_square(config, make_control(law, load_gains(default_gains_file(law)), config))
        for law, what in LAWS.items():
            rows[law] = _row(what, squares[law], squares["passive"], gains_file=default_gains_file(law).name)
    semi = with_damper_limits(base)
    shipped = load_gains()
    extra = _extra_runs(semi, shipped, preview or [], lags or [0.0], noise, late)
    if extra:
        with phases.phase(f"{len(extra)} rows beyond the paper (preview, damper lag, noise, late steps)"):
            for name, (what, config, control) in extra.items():
                rows[name] = _row(what, mean_square(config, control), squares["passive"])
    result: dict[str, Any] = {"design": "paper Table 3", "road": {"class": "C", "speed_kmh": 60.0,
                                                                "duration_s": duration, "seeds": seeds},
                              "passive_rms": dict(zip(KEYS, map(float, np.sqrt(squares["passive"])))),
                              "paper_improvement": paper.TABLE5_IMPROVEMENT, "laws": rows}
    if bound:
        with phases.phase("the active H2 bound (linearised plant, stationary)"):
            model = active_model(params, srm, base.speed, "C")
            weights, improvement, ratio = refine_closest(model, sweep_active(model, samples=1500, seed=1), PAPER_TARGET)
        result["active_bound"] = {"improvement": dict(zip(KEYS, map(float, improvement))), "worst_ratio": ratio}
        chain = [np.log10(weights), np.log10([0.158, 0.159, 1.06, 2.99])]
        for horizon in sorted(preview or []):
            tuned, _ = tuned_preview(horizon)
            starts = [*chain, np.log10([tuned.rho_td, tuned.rho_sd, tuned.rho_mgd, tuned.r])]
            with phases.phase(f"the active bound with {horizon:g} s of preview (sampled linear plant)"):
                imp, ratio, logs = preview_bound(params, srm, base.speed, base.dt, horizon, starts)
            chain = [chain[0], logs]
            result[f"active_bound_preview_{horizon:g}"] = {"improvement": dict(zip(KEYS, map(float, imp))),
                                                           "worst_ratio": ratio, "preview_s": horizon}
    return result


def _row(what: str, square: Any, passive: Any, **more: Any) -> dict[str, Any]:
    imp = 100 * (1 - np.sqrt(square / passive))
    return {"what": what, **more, "improvement": dict(zip(KEYS, map(float, imp))),
            "worst_ratio": float(rule_score(imp[None], "closest")[0])}


def _extra_runs(semi: PlantConfig, shipped: Any, preview: list[float], lags: list[float], noise: float,
                late: float) -> dict[str, tuple[str, PlantConfig, Control]]:
    """The rows beyond the paper: name -> (what, plant, control)."""
    from dataclasses import replace

    runs: dict[str, tuple[str, PlantConfig, Control]] = {}
    for horizon in preview:
        weights, _ = tuned_preview(horizon)
        for lag in lags:
            config = replace(semi, damper_lag_s=lag)
            tag = f"preview {horizon:g} s, lag {lag * 1e3:g} ms"
            lagged, tuned = tuned_preview(horizon, lag) if lag else (weights, True)
            what = "semi-active preview LQR, clipped" + ("" if tuned else " (weights tuned without lag)")
            runs[tag] = (what, config, preview_control(config, lagged))
            if noise > 0:
                sensor = PreviewSensor(preview_m=horizon * semi.speed, noise_m=noise, seed=1)
                runs[f"{tag}, noise {noise * 1e3:g} mm"] = ("with preview noise", config,
                                                            preview_control(config, lagged, sensor))
        if late > 0:
            control = replace(preview_control(semi, weights), late_share=late, late_seed=1)
            runs[f"preview {horizon:g} s, {late * 100:g} % late"] = ("late steps: the prediction", semi, control)
    if late > 0:
        clipped = replace(make_control("clipped-optimal", shipped, semi), late_share=late, late_seed=1)
        runs[f"clipped-optimal, {late * 100:g} % late"] = ("late steps: the prediction", semi, clipped)
    return runs


def preview_bound(params: Any, srm: Any, speed: float, dt: float, horizon: float,
                  starts: list[Any]) -> tuple[Any, float, Any]:
    """The ideal-actuator bound with ``horizon`` s of preview: the preview LQR's stationary RMS
    on the sampled linear plant, its weights searched for the largest worst ratio to Table 5.

    Nelder-Mead on the weights' logarithms from each of ``starts`` (log10 of rho_td, rho_sd,
    rho_mgd, r): the worst ratio is not smooth and has local optima, so the caller passes the
    bound without preview's weights and the shorter horizon's best (a longer preview can do
    what a shorter one does). Returns the improvement (%), the worst ratio and the best logs.
    """
    from scipy.optimize import minimize

    from iwm_core.control.preview import preview_gains, preview_rms, sampled_model

    model = active_model(params, srm, speed, "C")
    sm = sampled_model(model, dt)
    passive = model.rms(model.passive_gain()[None])[0]
    n = int(round(horizon / dt))

    def improvement(logs: Any) -> Any:
        w = 10.0 ** np.asarray(logs)
        k, kw = preview_gains(sm, (w[0], w[1], w[2]), w[3], passive, n)
        return 100 * (1 - preview_rms(sm, k, kw, points=600) / passive)

    def score(logs: Any) -> float:
        try:
            value = float(np.min(improvement(logs) / PAPER_TARGET))
        except (np.linalg.LinAlgError, ValueError):
            return 1e3
        return -value if np.isfinite(value) else 1e3

    best = min((minimize(score, start, method="Nelder-Mead", options={"xatol": 1e-2, "fatol": 1e-4, "maxiter": 200})
                for start in starts), key=lambda r: r.fun)
    imp = improvement(best.x)
    return imp, float(np.min(imp / PAPER_TARGET)), best.x


def format_table(res: dict[str, Any], markdown: bool) -> str:
    road = res["road"]
    head = (f"Table 5 setting: {res['design']} design, {len(road['seeds'])} C roads of {road['duration_s']:g} s at "
            f"{road['speed_kmh']:g} km/h (seeds {road['seeds'][0]}-{road['seeds'][-1]}, none used for tuning); "
            "improvement over passive from the mean square over the seeds")
    rows = [("paper, Table 5", res["paper_improvement"], 1.0)]
    rows += [(f"{law}: {row['what']}", row["improvement"], row["worst_ratio"]) for law, row in res["laws"].items()]
    if "active_bound" in res:
        rows.append(("active H2 bound (linearised, stationary)", res["active_bound"]["improvement"],
                     res["active_bound"]["worst_ratio"]))
    rows += [(f"active bound, {b['preview_s']:g} s preview (sampled linear)", b["improvement"], b["worst_ratio"])
             for key, b in res.items() if key.startswith("active_bound_preview_")]
    if markdown:
        lines = [head + "\n", "| row | SMA | TD | SD | MGD | worst ratio to Table 5 |", "|---|---|---|---|---|---|"]
        lines += [f"| {label} | " + " | ".join(f"{imp[k]:.2f} %" for k in KEYS) + f" | {ratio:.3f} |"
                  for label, imp, ratio in rows]
        return "\n".join(lines)
    lines = [head, f"{'':<56}{'SMA %':>8}{'TD %':>8}{'SD %':>8}{'MGD %':>8}  worst ratio"]
    lines += [f"{label[:55]:<56}" + "".join(f"{imp[k]:8.2f}" for k in KEYS) + f"  {ratio:.3f}"
              for label, imp, ratio in rows]
    return "\n".join(lines)


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    res = compute([1001 + i for i in range(args.seeds)], args.duration, args.bound, Phases("table5", args.quiet),
                  args.preview, args.lag, args.noise, args.late)
    print(json.dumps(jsonable(res), indent=2) if args.json else format_table(res, args.markdown))
    if args.plot and args.preview:
        _plot(args.plot, res, args.preview, args.lag, args.noise, args.ceiling)
    return 0


def _plot(path: Path, res: dict[str, Any], horizons: list[float], lags: list[float], noise: float,
          ceiling: float | None) -> None:
    from iwm_core.plots import plot_preview

    rows = res["laws"]

    def ratios(suffix: str, lag: float = 0.0) -> Any:  # nan where --lag left this lag out
        return np.array([rows.get(f"preview {h:g} s, lag {lag * 1e3:g} ms{suffix}", {}).get("worst_ratio", np.nan)
                         for h in horizons])

    exact = ratios("")
    noisy = ratios(f", noise {noise * 1e3:g} mm") if noise > 0 else None
    lag = max(lags)
    bound = np.array([res[f"active_bound_preview_{h:g}"]["worst_ratio"] for h in horizons]) \
        if "active_bound" in res else None
    plain = res["active_bound"]["worst_ratio"] if "active_bound" in res else None
    road = res["road"]
    plot_preview(path, np.array(horizons), exact, noisy, bound, plain, ceiling, noise,
                 f"{len(road['seeds'])} C roads of {road['duration_s']:g} s, {road['speed_kmh']:g} km/h",
                 ratios("", lag) if lag > 0 else None, lag)


def main(argv: list[str] | None = None) -> int:
    return run_command("table5", lambda: _main(argv))


if __name__ == "__main__":
    sys.exit(main())
