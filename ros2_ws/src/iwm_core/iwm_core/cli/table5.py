"""``table5``: the paper's Table 5 setting, every law with its shipped gains, on fresh roads.

The setting of the paper's Table 5 by name: its Table 3 passive design, C roads at 60 km/h.
Runs the passive design, the semi-active hybrid (``config/gains.yaml``), the clipped-optimal
law (its LQR weights there too) and the ideal hybrid on force actuators
(``config/gains_hybrid_ideal.yaml``) on ``--seeds`` roads of ``--duration`` s that no tuning
used (1001-1008 by default), and prints each law's improvement over passive, from the mean
square over the seeds, and its worst ratio to the paper's. ``--bound`` adds the active H2
bound (the linearised plant, ideal actuators, full-state LQR closest to Table 5, about
2 min); the semi-active ceiling is ``ceiling``'s (one road, full preview, minutes).
"""

from __future__ import annotations

import json
import sys
from typing import Any

import numpy as np

from iwm_core import paper
from iwm_core.cli.common import CommandParser, Phases, bounded_float, bounded_int, jsonable, run_command
from iwm_core.control.bounds import active_model, refine_closest, sweep_active
from iwm_core.control.gains import default_gains_file, load_gains, make_control
from iwm_core.control.tuning import PAPER_TARGET, rule_score
from iwm_core.physics.parameters import apply_overrides, default_parameters
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import iso8608_profile
from iwm_core.physics.scenario import for_law, with_damper_limits
from iwm_core.physics.simulation import run_mixed
from iwm_core.physics.srm import load_srm_parameters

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
    p.add_argument("--bound", action="store_true", help="also the active H2 bound (about 2 min)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    p.add_argument("--quiet", action="store_true")
    return p


def compute(seeds: list[int], duration: float, bound: bool, phases: Phases) -> dict[str, Any]:
    """Improvements (%) over passive of each law on the fresh roads, and their worst ratios."""
    params = apply_overrides(default_parameters("dva"), paper.TABLE3)
    srm = load_srm_parameters()
    base = PlantConfig(params, srm, 60.0 / 3.6)
    n_steps = int(round(duration / base.dt))
    with phases.phase(f"{len(seeds)} C roads of {duration:g} s (seeds {seeds[0]}-{seeds[-1]})"):
        roads = np.stack([iso8608_profile("C", duration * base.speed, seed=s).sample(base.speed, base.dt, n_steps)
                          for s in seeds])
    rows: dict[str, dict[str, Any]] = {}
    with phases.phase(f"passive and {len(LAWS)} laws, {len(seeds)} runs each"):
        mean_square = {}
        for law in ("passive", *LAWS):
            # passive on the semi-active plant (dampers.yaml's f_max): the baseline tune measures against
            config = for_law(base, law) if law != "passive" else with_damper_limits(base)
            control = make_control(law, load_gains(default_gains_file(law)), config)
            batch = run_mixed([config] * len(seeds), roads, list(range(len(seeds))), duration=duration,
                              controls=[control] * len(seeds))
            mean_square[law] = np.mean(batch.overall ** 2, axis=0)
        for law, what in LAWS.items():
            imp = 100 * (1 - np.sqrt(mean_square[law] / mean_square["passive"]))
            rows[law] = {"what": what, "gains_file": default_gains_file(law).name,
                         "improvement": dict(zip(KEYS, map(float, imp))),
                         "worst_ratio": float(rule_score(imp[None], "closest")[0])}
    result: dict[str, Any] = {"design": "paper Table 3", "road": {"class": "C", "speed_kmh": 60.0,
                                                                "duration_s": duration, "seeds": seeds},
                              "passive_rms": dict(zip(KEYS, map(float, np.sqrt(mean_square["passive"])))),
                              "paper_improvement": paper.TABLE5_IMPROVEMENT, "laws": rows}
    if bound:
        with phases.phase("the active H2 bound (linearised plant, stationary)"):
            model = active_model(params, srm, base.speed, "C")
            _, improvement, ratio = refine_closest(model, sweep_active(model, samples=1500, seed=1), PAPER_TARGET)
        result["active_bound"] = {"improvement": dict(zip(KEYS, map(float, improvement))), "worst_ratio": ratio}
    return result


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
    res = compute([1001 + i for i in range(args.seeds)], args.duration, args.bound, Phases("table5", args.quiet))
    print(json.dumps(jsonable(res), indent=2) if args.json else format_table(res, args.markdown))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_command("table5", lambda: _main(argv))


if __name__ == "__main__":
    sys.exit(main())
