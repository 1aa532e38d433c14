"""``score``: RMS of SMA, TD, SD, MGD from recorded bags, compared (offline, no ROS needed)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from iwm_bag.cli.score_car import car_block, car_improvements, car_lines
from iwm_bag.decode import read_bag
from iwm_bag.scoring import BagScore, score_run
from iwm_bag.timing import BagTiming, timing_of
from iwm_core.cli.common import CommandParser, jsonable, positive_float, run_command
from iwm_core.errors import ConfigError
from iwm_core.physics.limits import load_limits
from iwm_core.physics.metrics import improvement_percent
from iwm_core.physics.models import OUTPUT_NAMES
from iwm_core.plots import Trace, default_window, plot_psd, plot_time_series, plot_timing, write_series_csv

__all__ = ["main"]

UNITS = {"SMA": "m/s^2", "TD": "m", "SD": "m", "MGD": "m"}
# what a bag says it ran, for the header of its table: (node, configuration key, label)
_DESCRIBE = (("iwm_road", "road", "road"), ("iwm_road", "road.segments", "segments"), ("iwm_road", "seed", "seed"),
             ("iwm_road", "speed_kmh", "km/h"), ("iwm_controller", "law.in_force", "law"),
             ("iwm_controller", "gains_file", "gains"), ("iwm_controller", "gains.file", "gains"),
             ("iwm_plant", "actuation", "dampers"),
             ("iwm_plant", "mode", "mode"),
             ("iwm_plant", "model", "model"), ("iwm_plant", "design", "design"),
             ("iwm_plant", "params_file", "design file"))


def build_parser() -> CommandParser:
    p = CommandParser(prog="score", description=__doc__.splitlines()[0])
    p.add_argument("bags", type=Path, nargs="+", metavar="BAG",
                   help="bag folders (rosbag2 layout) or .mcap files; improvements are against the first")
    p.add_argument("--segment", type=positive_float("s"), default=None, metavar="S",
                   help="also score consecutive segments of S seconds of sim time (10 for the paper's drive)")
    p.add_argument("--timing", action="store_true",
                   help="also the run's timing from the bag alone: real-time factor, command latency (from the "
                        "recorder's arrival times), command age, late and fail-safe steps (the plant's per-step "
                        "record) and the plant's last /diagnostics report")
    p.add_argument("--namespace", default=None, metavar="NS",
                   help="the graph to score when a bag holds several (e.g. /fl); default: the one it holds")
    p.add_argument("--topic", action="append", default=[], type=_topic_pair, metavar="TOPIC:=NAME",
                   help="a graph topic recorded under another name, e.g. iwm/outputs:=/car/outs (repeat for "
                        "more); a bag from this project's recorder names its remapped streams itself")
    p.add_argument("--plot", type=Path, default=None, metavar="DIR",
                   help="write time_series.png, psd.png (with --timing also timing.png: latency and command-age "
                        "histograms) and one <bag>.csv per bag into DIR (made if needed)")
    p.add_argument("--window", type=float, nargs=2, default=None, metavar=("T0", "T1"),
                   help="sim-time window of the time-series plot in s (default: 3 s in the middle)")
    p.add_argument("--strict", action="store_true",
                   help="refuse (status 4) a bag that lacks anything: a gap in the step grid, fewer messages than "
                        "the plant or the controller published, a file cut short, a run that did not finish")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="print one JSON object")
    out.add_argument("--markdown", action="store_true", help="print the tables as Markdown")
    return p


def _label(path: Path, taken: set[str]) -> str:
    name = path.stem if path.suffix == ".mcap" else path.name
    label, n = name, 2
    while label in taken:
        label, n = f"{name} ({n})", n + 1
    taken.add(label)
    return label


def _describe(score: BagScore) -> dict[str, str]:
    assert score.run is not None
    found = {}
    for node, key, label in _DESCRIBE:
        value = score.run.configuration(node).get(key)
        if value is not None:
            value = value.strip("'")
            found[label] = Path(value).name if label in ("gains", "design file") and value else value or "-"
    return found


def _describe_held(score: BagScore) -> dict[str, str]:
    """``_describe``, with the stretches of the road a cut bag really holds beside its segments."""
    found = _describe(score)
    assert score.run is not None
    t = score.run.t
    if "segments" in found and t.size > 1:  # the data ends a step after its last sample
        held = held_segments(found["segments"], float(t[-1] + np.median(np.diff(t[-100:]))))
        if held:
            found["segments"] += f" (the bag holds {held})"
    return found


def _bag_data(label: str, s: BagScore, timing: BagTiming | None, limits: Any) -> dict[str, Any]:
    assert s.overall is not None and s.run is not None
    data: dict[str, Any] = {
        "label": label, "bag": str(s.path), "namespace": s.namespace or "/", "complete": s.complete,
        "file_complete": s.file_complete, "run_finished": s.run_finished, "damage": s.damage,
        "plant_failed": (s.run.plant_report or {}).get("failed", ""),
        "plant_report_during_run": (s.run.plant_report or {}).get("final") == "False",
        "sim_duration_s": s.sim_duration, "messages": s.messages, "unreadable": s.unreadable,
        **s.overall.as_dict(), "units": UNITS,
        "stroke_ok": limits.stroke_ok(s.overall.SD), "gap_ok": limits.gap_ok(s.overall.MGD),
        "mean_coefficients": s.mean_coefficients, "ran": _describe_held(s), "missing": s.missing,
        "law_stretches": [{"from_s": t, "law": law} for t, law in s.run.law_stretches],
        "configurations": s.run.configurations,
        "segments": [{"t0_s": a, "t1_s": b, "road": _road_class(s, a, b), **r.as_dict(),
                      "stroke_ok": limits.stroke_ok(r.SD),
                      "gap_ok": limits.gap_ok(r.MGD)} for a, b, r in s.segments]}
    car = car_block(s)
    if car is not None:  # a full car: its corners' columns above are pooled; each corner, the body, the seat here
        data["car"] = car
        data["stroke_ok"] = all(limits.stroke_ok(r["SD"]) for r in car["corners"].values())
        data["gap_ok"] = all(limits.gap_ok(r["MGD"]) for r in car["corners"].values())
    if timing is not None:
        data["timing"] = {
            "real_time_factor": timing.real_time_factor, "start_wait_s": timing.start_wait_s,
            "fresh_fraction": timing.fresh_fraction,
            "answered_before_next": timing.answered_before_next,
            "latency_us_p50_p99_max": timing.latency_us, "period_us_p50_p99_max": timing.period_us,
            "steps": timing.steps, "command_age_steps_counts": timing.command_age_counts,
            "late_steps": timing.late_steps, "fail_safe_steps": timing.fail_safe_steps,
            "lateness_us_p50_p99_max": timing.lateness_us,
            "plant_report": s.run.plant_report or {}}
    return data


def road_segments(text: str) -> list[tuple[str, float, float]]:
    """The road node's ``road.segments`` ("B 10 s, C 10 s, ...") as (class, t0, t1) in s of sim
    time; [] when the text does not say."""
    parts, end = [], 0.0
    for part in text.split(","):
        fields = part.split()
        try:
            road, seconds = fields[0], float(fields[1])
        except (IndexError, ValueError):
            return []
        parts.append((road, end, end + seconds))
        end += seconds
    return parts


def held_segments(text: str, t_end: float) -> str:
    """The stretches of the road's segments a bag whose data ends at ``t_end`` s holds ("B 0-10 s,
    C 10-14.4 s"), or "" when it holds them all (or the road does not say its segments)."""
    parts = road_segments(text)
    if not parts or t_end >= parts[-1][2] - 0.0015:  # within a step and a half: the whole road
        return ""
    return ", ".join(f"{road} {t0:g}-{min(t1, t_end):.4g} s" for road, t0, t1 in parts if t0 < t_end)


