"""``score``: RMS of SMA, TD, SD, MGD from a recorded MCAP bag (offline, no ROS needed)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from ..bag_timing import bag_timing
from ..bags import score_bag
from .common import CommandParser, jsonable, positive_float, run_command

__all__ = ["main"]


def _main(argv: list[str] | None) -> int:
    p = CommandParser(prog="score", description=__doc__.splitlines()[0])
    p.add_argument("bag", type=Path, help="an .mcap file written by the recorder")
    p.add_argument("--segment", type=positive_float("s"), default=None, metavar="S",
                   help="also score consecutive segments of S seconds of sim time (10 for the paper's drive)")
    p.add_argument("--timing", action="store_true",
                   help="also the run's timing: real-time factor, fresh commands, latency, period (from the "
                        "recorder's arrival times) and the plant's last /diagnostics report")
    p.add_argument("--namespace", default=None, metavar="NS",
                   help="the graph to score when the bag holds several (e.g. /fl); default: the one it holds")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    s = score_bag(args.bag, args.segment, args.namespace)
    assert s.overall is not None
    data: dict[str, Any] = {"bag": str(s.path), "namespace": s.namespace or "/", "complete": s.complete,
            "file_complete": s.file_complete, "run_finished": s.run_finished,
            "sim_duration_s": s.sim_duration,
            "messages": s.messages, **s.overall.as_dict(), "mean_coefficients": s.mean_coefficients,
            "segments": [{"t0_s": a, "t1_s": b, **r.as_dict()} for a, b, r in s.segments]}
    timing = bag_timing(args.bag, args.namespace) if args.timing else None
    if timing is not None:
        data["timing"] = {"real_time_factor": timing.real_time_factor, "fresh_fraction": timing.fresh_fraction,
                          "latency_us_p50_p99_max": timing.latency_us, "period_us_p50_p99_max": timing.period_us,
                          "diagnostics": timing.diagnostics}
    if args.json:
        print(json.dumps(jsonable(data), indent=2))
    else:
        print(f"{s.path}: {s.sim_duration:.3f} s of sim time, {sum(s.messages.values())} messages"
              + ("" if s.file_complete else f" (the file ends early or is damaged, {s.damage}: scored up to there)")
              + (" (the plant did not finish as planned: killed, stopped or failed)" if s.run_finished is False
                 else " (no final report of the plant: not known to have finished)" if s.run_finished is None
                 else ""))
        print(f"{'segment':<16}{'SMA m/s^2':>12}{'TD m':>12}{'SD m':>12}{'MGD m':>12}")
        rows = [(f"{a:.1f}-{b:.1f} s", r) for a, b, r in s.segments] + [("all", s.overall)]
        for label, r in rows:
            print(f"{label:<16}{r.SMA:>12.4g}{r.TD:>12.4g}{r.SD:>12.4g}{r.MGD:>12.4g}")
        if timing is not None:
            print(f"timing (recorder arrivals): real-time factor {timing.real_time_factor:.5f}, fresh commands "
                  f"{100 * timing.fresh_fraction:.3f} %, command latency p50/p99/max "
                  f"{'/'.join(f'{v:.0f}' for v in timing.latency_us)} us, state period p50/p99/max "
                  f"{'/'.join(f'{v:.0f}' for v in timing.period_us)} us")
            for name, values in sorted(timing.diagnostics.items()):
                if name.endswith("(whole run)"):
                    print(f"{name}: level {values.get('level')} ({values.get('message')}); "
                          + ", ".join(f"{k} {values[k]}" for k in ("real-time factor", "fresh-command fraction",
                                                                    "command latency p99 (us)", "fail-safe steps",
                                                                    "late steps") if k in values))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_command("score", lambda: _main(argv))


if __name__ == "__main__":
    sys.exit(main())
