"""``simulate``: one offline run of the IWM-suspension, printing the RMS table or JSON."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from iwm_core import paper
from iwm_core.cli.common import (
    MAX_SPEED_KMH,
    CommandParser,
    bounded_float,
    jsonable,
    make_out_dir,
    non_negative_int,
    positive_float,
    run_command,
)
from iwm_core.control.gains import default_gains_file, load_gains, make_control
from iwm_core.control.law_ids import GAIN_NAMES, LAW_IDS
from iwm_core.errors import ConfigError, SimulationError
from iwm_core.physics import kernel
from iwm_core.physics.metrics import PerformanceRms, improvement_percent, slot_report
from iwm_core.physics.parameters import read_flat_overrides
from iwm_core.plots import Trace, plot_psd, plot_time_series, write_series_csv
from iwm_core.sim.scenario import DEFAULT_DESIGN, MODELS, ROADS, BuiltScenario, Scenario, build_scenario, for_law
from iwm_core.sim.simulation import RunResult, run

__all__ = ["build_parser", "main", "summarise"]

UNITS = {"SMA": "m/s^2", "TD": "m", "SD": "m", "MGD": "m"}


def build_parser() -> CommandParser:
    parser = CommandParser(
        prog="simulate",
        description="Simulate the IWM-suspension on an ISO 8608 road and print the RMS of "
                    "sprung-mass acceleration (SMA), tyre deflection (TD), suspension "
                    "deflection (SD) and magnetic gap deformation (MGD).")
    parser.add_argument("--model", choices=(*MODELS, "full_car"), default="dva",
                        help="traditional 3-DOF (eq. 19), DVA 5-DOF (eq. 20), or full_car: the whole vehicle, "
                             "heave, pitch and roll on four corners of --corner (beyond the paper); default dva")
    parser.add_argument("--corner", choices=MODELS, default="dva",
                        help="full_car: each corner's model (default dva)")
    parser.add_argument("--road", choices=ROADS, default="drive", metavar="{A..H,drive}",
                        help="ISO 8608 class, or drive: the paper's B, C, D sequence (default)")
    parser.add_argument("--speed", type=bounded_float(0.0, MAX_SPEED_KMH, "km/h", open_low=True), default=60.0,
                        metavar="KMH",
                        help="vehicle speed in km/h (default 60)")
    parser.add_argument("--duration", type=positive_float("s"), default=10.0, metavar="S",
                        help="seconds of road (for drive: per segment); default 10")
    parser.add_argument("--seed", type=non_negative_int, default=1, metavar="N",
                        help="road seed (default 1)")
    parser.add_argument("--dt", type=positive_float("s"), default=1e-3, metavar="S",
                        help="integrator step in s (default 0.001, the plant node's rate)")
    parser.add_argument("--design", choices=("table1", "table3"), default=None,
                        help="the passive design: table3 (the paper's Table 3 optimum, the design of its Table 5 and "
                             "of the main job; the default for dva and full_car) or table1 (its Table 1; the "
                             "traditional model's only design, its default); --params overrides either")
    parser.add_argument("--params", type=Path, metavar="FILE",
                        help="flat YAML of overrides keyed by the paper's symbols (k_s: 23192.0)")
    parser.add_argument("--no-radial-force", action="store_true",
                        help="leave the SRM unbalanced radial force out")
    parser.add_argument("--controller", choices=(*LAW_IDS, "modal-skyhook"), default="passive",
                        help="damper law (default passive); semi-active laws use the damper ranges "
                             "of dampers.yaml, hybrid-ideal force actuators beside passive dampers (same f_max); "
                             "each reports its improvement over passive; modal-skyhook: the full car's body-modal "
                             "skyhook")
    parser.add_argument("--gains", type=Path, metavar="FILE",
                        help="gains YAML as written by tune (default: the shipped tuned gains of the law: "
                             "config/gains_hybrid_ideal.yaml for hybrid-ideal, config/gains.yaml for the others)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="also write time_series.png, psd.png (cf. the paper's Fig. 7 and 8), <controller>.csv "
                             "(and passive.csv with a semi-active controller) and results.json into DIR")
    parser.add_argument("--window", type=float, nargs=2, default=None, metavar=("T0", "T1"),
                        help="sim-time window of the time-series plot in s (default: 3 s in the middle)")
    return parser


def summarise(built: BuiltScenario, result: RunResult) -> dict[str, Any]:
    """The run as a JSON-ready dict: whole-run RMS at the top, then per segment."""
    s = built.scenario
    stiffness = _stiffness(built) if built.config.srm is not None else None
    segments = []
    for seg, rms in zip(result.segments, result.segment_rms):
        segments.append({"road": seg.name, "duration_s": (seg.end - seg.start) * result.dt,
                         **rms.as_dict(),
                         "stroke_ok": built.limits.stroke_ok(rms.SD),
                         "gap_ok": built.limits.gap_ok(rms.MGD)})
    status = {kernel.OK: "ok", kernel.GAP_CLOSED: "gap_closed",
              kernel.NOT_FINITE: "not_finite"}[result.status]
    return {
        "model": s.model, "road": s.road, "speed_kmh": s.speed_kmh, "seed": s.seed,
        "dt_s": s.dt, "radial_force": s.radial_force,
        **result.overall.as_dict(),
        "units": UNITS,
        "stroke_limit_m": built.limits.stroke_limit, "gap_limit_m": built.limits.gap_limit,
        "negative_stiffness": stiffness,
        "segments": segments,
        "status": status, "failure_time_s": result.failure_time,
        "parameters": asdict(built.config.params),
    }


def _stiffness(built: BuiltScenario) -> dict[str, float]:
    from iwm_core.physics.models import bearing_stiffness
    from iwm_core.physics.srm import stiffness_summary

    assert built.config.srm is not None
    st = stiffness_summary(built.config.srm, bearing_stiffness(built.config.params))
    return {"mean_N_per_m": st.mean, "peak_N_per_m": st.peak, "peak_over_bearing": st.peak_ratio}


def _slots(built: BuiltScenario, result: RunResult, passive: RunResult) -> list[dict[str, Any]]:
    """``metrics.slot_report`` of the run against the passive one, with the slots' actuation."""
    assert result.forces is not None and result.velocities is not None and passive.forces is not None
    rows = slot_report(built.config.model.damper_names, result.forces, result.velocities, passive.forces)
    return [{"slot": row["slot"], "actuation": built.config.actuation, **row} for row in rows]


