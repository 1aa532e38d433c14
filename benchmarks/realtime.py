"""Real-time graph benchmark: the four processes as the README's separate terminals start
them, DURATION s of sim time (default 60), figures from the plant's own counters and from
the bag; quiet, and beside a load of normal-priority busy processes (and a disk writer).

    python benchmarks/realtime.py [--duration 60] [--runs 1] [--load 0 4 8] [--no-disk] [--rogue='ARGS']
                                  [--foxglove] [--controller LAW] [--model dva full_car] [--plant-args ...]

``--model full_car`` runs the whole car (one plant, controller and road node for it; the
bag scored per corner); several models alternate run by run within each condition, so their
figures come from the same minutes.

``--controller preview`` runs the preview law, its road node a look-ahead sensor of
``PREVIEW_M`` m (the law's 0.5 s is 8.3 m at 60 km/h; a frame every 10 steps comes on top).

Each ``--load N`` is one condition: N busy processes (``benchmarks/load.py``), plus a process
writing to disk unless ``--no-disk`` (N = 0: a quiet machine). Prints, per run: real-time
factor, fresh-command fraction, command latency and period p50/p99/max, late steps, stalls,
fail-safe steps (plant: /diagnostics, last whole-run report in the bag; bag: recorder arrival
times), messages published vs recorded per topic with the recorder's verdict and exit status
(a loss must be reported: "reported" when the recorder exited 4 naming it, "SILENT" when it
did not), CPU % of a core per process (utime + stime from /proc, all its threads, sampled every
``CPU_SAMPLE_S`` while the plant runs: over the run's steady part, its last DURATION - 2 s
before the plant's exit, without the start-up's imports and the end's drain), and
the machine's own timer floor under the same load (``timer_floor.py``, ``--floor`` s before and
after the run: a bare SCHED_FIFO 1 kHz sleep loop's wake-ups more than 1 ms late, beside the
graph's steps not fresh), and during it (the plant's own probe thread, its ``timer_probe``
parameter, reported in its /diagnostics).
The last lines sum up every run per condition.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from iwm_bag.scoring import score_bag
from iwm_bag.timing import bag_timing
from iwm_core.optimize.tuning import rule_score
from iwm_runtime.environment import graph_environment

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from load import DISK_RATE, Load
from timer_floor import probe_process

from tests.foxglove_client import Client, free_port

TOP = Path(__file__).resolve().parents[1]
INSTALL = TOP / "ros2_ws" / "install"
PREVIEW_M = 10.0  # m, the road node's sensor for --controller preview
TICK = os.sysconf("SC_CLK_TCK")
CPU_SAMPLE_S = 0.25  # s between two readings of every process's CPU time


def exe(package: str, name: str) -> str:
    return str(INSTALL / package / "lib" / package / name)


def cpu_seconds(pid: int) -> float:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / TICK  # utime + stime


def run(duration: float, load: int, disk: bool, plant_args: list[str], workdir: Path, rt: bool = True,
        rogue: list[str] | None = None, disk_rate: float = DISK_RATE, foxglove: bool = False,
        controller: str = "hybrid", floor_s: float = 5.0, model: str = "dva") -> dict[str, object]:
    bag = workdir / f"realtime_load{load}_{time.time_ns()}"  # a bag folder
    env = graph_environment(60 + load)
    quiet = ["--log-level", "warn"]
    no_rt = [] if rt else ["-p", "rt_priority:=0"]
    segment = f"{duration / 3:.6g}"
    priority = 50 if rt else 0
    with Load(load, disk and load > 0, disk_rate) as running:
        before = probe_process(floor_s, priority) if floor_s > 0 else None  # the machine's own, the same load
        result = _run(duration, load, bag, env, quiet, no_rt, segment, plant_args, workdir, rt, rogue, foxglove,
                      controller, model)
        after = probe_process(floor_s, priority) if floor_s > 0 else None
    return {**result, "disk": disk and load > 0, "load_text": running.describe(), "floor": (before, after)}


def _run(duration: float, load: int, bag: Path, env: dict[str, str], quiet: list[str], no_rt: list[str],
         segment: str, plant_args: list[str], workdir: Path, rt: bool, rogue: list[str] | None,
         foxglove: bool = False, controller: str = "hybrid", model: str = "dva") -> dict[str, object]:
    sensor = ["-p", f"preview_m:={PREVIEW_M}"] if controller == "preview" else []
    sensor += ["-p", f"model:={model}"]  # the road node's wheels
    hostile = subprocess.Popen([sys.executable, str(Path(__file__).with_name("rogue.py")), *rogue], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) if rogue is not None else None
    port = free_port() if foxglove else 0
    viewer = Client(port) if foxglove else None  # a Foxglove client, connected for the whole run
    if viewer is not None:
        viewer.start()
    others = {
        "recorder": subprocess.Popen([exe("iwm_bag", "recorder"), "--ros-args", "-p", f"output:={bag}",
                                      "-p", f"foxglove:={port}", *quiet], env=env, cwd=workdir),
        "road": subprocess.Popen([exe("iwm_road", "road_node"), "--ros-args", "--params-file",
                                  str(INSTALL / "iwm_road/share/iwm_road/config/road.yaml"),
                                  "-p", f"duration:={segment}", *sensor, *quiet], env=env, cwd=workdir),
        "controller": subprocess.Popen([exe("iwm_controller", "controller_node"), "--ros-args",
                                        "-p", "design:=table3", "-p", f"controller:={controller}",
                                        "-p", f"model:={model}", *no_rt, *quiet], env=env, cwd=workdir),
    }
    plant = subprocess.Popen([exe("iwm_plant", "plant_node"), "--ros-args", "-p", f"duration:={duration}",
                              "-p", "wait_subscribers:=1", "-p", "design:=table3", "-p", f"model:={model}", *no_rt,
                              *plant_args],
                             env=env, cwd=workdir, stderr=subprocess.PIPE, text=True)
    procs = {"plant": plant, **others}
    samples: list[tuple[float, dict[str, float]]] = []  # (monotonic s, CPU s per process)
    sampler = threading.Thread(target=_sample_cpu, args=(procs, plant, samples), daemon=True)
    t_start = time.monotonic()
    sampler.start()
    plant.communicate(timeout=duration * 3 + 120)  # its stderr read, so the pipe never fills
    t_run = time.monotonic() - t_start
    sampler.join()
    if viewer is not None:
        viewer.stop.set()
        viewer.join(timeout=5.0)
    time.sleep(1.5)  # the controller's and road node's next 1 Hz report, recorded
    for p in others.values():
        p.send_signal(signal.SIGINT)
    statuses = {}
    for name, p in others.items():
        try:
            statuses[name] = p.wait(timeout=30)
        except subprocess.TimeoutExpired:  # did not end on Ctrl-C: that is a finding too
            p.kill()
            p.wait()
            statuses[name] = "hung"
    if hostile is not None:
        hostile.kill()
        hostile.wait()
    cpu = steady_cpu(samples, duration)
    offline, passive = (json.loads(subprocess.run(
        [exe("iwm_core", "simulate"), "--model", model, "--road", "drive", "--duration", segment, "--seed", "1",
         "--design", "table3", "--controller", law, "--json"], capture_output=True, text=True, check=True).stdout)
        for law in (controller, "passive"))
    return {"bag": bag, "plant_status": plant.returncode, "cpu": cpu, "model": model,
            "wall": t_run, "load": load, "rt": rt, "rogue": rogue, "offline": offline, "passive": passive,
            "segment": float(segment),
            "statuses": statuses,
            "viewer": None if viewer is None else ({t: len(m) for t, m in viewer.messages.items()}, viewer.error)}


def _sample_cpu(procs: dict[str, subprocess.Popen[str] | subprocess.Popen[bytes]], plant: subprocess.Popen[str],
                samples: list[tuple[float, dict[str, float]]]) -> None:
    """Every process's CPU time, every CPU_SAMPLE_S, until the plant ends."""
    while plant.poll() is None:
        reading = {name: cpu_seconds(p.pid) for name, p in procs.items()}
        if plant.poll() is None:  # a plant gone mid-reading reads as nothing
            samples.append((time.monotonic(), reading))
        time.sleep(CPU_SAMPLE_S)