def _road_class(s: BagScore, t0: float, t1: float) -> str:
    """The road class of the bag's road node's segments at the middle of [t0, t1) s of sim time;
    "" when the bag does not say."""
    assert s.run is not None
    for road, _, end in road_segments(s.run.configuration("iwm_road").get("road.segments", "")):
        if (t0 + t1) / 2 < end:
            return road
    return ""


def segment_label(segment: dict[str, Any]) -> str:
    road = f"{segment['road']}, " if segment.get("road") else ""
    return f"{road}{segment['t0_s']:.1f}-{segment['t1_s']:.1f} s"


CONSTRAINTS = ("3 rms(SD) <= stroke: the paper's stroke constraint (sec. 3.1), the suspension's 3-sigma "
               "deflection within its travel; 3 rms(MGD) <= gap: the air gap's 3-sigma deformation within the limit "
               "(assumed, 10 % of the 1 mm gap; iwm_core/config/limits.yaml). NO: the run breaks it (the limits are "
               "set for the C road at 60 km/h: a D road or a higher speed exceeds them)")


def _improvements(reference: BagScore, other: BagScore, data: dict[str, Any]) -> dict[str, Any]:
    assert reference.overall is not None and other.overall is not None
    result: dict[str, Any] = {"all": improvement_percent(other.overall, reference.overall)}
    for segment, (_, _, ref), (_, _, rms) in zip(data["segments"], reference.segments, other.segments):
        result[segment_label(segment)] = improvement_percent(rms, ref)
    return result