def format_table(data: dict[str, Any]) -> str:
    lines = [f"IWM-suspension run: {data['model']} model (design {data['design']}), road {data['road']}, "
             f"{data['speed_kmh']:g} km/h, seed {data['seed']}, dt {data['dt_s']:g} s, "
             f"radial force {'on' if data['radial_force'] else 'off'}"]
    ns = data["negative_stiffness"]
    if ns:
        lines.append(f"radial-force negative stiffness: mean {ns['mean_N_per_m']:.3e} N/m, peak "
                     f"{ns['peak_N_per_m']:.3e} N/m ({100 * ns['peak_over_bearing']:.1f} % of the bearing)")
    lines.append(f"{'segment':<8}{'SMA m/s^2':>12}{'TD m':>12}{'SD m':>12}{'MGD m':>12}"
                 f"  3rms(SD)<={data['stroke_limit_m']:g} m")
    rows = list(data["segments"])
    if len(rows) > 1:
        rows.append({"road": "all", **{k: data[k] for k in UNITS}, "stroke_ok": None})
    for row in rows:
        vals = "".join(f"{row[k]:>12.4g}" if row[k] is not None else f"{'failed':>12}"
                       for k in UNITS)
        ok = "" if row["stroke_ok"] is None else ("yes" if row["stroke_ok"] else "NO")
        lines.append(f"{row['road']:<8}{vals}  {ok}")
    if "improvement_percent" in data:
        imp = data["improvement_percent"]
        lines.append(f"{data['controller']} against passive, whole run: "
                     + ", ".join(f"{k} {imp[k]:+.1f} %" for k in UNITS) + " (positive = better)")
    for slot in data.get("slots", []):
        injects = 100 * slot["power_injected_fraction"]
        lines.append(f"{slot['slot']} slot ({slot['actuation']}): force RMS {slot['force_rms_N']:.1f} N (passive "
                     f"damper {slot['passive_force_rms_N']:.1f} N), injects power {injects:.1f} % of the time")
    if data["status"] != "ok":
        lines.append(f"run stopped: {data['status'].replace('_', ' ')} at t = "
                     f"{data['failure_time_s']:.3f} s")
    return "\n".join(lines)


