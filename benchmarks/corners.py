"""Four corners at once: four quarter-car graphs under /fl, /fr, /rl and /rr, in real time, on this machine.

    python benchmarks/corners.py [--duration 20] [--corners fl fr rl rr] [--load 0]

Each corner is the README's graph of four processes (recorder, road, controller, plant) in its
own namespace (``--ros-args -r __ns:=/fl``), its own seed, its own bag: 16 processes, the
plants and controllers at SCHED_FIFO as usual. Prints per corner the plant's real-time
factor, fresh commands, latency p99, stalls, what the recorder lost, the plant's timer probe,
and the CPU of every process over the run's steady part (``realtime.steady_cpu``); then the
whole. ``--load N`` adds N busy processes and a disk writer (``load.py``).
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from iwm_bag.timing import bag_timing
from iwm_runtime.environment import graph_environment

sys.path.insert(0, str(Path(__file__).parent))
from load import Load
from realtime import INSTALL, _sample_cpu, exe, steady_cpu

CORNERS = ("fl", "fr", "rl", "rr")


def start_corner(ns: str, seed: int, duration: float, workdir: Path, env: dict[str, str]
                 ) -> dict[str, subprocess.Popen[bytes]]:
    remap = ["-r", f"__ns:=/{ns}", "--log-level", "warn"]
    return {
        "recorder": subprocess.Popen([exe("iwm_bag", "recorder"), "--ros-args", "-p", f"output:={workdir / ns}",
                                      *remap], env=env, cwd=workdir),
        "road": subprocess.Popen([exe("iwm_road", "road_node"), "--ros-args", "--params-file",
                                  str(INSTALL / "iwm_road/share/iwm_road/config/road.yaml"), "-p", f"seed:={seed}",
                                  "-p", f"duration:={duration / 3:.6g}", *remap], env=env, cwd=workdir),
        "controller": subprocess.Popen([exe("iwm_controller", "controller_node"), "--ros-args", "-p", "design:=table3",
                                        *remap], env=env, cwd=workdir),
        "plant": subprocess.Popen([exe("iwm_plant", "plant_node"), "--ros-args", "-p", f"duration:={duration}",
                                   "-p", "wait_subscribers:=1", "-p", "design:=table3", *remap], env=env, cwd=workdir,
                                  stderr=subprocess.DEVNULL),
    }


def _wait(p: subprocess.Popen[bytes], timeout: float = 30.0) -> int | str:
    """The exit status, or "hung" (then killed) when it has not ended within ``timeout`` s."""
    try:
        return p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()
        return "hung"


def run(corners: tuple[str, ...], duration: float, workdir: Path) -> None:
    env = graph_environment(90)
    graphs = {ns: start_corner(ns, i + 1, duration, workdir, env) for i, ns in enumerate(corners)}
    procs = {f"{ns} {name}": p for ns, g in graphs.items() for name, p in g.items()}
    plants = [g["plant"] for g in graphs.values()]
    samples: list[tuple[float, dict[str, float]]] = []
    # sampled until the first plant ends: the steady part is when all four ran
    sampler = threading.Thread(target=_sample_cpu, args=(procs, plants[0], samples), daemon=True)
    sampler.start()
    for p in plants:
        p.wait(timeout=duration * 3 + 120)
    sampler.join()
    time.sleep(1.5)
    for g in graphs.values():
        for name, p in g.items():
            if name != "plant":
                p.send_signal(signal.SIGINT)
    statuses = {name: _wait(p) for name, p in procs.items()}
    cpu = steady_cpu(samples, duration)
    print(f"\n== {len(corners)} corners, {duration:g} s each, {time.strftime('%Y-%m-%d %H:%M %Z')}")
    for ns in corners:
        t = bag_timing(workdir / ns)
        plant = next((v for k, v in t.diagnostics.items() if k.endswith("timing (whole run)")), {})
        probed = int(plant.get("machine timer wake-ups probed", "0") or 0)
        late = int(plant.get("machine timer wake-ups > 1 ms late", "0") or 0)
        corner_cpu = sum(v for k, v in cpu.items() if k.startswith(f"{ns} "))
        print(f"/{ns}: plant exit {statuses[f'{ns} plant']}, recorder exit {statuses[f'{ns} recorder']}; "
              f"factor {plant.get('real-time factor', '?')}, fresh {plant.get('fresh-command fraction', '?')}, "
              f"latency p99 {plant.get('command latency p99 (us)', '?')} us, stalls {plant.get('stalls', '?')}, "
              f"fail-safe steps {plant.get('fail-safe steps', '?')}; bag file complete {t.complete}; "
              f"machine timer {late} of {probed} wake-ups > 1 ms late; "
              f"CPU {corner_cpu:.1f} % of a core")
    print("CPU % of a core over the steady part: " + ", ".join(f"{k} {v:.1f}" for k, v in cpu.items()))
    print(f"total {sum(cpu.values()):.1f} of 200")


def main() -> None:
    sys.stdout.reconfigure(line_buffering=True)  # type: ignore[attr-defined]
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=20.0, help="s of sim time per corner (default 20)")
    p.add_argument("--corners", nargs="+", default=list(CORNERS), choices=CORNERS, help="the corners to run")
    p.add_argument("--load", type=int, default=0, metavar="N", help="busy processes beside (default 0)")
    p.add_argument("--keep", type=Path, default=None, metavar="DIR", help="keep the bags in DIR")
    args = p.parse_args()
    with tempfile.TemporaryDirectory(prefix="iwm_corners_") as tmp, Load(args.load, args.load > 0):
        workdir = (args.keep or Path(tmp)).resolve()
        workdir.mkdir(parents=True, exist_ok=True)
        run(tuple(args.corners), args.duration, workdir)


if __name__ == "__main__":
    main()