def _status(d: dict[str, Any]) -> str:
    if not d["file_complete"]:
        return f"the file ends early or is damaged ({d['damage']}): scored up to there"
    if d["missing"]:
        return "incomplete: messages missing (listed above), scored on what it holds"
    if d["run_finished"] is False:
        report = d.get("plant_failed") or "killed, stopped or failed"
        return f"the plant did not finish as planned ({report})"
    if d["run_finished"] is None:
        if d.get("plant_report_during_run"):
            return "the plant's final report is not in the bag (the last one there was made while it ran): " \
                   "not known to have finished"
        return "no final report of the plant: not known to have finished"
    return "complete"


def _missing_line(d: dict[str, Any]) -> str:
    """The first line of a bag that lacks messages: what, and how much."""
    return f"{d['label']}: INCOMPLETE, scored on what it holds: " + "; ".join(
        f"{topic}: {why}" for topic, why in d["missing"].items())


def _run_of(s: BagScore) -> dict[str, str]:
    """What decides the road a bag ran (the road node's configuration)."""
    assert s.run is not None
    road = s.run.configuration("iwm_road")
    return {k: road[k] for k in ("road", "seed", "speed_kmh", "duration", "road.segments") if k in road}


def _road_warning(labels: list[str], scores: list[BagScore]) -> str:
    """A warning when the bags compared ran different roads (class, seed, speed, length)."""
    runs = [_run_of(s) for s in scores]
    if all(r == runs[0] for r in runs) or not all(runs):
        return ""
    keys = sorted({k for r in runs for k, v in r.items() if any(o.get(k) != v for o in runs)})
    return ("warning: the bags ran different roads, so the comparison mixes road and control: "
            + "; ".join(f"{label} " + ", ".join(f"{k} {r.get(k, '?')}" for k in keys)
                        for label, r in zip(labels, runs)))


