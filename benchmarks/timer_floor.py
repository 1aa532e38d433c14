"""The machine's own timer floor: a bare 1 kHz sleep loop at the plant's scheduling, nothing else.

    python benchmarks/timer_floor.py [--seconds 5] [--priority 50] [--json]

Sleeps to absolute 1 ms deadlines on the steady clock (``iwm_core.loop.timer_probe.sleep_loop``,
the loop the plant's own probe thread runs) for SECONDS (SCHED_FIFO at PRIORITY when
the system allows, timer slack 1 ns, the collector frozen: the plant node's process settings)
and counts the wake-ups later than 0.5 ms and 1 ms past their deadline. Nothing of the graph runs in it: what it misses,
the machine missed, so beside a graph run (``realtime.py`` probes before and after each run)
it says how many of the graph's stale steps the machine alone would have caused.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np

from iwm_core.loop.timer_probe import PERIOD_NS, TimerProbe, sleep_loop
from iwm_runtime.process import apply_process_settings

__all__ = ["probe", "probe_process"]


def probe(seconds: float, priority: int = 50) -> dict[str, float | int | str]:
    """Run the loop here, with the plant node's process settings (``apply_process_settings``:
    SCHED_FIFO, timer slack, the collector frozen); its wake-ups' lateness figures and the
    scheduling it got."""
    notes = apply_process_settings(priority, -1)
    scheduling = next((note for note in notes if "SCHED_FIFO" in note), "normal")
    n = int(round(seconds * 1e9 / PERIOD_NS))
    TimerProbe.load()  # compiled before the first deadline
    late = sleep_loop(n)  # the plant's probe thread's loop (timer_probe), here in a process of its own
    return {"wakeups": n, "late_0.5ms": int((late > 500_000).sum()), "late_1ms": int((late > 1_000_000).sum()),
            "p99_us": float(np.percentile(late, 99) / 1e3), "max_us": float(late.max() / 1e3),
            "scheduling": scheduling}


def probe_process(seconds: float, priority: int = 50) -> dict[str, float | int | str]:
    """The same loop in a process of its own (its scheduling apart from the caller's)."""
    out = subprocess.run([sys.executable, __file__, "--seconds", str(seconds), "--priority", str(priority), "--json"],
                         capture_output=True, text=True, check=True, timeout=seconds * 3 + 30)
    return json.loads(out.stdout)  # type: ignore[no-any-return]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=5.0, help="s of 1 kHz wake-ups (default 5)")
    p.add_argument("--priority", type=int, default=50, help="SCHED_FIFO priority (0: normal; default 50)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    if not 0.01 <= args.seconds <= 3600:
        p.error(f"--seconds {args.seconds:g}: must be in [0.01, 3600]")
    res = probe(args.seconds, args.priority)
    if args.json:
        print(json.dumps(res))
        return
    n = int(res["wakeups"])
    half, one = int(res["late_0.5ms"]), int(res["late_1ms"])
    print(f"{n} wake-ups at 1 kHz ({res['scheduling']}): late > 0.5 ms {half} ({100 * half / n:.2f} %), "
          f"> 1 ms {one} ({100 * one / n:.2f} %); "
          f"lateness p99 {res['p99_us']:.0f} us, max {res['max_us']:.0f} us")


if __name__ == "__main__":
    main()