def steady_cpu(samples: list[tuple[float, dict[str, float]]], duration: float) -> dict[str, float]:
    """CPU % of a core per process over the run's steady part: from DURATION - 1.5 s before
    the last reading (the plant's clock started about DURATION s before its exit) to 0.5 s
    before it."""
    if len(samples) < 2:
        return {}
    end_t = samples[-1][0]
    window = [s for s in samples if end_t - duration + 1.5 <= s[0] <= end_t - 0.5] or samples
    (t0, first), (t1, last) = window[0], window[-1]
    if t1 <= t0:
        return {name: float("nan") for name in first}
    return {name: 100 * (last[name] - first[name]) / (t1 - t0) for name in first}


def worst_ratio(rms: dict[str, float], passive: dict[str, float]) -> float:
    """The smallest improvement over passive (%) relative to Table 5's (the tuner's rule)."""
    keys = ("SMA", "TD", "SD", "MGD")
    improvement = np.array([100 * (1 - rms[k] / passive[k]) for k in keys])
    return float(rule_score(improvement[None], "closest")[0])


def report(result: dict[str, object]) -> dict[str, object]:
    """Print one run's figures; returns the ones the summary needs."""
    bag = Path(str(result["bag"]))
    t = bag_timing(bag)
    plant = next((v for k, v in t.diagnostics.items() if k.endswith("timing (whole run)")), {})
    controller = next((v for k, v in t.diagnostics.items() if k.endswith(": commands")), {})
    road = next((v for k, v in t.diagnostics.items() if k.endswith(": preview")), {})
    cpu = dict(result["cpu"])  # type: ignore[call-overload]
    statuses = dict(result["statuses"])  # type: ignore[call-overload]
    title = (f"{result['model']}, " if result["model"] != "dva" else "") + (
        f"beside {result['load_text']}" if result["load"] else "quiet machine") + (
        "" if result["rt"] else ", normal scheduling (rt_priority 0)") + (
        f", hostile publisher ({' '.join(result['rogue']) or 'mixed'})" if result["rogue"] is not None else "") + (
        ", a Foxglove client connected" if result.get("viewer") is not None else "")
    print(f"\n== {title}: plant exit {result['plant_status']}, recorder exit {statuses['recorder']}, "
          f"{result['wall']:.1f} s wall, bag {bag}")
    if result.get("viewer") is not None:
        received, error = result["viewer"]  # type: ignore[misc]
        print(f"live view: a Foxglove client received {received}" + (f"; client error: {error}" if error else ""))
    print(f"{'':40}{'plant':>22}{'bag':>22}")
    print(f"{'real-time factor':40}{plant.get('real-time factor', '?'):>22}{t.real_time_factor:>22.5f}")
    print(f"{'fresh-command fraction':40}{plant.get('fresh-command fraction', '?'):>22}{t.fresh_fraction:>22.5f}")
    for label, key, values in (("command latency (us)", "command latency", t.latency_us),
                               ("period (us)", "period", t.period_us)):
        ours = " / ".join(plant.get(f"{key} {q} (us)", "?") for q in ("p50", "p99", "max"))
        bags = " / ".join(f"{v:.0f}" for v in values)
        print(f"{label + ' p50 / p99 / max':40}{ours:>22}{bags:>22}")
    for key in ("lateness p99 (us)", "late steps", "stalls", "fail-safe steps", "road holds", "refused commands"):
        print(f"{key:40}{plant.get(key, '?'):>22}")
    print(f"level: {plant.get('level', '?')} ({plant.get('message', '?')})")
    floor = [f for f in result.get("floor", (None, None)) if f is not None]  # type: ignore[union-attr]
    machine = float("nan")
    if floor:
        machine = sum(int(f["late_1ms"]) for f in floor) / sum(int(f["wakeups"]) for f in floor)
        print(f"the machine's timer floor (a bare 1 kHz sleep loop, {floor[0]['scheduling']}, "
              f"{floor[0]['wakeups'] / 1000:g} s before and after the run): wake-ups > 1 ms late "
              + " and ".join(f"{f['late_1ms']}" for f in floor) + f" of {floor[0]['wakeups']} each "
              f"({100 * machine:.2f} %), > 0.5 ms " + " and ".join(f"{f['late_0.5ms']}" for f in floor)
              + f"; the graph's steps not fresh: {100 * (1 - t.fresh_fraction):.2f} %")
    probed = int(plant.get("machine timer wake-ups probed", "0") or 0)
    in_run = int(plant.get("machine timer wake-ups > 1 ms late", "0") or 0) / probed if probed else float("nan")
    if probed:
        print(f"the machine's timer during the run (the plant's probe thread, timer_probe): {in_run * 100:.2f} % of "
              f"{probed} wake-ups > 1 ms late; the graph's steps not fresh {100 * (1 - t.fresh_fraction):.2f} %")
        machine = in_run  # the same minutes as the steps: the summary's figure
    published = {k.removeprefix("published "): v for d in (plant, controller, road) for k, v in d.items()
                 if k.startswith("published ")}
    print(f"{'topic':40}{'published':>22}{'recorded':>22}")
    lost = 0
    for topic, n in sorted(published.items()):
        print(f"{topic:40}{n:>22}{t.messages.get(topic, 0):>22}")
        lost += max(int(n) - t.messages.get(topic, 0), 0)
    verdict = "0 lost" if not lost else f"{lost} lost, " + (
        "reported (recorder exit 4)" if statuses["recorder"] == 4 else "SILENT")
    print(f"recording: {verdict}; the longest gap between two states arriving at the recorder: "
          f"{t.period_us[2] / 1000:.1f} ms")
    recording = next((v for k, v in t.diagnostics.items() if k.endswith(": recording")), {})
    if recording:
        print("recorder's time (s): " + ", ".join(f"{k} {recording.get(k, '?')}" for k in (
            "callbacks (s)", "flushes (s)", "disk writes (s)", "longest disk write (s)")))
    print("CPU % of a core over the run's steady part (all threads, /proc): "
          + ", ".join(f"{k} {v:.1f}" for k, v in cpu.items()) + f"; total {sum(cpu.values()):.1f} of 200")
    scored = score_bag(bag, float(result["segment"]))  # type: ignore[arg-type]
    online = scored.overall
    offline = dict(result["offline"])  # type: ignore[call-overload]
    if result["model"] == "full_car":  # the offline car's every corner against the bag's
        block = offline.get("controlled", offline["passive"])
        pairs = [(f"{c}.{k}", v) for c, row in block["corners"].items() for k, v in row.items()]
        worst = max((abs(scored.outputs.get(name, float("nan")) / v - 1) for name, v in pairs), default=float("nan"))
        print(f"RMS of the bag vs the offline car run (same seed, design, law): every corner's outputs within "
              f"{100 * worst:.3f} %")
        online = None
    elif online is not None:
        print("RMS of the bag vs the offline run (same seed, design, law): " + ", ".join(
            f"{k} {100 * (getattr(online, k) / offline[k] - 1):+.3f} %" for k in ("SMA", "TD", "SD", "MGD")))
    c_road = [seg for seg in dict(result["passive"]).get("segments", ()) if seg["road"] == "C"]  # type: ignore[call-overload]
    if online is not None and c_road and len(scored.segments) == 3:
        print("worst ratio to Table 5 on the drive's C segment (one 10 s road, against the offline passive run): "
              f"bag {worst_ratio(scored.segments[1][2].as_dict(), c_road[0]):.3f}, offline "
              f"{worst_ratio(dict(result['offline'])['segments'][1], c_road[0]):.3f}")  # type: ignore[call-overload]
    return {"load": result["load"], "model": result["model"], "factor": float(plant.get("real-time factor", "nan")),
            "fresh": float(plant.get("fresh-command fraction", "nan")), "machine_late": machine,
            "latency_p99": float(plant.get("command latency p99 (us)", "nan")), "lost": lost, "verdict": verdict,
            "plant_status": result["plant_status"], "recorder_status": statuses["recorder"],
            "cpu_total": sum(cpu.values()) if cpu else float("nan")}