def _table(data: dict[str, Any], markdown: bool, limits: Any) -> str:
    lines = [line for line in [data.get("road_warning", "")] if line]
    lines += [_missing_line(d) for d in data["bags"] if d["missing"]]
    for d in data["bags"]:
        stretches = d["law_stretches"]
        if len(stretches) > 1:  # the law changed during the run: each stretch by its start
            d["ran"]["law"] = ", ".join(f"{st['law']} from {st['from_s']:.3f} s" for st in stretches)
        ran = ", ".join(f"{k} {v}" for k, v in d["ran"].items()) or "no configuration recorded"
        head = (f"{d['label']}: {d['sim_duration_s']:.3f} s of sim time, {sum(d['messages'].values())} messages, "
                f"{_status(d)}; {ran}")
        lines.append(f"**{head}**\n" if markdown else head)
        cols = ["segment", "SMA m/s^2", "TD m", "SD m", "MGD m", f"3 rms(SD) <= {limits.stroke_limit:g} m",
                f"3 rms(MGD) <= {limits.gap_limit:g} m"]
        rows = [(segment_label(s), s) for s in d["segments"]] + [("all", d)]
        body = [[label, *(f"{r[k]:.4g}" for k in OUTPUT_NAMES), "yes" if r["stroke_ok"] else "NO",
                 "yes" if r["gap_ok"] else "NO"] for label, r in rows]
        if "car" in d:
            lines.append("(the full car: the columns pool its four corners; each corner, the body and the seat below)")
        lines += _format(cols, body, markdown)
        if "car" in d:
            lines += car_lines(d)
        if d["mean_coefficients"]:
            lines.append("mean coefficients applied: " + ", ".join(f"{k} {v:.0f} N s/m"
                                                                    for k, v in d["mean_coefficients"].items()))
        if "timing" in d:
            t = d["timing"]
            report = t["plant_report"]
            if report:
                level = {"0": "OK", "1": "WARN", "2": "ERROR"}.get(report.get("level", ""), "?")
                lines.append(f"the plant's last report: {level} ({report.get('message', '')})")
            age = t["command_age_steps_counts"]
            ages = ", ".join(f"{a}: {n}" for a, n in sorted(age.items())[:6]) + (" ..." if len(age) > 6 else "")
            lines.append(f"timing: real-time factor {t['real_time_factor']:.5f} (from the first step; the start-up "
                         f"wait for the first answer {t['start_wait_s']:.3f} s), fresh commands "
                         f"{100 * t['fresh_fraction']:.3f} % (steps applying the answer to the state before), "
                         f"command latency p50/p99/max "
                         f"{'/'.join(f'{v:.0f}' for v in t['latency_us_p50_p99_max'])} us (recorder arrivals); "
                         f"plant steps {t['steps']}, late {t['late_steps']}, fail-safe {t['fail_safe_steps']}, "
                         f"lateness p50/p99/max {'/'.join(f'{v:.0f}' for v in t['lateness_us_p50_p99_max'])} us, "
                         f"command age (steps: count) {ages or 'not recorded'}")
        lines.append("")
    lines.append(f"({CONSTRAINTS})")
    lines.append("")
    if len(data["bags"]) > 1:
        ref = data["bags"][0]["label"]
        lines.append(f"**improvement against {ref}, % (positive = better)**\n" if markdown
                     else f"improvement against {ref}, % (positive = better)")
        body = []
        for d in data["bags"][1:]:
            for segment, imp in d["improvement_percent"].items():
                body.append([d["label"], segment, *(f"{imp[k]:+.2f}" for k in OUTPUT_NAMES)])
        lines += _format(["bag", "segment", *OUTPUT_NAMES], body, markdown)
    return "\n".join(lines).rstrip()


def _format(cols: list[str], body: list[list[str]], markdown: bool) -> list[str]:
    if markdown:
        return ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|",
                *("| " + " | ".join(row) + " |" for row in body), ""]
    widths = [max(len(c), *(len(r[i]) for r in body)) if body else len(c) for i, c in enumerate(cols)]
    fmt = "  ".join(f"{{:<{w}}}" if i < 1 else f"{{:>{w}}}" for i, w in enumerate(widths))
    return [fmt.format(*cols), *(fmt.format(*row) for row in body)]


