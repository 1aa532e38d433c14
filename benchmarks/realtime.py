"""Real-time graph benchmark: the four processes as the README's separate terminals start
them, DURATION s of sim time (default 60), figures from the plant's own counters and from
the bag; then the same once more with one busy-loop process competing for a core.

    python benchmarks/realtime.py [--duration 60] [--runs 1] [--no-load] [--plant-args ...]

Prints, per run: real-time factor, fresh-command fraction, command latency and period
p50/p99/max, late steps, stalls, fail-safe steps (plant: /diagnostics, last whole-run
report in the bag; bag: recorder arrival times), messages published vs recorded per
topic, and CPU % of a core per process (utime + stime from /proc over the run's wall time).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from iwm_core.bag_timing import bag_timing
from iwm_core.bags import score_bag
from iwm_msgs_py.environment import graph_environment

TOP = Path(__file__).resolve().parents[1]
INSTALL = TOP / "ros2_ws" / "install"
DESIGN = INSTALL / "iwm_core" / "share" / "iwm_core" / "config" / "paper_table3.yaml"
TICK = os.sysconf("SC_CLK_TCK")


def exe(package: str, name: str) -> str:
    return str(INSTALL / package / "lib" / package / name)


def cpu_seconds(pid: int) -> float:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / TICK  # utime + stime


def run(duration: float, load: bool, plant_args: list[str], workdir: Path, rt: bool = True,
        rogue: bool = False) -> dict[str, object]:
    bag = workdir / f"realtime_{'load' if load else 'quiet'}_{time.time_ns()}"  # a bag folder
    env = graph_environment(60)
    quiet = ["--log-level", "warn"]
    no_rt = [] if rt else ["-p", "rt_priority:=0"]
    segment = f"{duration / 3:.6g}"
    segment = segment if "." in segment else segment + ".0"
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if load else None
    hostile = subprocess.Popen([sys.executable, str(Path(__file__).with_name("rogue.py"))], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) if rogue else None
    others = {
        "recorder": subprocess.Popen([exe("iwm_plant", "recorder"), "--ros-args", "-p", f"output:={bag}", *quiet],
                                     env=env, cwd=workdir),
        "road": subprocess.Popen([exe("iwm_road", "road_node"), "--ros-args", "--params-file",
                                  str(INSTALL / "iwm_road/share/iwm_road/config/road.yaml"),
                                  "-p", f"duration:={segment}", *quiet], env=env, cwd=workdir),
        "controller": subprocess.Popen([exe("iwm_controller", "controller_node"), "--ros-args",
                                        "-p", f"params_file:={DESIGN}", *no_rt, *quiet], env=env, cwd=workdir),
    }
    plant = subprocess.Popen([exe("iwm_plant", "plant_node"), "--ros-args", "-p", f"duration:={duration}",
                              "-p", "wait_subscribers:=1", "-p", f"params_file:={DESIGN}", *no_rt, *plant_args],
                             env=env, cwd=workdir, stderr=subprocess.PIPE, text=True)
    procs = {"plant": plant, **others}
    start_cpu = {name: cpu_seconds(p.pid) for name, p in procs.items()}
    t_start = time.monotonic()
    _, plant_err = plant.communicate(timeout=duration * 3 + 120)
    t_run = time.monotonic() - t_start
    end_cpu = {name: cpu_seconds(p.pid) for name, p in others.items()}
    time.sleep(1.5)  # the controller's and road node's next 1 Hz report, recorded
    for p in others.values():
        p.send_signal(signal.SIGINT)
    for p in others.values():
        p.wait(timeout=30)
    for extra in (busy, hostile):
        if extra is not None:
            extra.kill()
            extra.wait()
    # the plant's CPU: children's times are gone once it exited, so read its own summary instead
    cpu = {name: 100 * (end_cpu[name] - start_cpu[name]) / t_run for name in others}
    offline = subprocess.run([exe("iwm_core", "simulate"), "--model", "dva", "--road", "drive", "--duration", segment,
                              "--seed", "1", "--params", str(DESIGN), "--controller", "hybrid", "--json"],
                             capture_output=True, text=True, check=True)
    return {"bag": bag, "plant_stderr": plant_err, "plant_status": plant.returncode, "cpu": cpu,
            "wall": t_run, "load": load, "rt": rt, "rogue": rogue, "offline": json.loads(offline.stdout)}


def plant_cpu_percent(stderr: str) -> float:
    for line in stderr.splitlines():
        if line.strip().startswith("cpu "):
            return float(line.split()[1])
    return float("nan")


def report(result: dict[str, object]) -> None:
    bag = Path(str(result["bag"]))
    t = bag_timing(bag)
    plant = next((v for k, v in t.diagnostics.items() if k.endswith("timing (whole run)")), {})
    controller = next((v for k, v in t.diagnostics.items() if k.endswith(": commands")), {})
    road = next((v for k, v in t.diagnostics.items() if k.endswith(": preview")), {})
    cpu = dict(result["cpu"])  # type: ignore[call-overload]
    cpu["plant"] = plant_cpu_percent(str(result["plant_stderr"]))
    title = ("with one busy-loop process competing" if result["load"] else "quiet machine") + (
        "" if result["rt"] else ", normal scheduling (rt_priority 0)") + (
        ", a 1 kHz hostile command publisher" if result["rogue"] else "")
    print(f"\n== {title}: plant exit {result['plant_status']}, {result['wall']:.1f} s wall, bag {bag}")
    print(f"{'':40}{'plant':>22}{'bag':>22}")
    print(f"{'real-time factor':40}{plant.get('real-time factor', '?'):>22}{t.real_time_factor:>22.5f}")
    print(f"{'fresh-command fraction':40}{plant.get('fresh-command fraction', '?'):>22}{t.fresh_fraction:>22.5f}")
    for label, key, values in (("command latency (us)", "command latency", t.latency_us),
                               ("period (us)", "period", t.period_us)):
        ours = " / ".join(plant.get(f"{key} {q} (us)", "?") for q in ("p50", "p99", "max"))
        bags = " / ".join(f"{v:.0f}" for v in values)
        print(f"{label + ' p50 / p99 / max':40}{ours:>22}{bags:>22}")
    for key in ("late steps", "stalls", "fail-safe steps", "road holds", "refused commands"):
        print(f"{key:40}{plant.get(key, '?'):>22}")
    print(f"level: {plant.get('level', '?')} ({plant.get('message', '?')})")
    published = {k.removeprefix("published "): v for d in (plant, controller, road) for k, v in d.items()
                 if k.startswith("published ")}
    print(f"{'topic':40}{'published':>22}{'recorded':>22}")
    for topic, n in sorted(published.items()):
        print(f"{topic:40}{n:>22}{t.messages.get(topic, 0):>22}")
    print("CPU % of a core: " + ", ".join(f"{k} {v:.0f}" for k, v in cpu.items())
          + f"; total {sum(cpu.values()):.0f} of 200")
    online = score_bag(bag).overall
    offline = dict(result["offline"])  # type: ignore[call-overload]
    if online is not None:
        print("RMS of the bag vs the offline run (same seed, design, law): " + ", ".join(
            f"{k} {100 * (getattr(online, k) / offline[k] - 1):+.3f} %" for k in ("SMA", "TD", "SD", "MGD")))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0, help="s of sim time per run")
    p.add_argument("--runs", type=int, default=1, help="runs per condition")
    p.add_argument("--no-load", action="store_true", help="skip the run with a competing busy loop")
    p.add_argument("--load-only", action="store_true", help="only the run with a competing busy loop")
    p.add_argument("--no-rt", action="store_true", help="plant and controller with rt_priority:=0")
    p.add_argument("--rogue", action="store_true", help="also run benchmarks/rogue.py: 1 kHz hostile commands")
    p.add_argument("--keep", type=Path, default=None, metavar="DIR", help="keep the bags in DIR")
    p.add_argument("--plant-args", nargs=argparse.REMAINDER, default=[], help="extra plant --ros-args")
    args = p.parse_args()
    conditions = [c for c in (False, True) if not (c and args.no_load) and not (not c and args.load_only)]
    with tempfile.TemporaryDirectory(prefix="iwm_realtime_") as tmp:
        workdir = args.keep or Path(tmp)
        workdir.mkdir(parents=True, exist_ok=True)
        for load in conditions:
            for _ in range(args.runs):
                report(run(args.duration, load, args.plant_args, workdir.resolve(), rt=not args.no_rt,
                           rogue=args.rogue))


if __name__ == "__main__":
    main()