def _write_out(args: argparse.Namespace, built: BuiltScenario, result: RunResult, passive: RunResult | None,
               data: dict[str, Any]) -> list[Path]:
    """The run's plots, CSV and JSON (the passive run beside a semi-active one)."""
    make_out_dir(args.out)
    dampers = built.config.model.damper_names
    traces = [Trace(args.controller, result.times, result.outputs, result.times, result.coefficients, dampers)]
    if passive is not None:
        traces.insert(0, Trace("passive", passive.times, passive.outputs, passive.times, passive.coefficients,
                               dampers))
    where = f"{args.model}, road {args.road}, {args.speed:g} km/h, seed {args.seed}"
    files = [plot_time_series(traces, args.out / "time_series.png", tuple(args.window) if args.window else None,
                              f"Time responses, {where} (cf. paper Fig. 7)"),
             plot_psd(traces, args.out / "psd.png", f"PSD of the responses, {where} (cf. paper Fig. 8)")]
    files += [write_series_csv(tr, args.out / f"{tr.label}.csv") for tr in traces]
    (args.out / "results.json").write_text(json.dumps(jsonable(data), indent=2), encoding="utf-8")
    return [*files, args.out / "results.json"]


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    if args.model == "full_car":
        from iwm_core.cli.simulate_car import run_full_car

        args.design = args.design or "table3"
        return run_full_car(args)
    args.design = args.design or DEFAULT_DESIGN[args.model]
    if args.controller == "modal-skyhook":
        raise ConfigError("--controller modal-skyhook: a law of the full car (--model full_car)")
    if args.window is not None and not args.window[0] < args.window[1]:
        raise ConfigError(f"--window {args.window[0]:g} {args.window[1]:g}: T0 must be below T1 (s)")
    if args.design == "table3" and args.model != "dva":
        raise ConfigError("--design table3: the paper's Table 3 optimum is of the dva model")
    overrides = {**(paper.TABLE3 if args.design == "table3" else {}),
                 **(read_flat_overrides(args.params) if args.params else {})}
    scenario = Scenario(model=args.model, road=args.road, speed_kmh=args.speed,
                        duration=args.duration, seed=args.seed, dt=args.dt,
                        radial_force=not args.no_radial_force)
    built = build_scenario(scenario, overrides)
    if args.window is not None and not 0.0 <= args.window[0] < args.window[1] <= scenario.total_duration:
        raise ConfigError(f"--window {args.window[0]:g} {args.window[1]:g}: must lie in the run, "
                          f"0 <= T0 < T1 <= {scenario.total_duration:g} s")
    gains = load_gains(args.gains or default_gains_file(args.controller))
    semi_active = args.controller != "passive"
    built = replace(built, config=for_law(built.config, args.controller))
    control = make_control(args.controller, gains, built.config)
    result = run(built.config, built.road, duration=scenario.total_duration,
                 segments=built.segments, control=control)
    data = summarise(built, result)
    data["controller"] = args.controller
    data["design"] = args.design + (f" + {args.params}" if args.params else "")
    passive = None
    if semi_active:
        passive = run(built.config, built.road, duration=scenario.total_duration, segments=built.segments)
        data["gains"] = {"lqr": asdict(gains.lqr)} if args.controller == "clipped-optimal" \
            else dict(zip(GAIN_NAMES, control.gains))
        data["passive"] = passive.overall.as_dict()
        data["slots"] = _slots(built, result, passive)
        data["improvement_percent"] = improvement_percent(result.overall, passive.overall)
        for seg, base in zip(data["segments"], passive.segment_rms):
            controlled = PerformanceRms(seg["SMA"], seg["TD"], seg["SD"], seg["MGD"])
            seg["improvement_percent"] = improvement_percent(controlled, base)
    if args.out is not None:
        data["files"] = [str(f) for f in _write_out(args, built, result, passive, data)]
    if args.json:
        print(json.dumps(jsonable(data), indent=2))
    else:
        print(format_table(data))
        if args.out is not None:
            print(f"written: {', '.join(data['files'])}")
    if result.status != kernel.OK:
        raise SimulationError(f"{data['status'].replace('_', ' ')} at t = {result.failure_time:.3f} s; "
                              "results up to then are not scored")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_command("simulate", lambda: _main(argv))


if __name__ == "__main__":
    sys.exit(main())