def _plot(out: Path, labels: list[str], scores: list[BagScore], window: tuple[float, float] | None,
          timings: list[BagTiming | None]) -> list[Path]:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--plot {out}: cannot make the folder: {exc.strerror or exc}") from None
    traces, tables = [], []
    for label, s in zip(labels, scores):
        r = s.run
        assert r is not None
        # a full car's plots draw its front-left corner (its first four columns); its CSV holds every output
        traces.append(Trace(f"{label}, corner fl" if r.full_car else label, r.t, r.outputs[:, :4], r.applied_t,
                            r.coefficients, r.dampers))
        tables.append(Trace(label, r.t, r.outputs, r.applied_t, r.coefficients, r.dampers, r.output_names))
    window = window or default_window(traces)
    ran = _describe(scores[0])
    road = (f"road {ran.get('segments') or ran.get('road', '?')}, {ran.get('km/h', '?')} km/h, "
            f"seed {ran.get('seed', '?')}")
    in_window = _road_class(scores[0], *window)
    bags = ", ".join(labels)
    written = [plot_time_series(traces, out / "time_series.png", window,
                                f"Time responses: {bags} (cf. paper Fig. 7)\n{road}"
                                + (f"; class {in_window} in the window" if in_window else "")),
               plot_psd(traces, out / "psd.png", f"PSD of the responses: {bags} (cf. paper Fig. 8)\n{road}")]
    written += [write_series_csv(tr, out / f"{tr.label}.csv") for tr in tables]
    if all(t is not None for t in timings):
        written.append(plot_timing(labels, [t.latencies_us for t in timings if t is not None],
                                   [t.command_age_counts for t in timings if t is not None], out / "timing.png"))
    return written


def _topic_pair(text: str) -> tuple[str, str]:
    topic, sep, name = text.partition(":=")
    if not sep or not topic or not name:
        raise argparse.ArgumentTypeError(f"{text!r}: write TOPIC:=NAME, e.g. iwm/outputs:=/car/outs")
    return topic, name


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    if args.window is not None and not args.window[0] < args.window[1]:
        raise ConfigError(f"--window {args.window[0]:g} {args.window[1]:g}: T0 must be below T1 (s)")
    limits = load_limits()
    taken: set[str] = set()
    labels, scores, timings = [], [], []
    for bag in args.bags:
        run = read_bag(bag, args.namespace, dict(args.topic))
        labels.append(_label(bag, taken))
        scores.append(score_run(run, args.segment))
        timings.append(timing_of(run) if args.timing else None)
    bags = [_bag_data(label, s, t, limits) for label, s, t in zip(labels, scores, timings)]
    for d, s in zip(bags[1:], scores[1:]):
        d["improvement_percent"] = _improvements(scores[0], s, bags[0])
        if "car" in d and "car" in bags[0]:
            d["car_improvement_percent"] = car_improvements(bags[0]["car"], d["car"])
    data: dict[str, Any] = {"bags": bags, "reference": labels[0],
                            "limits_m": {"stroke": limits.stroke_limit, "gap": limits.gap_limit},
                            "road_warning": _road_warning(labels, scores)}
    if args.plot is not None:
        data["plots"] = [str(p) for p in _plot(args.plot, labels, scores,
                                                   tuple(args.window) if args.window else None, timings)]
    if args.json:
        print(json.dumps(jsonable(data), indent=2))
    else:
        print(_table(data, args.markdown, limits))
        if args.plot is not None:
            print(f"plots and CSV: {', '.join(data['plots'])}")
    incomplete = [d for d in bags if not d["complete"]]
    if args.strict and incomplete:
        for d in incomplete:
            why = _missing_line(d) if d["missing"] else f"{d['label']}: {_status(d)}"
            print(f"score: error: --strict: {why}", file=sys.stderr)
        return 4
    return 0


def main(argv: list[str] | None = None) -> int:
    """``score BAG ...``: the RMS, timing and completeness of bags.

    Parameters
    ----------
    argv : list of str, optional
        The command's arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status (0 done, 2 bad input, others as ``--help`` says).
    """
    return run_command("score", lambda: _main(argv))


if __name__ == "__main__":
    sys.exit(main())