def summary(rows: list[dict[str, object]]) -> None:
    print("\n== summary (per condition: runs; real-time factor min; fresh min-max; latency p99 max; runs that lost "
          "data: reported / silent)")
    for load, model in sorted({(int(r["load"]), str(r["model"])) for r in rows}):  # type: ignore[call-overload]
        these = [r for r in rows if r["load"] == load and r["model"] == model]
        fresh = [float(r["fresh"]) for r in these]  # type: ignore[arg-type]
        lossy = [r for r in these if r["lost"]]
        silent = [r for r in lossy if r["recorder_status"] != 4]
        print(f"load {load:2}, {model}: {len(these)} runs; factor >= {min(float(r['factor']) for r in these):.5f}; "  # type: ignore[arg-type]
              f"fresh {100 * min(fresh):.3f}-{100 * max(fresh):.3f} %; latency p99 <= "
              f"{max(float(r['latency_p99']) for r in these):.0f} us; lossy {len(lossy) - len(silent)} reported / "  # type: ignore[arg-type]
              f"{len(silent)} silent; plant exits {sorted({r['plant_status'] for r in these})}"  # type: ignore[type-var]
              f"; machine timer late > 1 ms {100 * max(float(r['machine_late']) for r in these):.2f} % at most"  # type: ignore[arg-type]
              f"; graph CPU {min(float(r['cpu_total']) for r in these):.1f}-"  # type: ignore[arg-type]
              f"{max(float(r['cpu_total']) for r in these):.1f} % of a core")  # type: ignore[arg-type]


