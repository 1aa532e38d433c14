"""Start-up and stop of the installed executables: ``--help``, a node made and ready, and the
time from its SIGINT to its exit.

    python benchmarks/startup.py [--runs 5] [--load N] [--in-graph]

For each executable, as separate processes from a scratch directory (what ``ros2 run``
starts): the wall time of ``--help`` to its exit, and the wall time from the process's
start to its first log line, which each node writes once it is made: parameters read and
checked, publishers and subscriptions created, the controller's compiled laws loaded (its
first law call); and for the plant, which loads its compiled kernel in a thread while it
waits for its peers, the time to its "kernel loaded" line too ("can step"). Nothing else runs in the graph, so
discovery is not part of it. Prints best and median of ``--runs`` per row; compare rows
within one run (this machine's timings vary several-fold between hours). ``--load N`` runs it
all beside N busy processes and a disk writer (``load.Load``); the stop column is the worst
run's, the one the promise "every node stops within 2 s of SIGINT" is about.

``--in-graph``: the stops in a running graph instead (what the fault campaign did): the four
nodes started together, the plant in real time; ``--settle`` s after its kernel is loaded, SIGINT
to the controller, the road node, the plant and the recorder in turn, each awaited before the
next; the wall time from each signal to its process's exit, median / worst over the runs.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from iwm_runtime.environment import graph_environment

sys.path.insert(0, str(Path(__file__).parent))
from load import Load
from lockstep_starts import exe  # the installed executable, as ros2 run finds it

EXECUTABLES = {
    "plant_node": ("iwm_plant", []),
    "road_node": ("iwm_road", []),
    "controller_node": ("iwm_controller", []),
    "recorder": ("iwm_bag", ["-p", "output:={scratch}/bag"]),
}
READY_TIMEOUT = 60.0  # s
# the line after which a node can do its work, when that is later than being made: the plant
# loads its compiled kernel while it is already discoverable and waits for its peers
STEP_MARKERS = {"plant_node": "kernel loaded"}


def help_seconds(command: list[str], cwd: str, env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run([*command, "--help"], cwd=cwd, env=env, stdout=subprocess.DEVNULL, check=True)
    return time.perf_counter() - start


def ready_seconds(command: list[str], args: list[str], cwd: str, env: dict[str, str],
                  marker: str | None = None) -> tuple[float, float | None, float]:
    """From the start to the node's first log line (rclpy logs to stderr), to the first line
    containing ``marker`` (the plant's "kernel loaded": from then on it can step), and from
    the SIGINT sent then to the process's exit."""
    start = time.perf_counter()
    proc = subprocess.Popen([*command, "--ros-args", *args], cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline()
        first = time.perf_counter() - start
        if not line:
            raise RuntimeError(f"{command[0]} wrote nothing and exited {proc.wait()}")
        marked = None
        while marker is not None and line:
            if marker in line:
                marked = time.perf_counter() - start
                break
            line = proc.stderr.readline()
    finally:
        stop = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=READY_TIMEOUT)  # its last lines drained, not left to block it
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return first, marked, time.perf_counter() - stop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per row (default 5)")
    parser.add_argument("--load", type=int, default=0, help="busy processes beside it (and a disk writer; 0: none)")
    parser.add_argument("--in-graph", action="store_true", help="the stops of the nodes of a running graph")
    parser.add_argument("--settle", type=float, default=8.0, metavar="S",
                        help="--in-graph: s after the plant's kernel is loaded before the first stop (default 8)")
    args = parser.parse_args()
    with Load(args.load) if args.load else contextlib.nullcontext():
        if args.in_graph:
            in_graph(args.runs, args.load, args.settle)
        else:
            run(args.runs, args.load)


STOP_ORDER = ("controller_node", "road_node", "plant_node", "recorder")


def graph_stops(scratch: str, env: dict[str, str], settle: float) -> dict[str, float]:
    """One graph started, run ``settle`` s past the plant's kernel, its nodes stopped in turn:
    each node's seconds from SIGINT to exit."""
    procs = {}
    for name in ("recorder", "road_node", "controller_node", "plant_node"):
        package, extra = EXECUTABLES[name]
        args = [a.format(scratch=scratch) for a in extra]
        if name == "plant_node":
            args += ["-p", "duration:=30", "-p", "wait_subscribers:=1"]
        procs[name] = subprocess.Popen([exe(package, name), "--ros-args", *args], cwd=scratch, env=env,
                                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    stops: dict[str, float] = {}
    try:
        plant = procs["plant_node"]
        assert plant.stderr is not None
        end = time.monotonic() + READY_TIMEOUT
        while time.monotonic() < end:  # the plant steps once its peers and first answer are in
            line = plant.stderr.readline()
            if not line or "kernel loaded" in line:
                break
        time.sleep(settle)
        for name in STOP_ORDER:
            proc = procs[name]
            start = time.perf_counter()
            proc.send_signal(signal.SIGINT)
            try:
                proc.communicate(timeout=READY_TIMEOUT)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()
            stops[name] = time.perf_counter() - start
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    return stops


def in_graph(runs: int, load: int, settle: float) -> None:
    time.sleep(2.0 if load else 0.0)
    print(f"{load} busy processes; load average {os.getloadavg()[0]:.2f}; a running graph's nodes stopped in turn "
          f"({', '.join(STOP_ORDER)}), {runs} runs; SIGINT to exit, s: median / worst")
    with tempfile.TemporaryDirectory() as scratch:
        env = {**graph_environment(), "ROS_DOMAIN_ID": str(100 + os.getpid() % 100)}
        timed = []
        for i in range(runs):
            folder = Path(scratch) / str(i)  # each run's own bag folder
            folder.mkdir()
            timed.append(graph_stops(str(folder), env, settle))
        for name in STOP_ORDER:
            stops = [t[name] for t in timed]
            print(f"{name:<16} {statistics.median(stops):6.2f} / {max(stops):5.2f}")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    sys.stdout.flush()


def run(runs: int, load: int) -> None:
    time.sleep(2.0 if load else 0.0)  # the load settled
    print(f"{load} busy processes; load average {os.getloadavg()[0]:.2f}; best / median of {runs} runs, s "
          "(stop: median / worst)")
    print(f"{'executable':<16} {'--help':>15} {'ready':>15} {'can step':>15} {'stop':>15}")
    with tempfile.TemporaryDirectory() as scratch:
        env = {**graph_environment(), "ROS_DOMAIN_ID": str(100 + os.getpid() % 100)}
        for name, (package, extra) in EXECUTABLES.items():
            command = [exe(package, name)]
            node_args = [a.format(scratch=scratch) for a in extra]
            helps = [help_seconds(command, scratch, env) for _ in range(runs)]
            marker = STEP_MARKERS.get(name)
            timed = [ready_seconds(command, node_args, scratch, env, marker) for _ in range(runs)]
            readies = [first for first, _, _ in timed]
            steps = [marked for _, marked, _ in timed if marked is not None]
            stops = [stop for _, _, stop in timed]
            stepping = f"{min(steps):6.2f} / {statistics.median(steps):5.2f}" if steps else f"{'(as ready)':>15}"
            print(f"{name:<16} {min(helps):6.2f} / {statistics.median(helps):5.2f}   "
                  f"{min(readies):6.2f} / {statistics.median(readies):5.2f}   {stepping}   "
                  f"{statistics.median(stops):6.2f} / {max(stops):5.2f}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
