"""``ceiling``: the semi-active ceiling on one known road, and where the paper's Table 5 sits against it.

Optimises the two dampers' coefficient trajectories c(t) in [c_min, c_max] on a C road
known in advance (non-causal, full preview; ``iwm_core.control.ceiling``), starting from the
shipped hybrid law's trajectory, for the worst of the four indices relative to the paper's
Table 5 improvements. No causal semi-active law does better on that road. Prints the
passive, hybrid and ceiling improvements, and the worst ratio to Table 5 of each.
"""

from __future__ import annotations

import json
import sys
from typing import Any

import numpy as np

from iwm_core import paper
from iwm_core.cli.common import (
    CommandParser,
    Phases,
    bounded_float,
    bounded_int,
    jsonable,
    non_negative_int,
    run_command,
)
from iwm_core.control.bounds import active_model
from iwm_core.control.ceiling import ceiling_model, mean_squares, optimise_ceiling
from iwm_core.control.gains import load_gains, make_control
from iwm_core.optimize.tuning import PAPER_TARGET
from iwm_core.physics.parameters import apply_overrides, default_parameters
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import iso8608_profile
from iwm_core.physics.srm import load_srm_parameters
from iwm_core.sim.scenario import for_law
from iwm_core.sim.simulation import run

__all__ = ["build_parser", "main"]
KEYS = paper.OUTPUTS


def build_parser() -> CommandParser:
    p = CommandParser(prog="ceiling", description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=bounded_float(0.0, 60.0, "s", open_low=True), default=10.0, metavar="S",
                   help="seconds of C road at 60 km/h, in (0, 60] (default 10)")
    p.add_argument("--seed", type=non_negative_int, default=1001,
                   help="the road's seed (default 1001: the first of table5's fresh roads, none used for tuning)")
    p.add_argument("--substeps", type=bounded_int(1, 16), default=4,
                   help="optimisation steps per 1 ms (default 4: 0.25 ms, the discretisation within 1 %%)")
    p.add_argument("--iterations", type=bounded_int(1, 5000), default=300, help="L-BFGS-B iterations (default 300)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return p


def compute(duration: float, seed: int, substeps: int, iterations: int, phases: Phases) -> dict[str, Any]:
    """The ceiling on one road, beside the passive design and the shipped hybrid law."""
    params = apply_overrides(default_parameters("dva"), paper.TABLE3)
    srm = load_srm_parameters()
    config = for_law(PlantConfig(params, srm, 60.0 / 3.6), "hybrid")
    road = iso8608_profile("C", duration * config.speed, seed=seed)
    dt = config.dt / substeps
    n_steps = int(round(duration / dt))
    with phases.phase(f"the plant discretised at {dt * 1e3:g} ms on {duration:g} s of C road (seed {seed})"):
        model = ceiling_model(active_model(params, srm, config.speed, "C"), road.sample(config.speed, dt, n_steps), dt)
        passive = run(config, road, duration=duration)
        hybrid = run(config, road, duration=duration, control=make_control("hybrid", load_gains(), config))
    start = np.repeat(hybrid.coefficients, substeps, axis=0)
    passive_ms = mean_squares(model, np.tile(config.model.damper_coefficients, (n_steps, 1)))
    target_ms = (1 - PAPER_TARGET / 100) ** 2 * passive_ms
    limits = config.damper_limits
    with phases.phase(f"{2 * n_steps} coefficients optimised (L-BFGS-B, up to {iterations} iterations)"):
        result = optimise_ceiling(model, start, np.array(limits.c_min), np.array(limits.c_max), target_ms,
                                  iterations=iterations,
                                  progress=lambda i, f: phases.step(i, iterations, "iterations"))

    def improvement(ms: np.ndarray) -> dict[str, float]:
        return dict(zip(KEYS, map(float, 100 * (1 - np.sqrt(ms / passive_ms)))))

    def ratio(imp: dict[str, float]) -> float:
        return float(min(imp[k] / t for k, t in zip(KEYS, PAPER_TARGET)))

    rows = {"hybrid (shipped gains), as a trajectory": improvement(result.start_mean_squares),
            "ceiling: the best trajectory": improvement(result.mean_squares)}
    return {
        "road": {"class": "C", "duration_s": duration, "seed": seed, "speed_kmh": 60.0}, "design": "paper Table 3",
        "step_s": dt, "iterations": result.iterations, "objective": result.objective,
        "passive_rms": dict(zip(KEYS, map(float, np.sqrt(passive_ms)))),
        "passive_rms_kernel": passive.overall.as_dict(),
        "hybrid_improvement_kernel": dict(zip(KEYS, map(float, 100 * (1 - hybrid.overall.as_array()
                                                                       / passive.overall.as_array())))),
        "improvement": rows, "ratio_to_paper": {k: ratio(v) for k, v in rows.items()},
        "paper_improvement": paper.TABLE5_IMPROVEMENT, "paper_inside": bool(np.all(result.mean_squares < target_ms)),
    }


def format_text(res: dict[str, Any]) -> str:
    road = res["road"]
    paper_row = "".join(f"{res['paper_improvement'][k]:7.2f}" for k in KEYS)
    lines = [f"Semi-active ceiling: {road['duration_s']:g} s of C road (seed {road['seed']}), "
             f"{road['speed_kmh']:g} km/h, {res['design']} design, linearised plant at {res['step_s'] * 1e3:g} ms, "
             f"{res['iterations']} iterations",
             f"{'improvement over passive (%)':<40}    SMA     TD     SD    MGD   worst ratio to Table 5",
             f"{'paper Table 5':<40}{paper_row}    1.000"]
    for label, imp in res["improvement"].items():
        lines.append(f"{label[:40]:<40}" + "".join(f"{imp[k]:7.2f}" for k in KEYS)
                     + f"    {res['ratio_to_paper'][label]:.3f}")
    if res["paper_inside"]:
        lines.append("the paper's point is inside what a dissipative damper pair can reach on this road (with full "
                     "preview)")
    else:  # a local search that stopped short proves nothing about the point
        lines.append(f"the paper's point was not reached in {res['iterations']} iterations (a local search from the "
                     "hybrid's trajectory: this does not show it is out of reach)")
    return "\n".join(lines)


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    res = compute(args.duration, args.seed, args.substeps, args.iterations, Phases("ceiling", args.quiet))
    print(json.dumps(jsonable(res), indent=2) if args.json else format_text(res))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_command("ceiling", lambda: _main(argv))


if __name__ == "__main__":
    sys.exit(main())