def main() -> None:
    sys.stdout.reconfigure(line_buffering=True)  # type: ignore[attr-defined]
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0, help="s of sim time per run")
    p.add_argument("--runs", type=int, default=1, help="runs per condition")
    p.add_argument("--load", type=int, nargs="+", default=[0, 4, 8], metavar="N",
                   help="busy processes beside the graph, one condition each (0: quiet; default 0 4 8)")
    p.add_argument("--no-disk", action="store_true", help="no disk writer beside the busy processes")
    p.add_argument("--disk-rate", type=float, default=DISK_RATE, metavar="MBPS",
                   help=f"the disk writer's rate (default {DISK_RATE:g} MB/s; 0: flat out)")
    p.add_argument("--no-rt", action="store_true", help="plant and controller with rt_priority:=0")
    p.add_argument("--rogue", nargs="?", const="", default=None, metavar="'ARGS'",
                   help="also run benchmarks/rogue.py, with these arguments in one string "
                        "(--rogue='--kind name --rate 2000'; alone: its mixed 1 kHz commands)")
    p.add_argument("--foxglove", action="store_true",
                   help="the recorder serves the live view (-p foxglove:=PORT) to a client connected all run")
    p.add_argument("--keep", type=Path, default=None, metavar="DIR", help="keep the bags in DIR")
    p.add_argument("--controller", default="hybrid", metavar="LAW",
                   help="the controller's law (default hybrid; preview: the road node a look-ahead sensor too)")
    p.add_argument("--model", nargs="+", default=["dva"], choices=("dva", "traditional", "full_car"),
                   help="the plant's model; several alternate run by run in each condition (default dva)")
    p.add_argument("--floor", type=float, default=5.0, metavar="S",
                   help="s of the machine's timer-floor probe before and after each run (0: none; default 5)")
    p.add_argument("--plant-args", nargs=argparse.REMAINDER, default=[], help="extra plant --ros-args")
    args = p.parse_args()
    rogue = None if args.rogue is None else shlex.split(args.rogue)
    rows = []
    with tempfile.TemporaryDirectory(prefix="iwm_realtime_") as tmp:
        workdir = args.keep or Path(tmp)
        workdir.mkdir(parents=True, exist_ok=True)
        for load in args.load:
            for _ in range(args.runs):
                for model in args.model:
                    rows.append(report(run(args.duration, load, not args.no_disk, args.plant_args,
                                           workdir.resolve(), rt=not args.no_rt, rogue=rogue,
                                           disk_rate=args.disk_rate, foxglove=args.foxglove,
                                           controller=args.controller, floor_s=args.floor, model=model)))
    summary(rows)


if __name__ == "__main__":
    main()
