"""Lockstep starts in a row, separate processes, none may get stuck.

    python benchmarks/lockstep_starts.py [--runs 100] [--duration 0.3]

Each run starts the installed road node, controller and plant (lockstep) as separate
processes in a rotating order (plant first and controller last among them, the fair
case of issue 8), waits for the plant to finish its run, and checks its exit status and
its "done" line; with ``--record`` a recorder joins each run and the bag must hold every
message its publishers report. Prints one line per run that went wrong and a summary: runs, stuck (the
plant did not finish within the timeout), wrong exit status, seconds per run.
"""

from __future__ import annotations

import argparse
import itertools
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from iwm_runtime.environment import graph_environment

INSTALL = Path(__file__).resolve().parents[1] / "ros2_ws" / "install"
ORDERS = list(itertools.permutations(("plant", "road", "controller")))


def exe(package: str, name: str) -> str:
    return str(INSTALL / package / "lib" / package / name)


def one_run(order: tuple[str, ...], duration: float, timeout: float, domain: int,
            bag: Path | None = None) -> tuple[str, float]:
    env = {**graph_environment(), "ROS_DOMAIN_ID": str(domain)}
    quiet = ["--log-level", "warn"]
    commands = {
        "plant": [exe("iwm_plant", "plant_node"), "--ros-args", "-p", "mode:=lockstep",
                  "-p", f"duration:={duration}", "-p", "stall_timeout:=20.0", "--log-level", "info"],
        "road": [exe("iwm_road", "road_node"), "--ros-args", "-p", "road:=C", "-p", f"duration:={duration + 0.5}",
                 *quiet],
        "controller": [exe("iwm_controller", "controller_node"), "--ros-args", *quiet],
    }
    if bag is not None:
        order = (*order, "recorder")
        commands["recorder"] = [exe("iwm_bag", "recorder"), "--ros-args", "-p", f"output:={bag}", *quiet]
        commands["plant"] += ["-p", "wait_subscribers:=1"]
    procs: dict[str, subprocess.Popen[str]] = {}
    start = time.monotonic()
    try:
        for name in order:
            procs[name] = subprocess.Popen(commands[name], env=env, stdout=subprocess.DEVNULL,
                                           stderr=subprocess.PIPE if name == "plant" else subprocess.DEVNULL,
                                           text=True)
            time.sleep(0.3)
        try:
            _, err = procs["plant"].communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            return "stuck", time.monotonic() - start
        status = procs["plant"].returncode
        if status != 0 or "done:" not in err:
            return f"exit {status}: {err.strip().splitlines()[-1] if err.strip() else ''}", time.monotonic() - start
        if bag is not None:
            time.sleep(1.5)  # the controller's next report
            procs["recorder"].send_signal(signal.SIGINT)
            procs["recorder"].wait(timeout=10)
            lost = _lost(bag)
            shutil.rmtree(bag, ignore_errors=True)
            if lost:
                return f"recorded != published (recorded, published): {lost}", time.monotonic() - start
        return "ok", time.monotonic() - start
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


def _lost(bag: Path) -> dict[str, tuple[int, int]]:
    """Topics whose recorded count differs from the count their publisher reports."""
    from iwm_bag.timing import bag_timing

    t = bag_timing(bag)
    published = {k.removeprefix("published "): int(v) for d in t.diagnostics.values() for k, v in d.items()
                 if k.startswith("published ") and k != "published until (s)"}
    return {topic: (t.messages.get(topic, 0), n) for topic, n in published.items()
            if topic != "/iwm/road_preview" and t.messages.get(topic, 0) != n}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=100)
    p.add_argument("--duration", type=float, default=0.3, help="s of sim time per run")
    p.add_argument("--timeout", type=float, default=60.0, help="s of wall time before a run counts as stuck")
    p.add_argument("--record", action="store_true",
                   help="add a recorder to each run and check recorded = published on every topic")
    args = p.parse_args()
    outcomes: dict[str, int] = {}
    times = []
    for i in range(args.runs):
        order = ORDERS[i % len(ORDERS)]
        bag = Path(tempfile.gettempdir()) / f"lockstep_start_{os.getpid()}_{i}" if args.record else None
        outcome, seconds = one_run(order, args.duration, args.timeout, domain=70 + (os.getpid() + i) % 30, bag=bag)
        times.append(seconds)
        key = "ok" if outcome == "ok" else ("stuck" if outcome == "stuck" else "wrong exit")
        outcomes[key] = outcomes.get(key, 0) + 1
        if outcome != "ok":
            print(f"run {i + 1} ({' -> '.join(order)}): {outcome}", flush=True)
    print(f"{args.runs} lockstep starts, separate processes, orders rotating over all 6: "
          f"{outcomes.get('ok', 0)} finished, {outcomes.get('stuck', 0)} stuck, "
          f"{outcomes.get('wrong exit', 0)} wrong exit status; {sum(times) / len(times):.1f} s per run")
    sys.exit(0 if outcomes.get("ok", 0) == args.runs else 1)


if __name__ == "__main__":
    main()
