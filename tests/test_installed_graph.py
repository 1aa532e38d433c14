"""Smoke test of the installed executables, started as `ros2 run` would find them."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np

from iwm_bag.scoring import score_bag
from iwm_bag.timing import bag_timing
from iwm_runtime.environment import DDS_PROFILE, PROFILE_VARIABLE, graph_environment

TOP = Path(__file__).resolve().parents[1]
INSTALL = TOP / "ros2_ws" / "install"


def exe(package: str, name: str) -> str:
    path = INSTALL / package / "lib" / package / name
    assert path.is_file() and os.access(path, os.X_OK), path
    return str(path)


def test_graph_runs_in_realtime_records_and_scores(tmp_path: Path) -> None:
    """What must hold whatever the load: every step taken on the steady clock, no message lost
    without a word (recorded, or reported by the recorder's status, error and bag), the bag
    scored. The strict figures (nothing lost, fresh commands) are benchmarks/realtime.py's:
    on this 2-core VM the recorder lost messages in about 1 run of 10 of this test even with
    nothing else running (2026-12-16), always reported."""
    bag = tmp_path / "graph"
    env = graph_environment(40)
    common = ["--ros-args", "--log-level", "warn"]
    recorder_log = tmp_path / "recorder.log"
    with open(recorder_log, "w", encoding="utf-8") as log:
        procs = [
            subprocess.Popen([exe("iwm_bag", "recorder"), *common, "-p", f"output:={bag}"], env=env, stderr=log),
            subprocess.Popen([exe("iwm_road", "road_node"), *common, "-p", "road:=C"], env=env),
            subprocess.Popen([exe("iwm_controller", "controller_node"), *common], env=env),
        ]
        try:
            plant = subprocess.run([exe("iwm_plant", "plant_node"), "--ros-args",
                                    "-p", "duration:=3",  # an int where a double is declared
                                    "-p", "wait_subscribers:=1", "-p", "use_sim_time:=true",  # must not stall
                                    "-p", "mode:=realtime"], env=env, timeout=180, capture_output=True, text=True)
            assert plant.returncode == 0, plant.stderr
            assert "done: 3000 steps" in plant.stderr and "RMS SMA" in plant.stderr
            assert "fresh commands" in plant.stderr and "TimingReport(" not in plant.stderr  # a readable summary
            assert "XMLPARSER" not in plant.stdout + plant.stderr  # the project's DDS profile was found and loaded
        finally:
            # road and controller first, the recorder once they are gone: the controller's
            # final report (its published count, sent as it stops) is then in the bag. Stopped
            # together, the recorder sometimes closed first and kept the report of a second
            # before (2,467-2,492 of ~3,000 commands counted; 4 runs in 14 here, 2026-12-17)
            for p in procs[1:]:
                p.send_signal(signal.SIGINT)
            others = [p.wait(timeout=30) for p in procs[1:]]
            procs[0].send_signal(signal.SIGINT)
            statuses = [procs[0].wait(timeout=30), *others]
    assert statuses[1:] == [0, 0] and statuses[0] in (0, 4), statuses  # the recorder's 4: something missing
    score = score_bag(bag)
    timing = bag_timing(bag)
    plant_report = timing.diagnostics["/iwm_plant: timing (whole run)"]
    controller = timing.diagnostics["/iwm_controller: commands"]
    assert plant_report["steps"] == "3000" and plant_report["finished"] == "True"
    published = {t: int(plant_report[f"published {t}"]) for t in ("/iwm/state", "/iwm/outputs", "/iwm/applied")}
    published["/iwm/damper_command"] = int(controller["published /iwm/damper_command"])
    assert published["/iwm/state"] == 3000
    # a starved controller answers the newest state and skips the rest (its reader keeps 4),
    # so fewer than 3000 commands is allowed, not a loss
    assert published["/iwm/damper_command"] > 2400
    short = {t: (timing.messages.get(t, 0), n) for t, n in published.items() if timing.messages.get(t, 0) != n}
    if statuses[0] == 0:  # nothing lost
        assert not short and score.complete, short
    else:  # lost, and said: by the recorder (each topic, how many), in the bag, by score --strict
        errors = recorder_log.read_text(encoding="utf-8")
        assert short and not score.complete, (short, errors)
        for topic, (recorded, sent) in short.items():
            assert recorded < sent and f"{topic}: " in errors and f"{recorded} of {sent} published" in errors, errors
        strict = subprocess.run([exe("iwm_bag", "score"), str(bag), "--strict"], capture_output=True, text=True,
                                timeout=60)
        assert strict.returncode == 4 and "--strict" in strict.stderr, strict.stderr
    assert float(plant_report["real-time factor"]) > 0.99, plant_report  # the loop kept the steady clock
    assert timing.command_age_counts.get(0, 0) == 0  # step 0 applied a command too
    # a controller starved by the load may miss the 20 ms watchdog (the documented fail-safe,
    # measured 43 of 3000 steps beside 8 busy processes): what must hold is that every one is
    # counted, and the same in the plant's report and the bag's per-step record (when whole)
    if statuses[0] == 0:
        assert timing.fail_safe_steps == int(plant_report["fail-safe steps"]) < 300, plant_report
    assert score.overall is not None and 0.3 < score.overall.SMA < 3.0
    scored = subprocess.run([exe("iwm_bag", "score"), str(bag), "--segment", "1"], capture_output=True,
                            text=True, timeout=60)
    assert scored.returncode == 0 and "all" in scored.stdout


def test_lockstep_across_processes_records_everything_published(tmp_path: Path) -> None:
    """Lockstep runs in bursts faster than 1 kHz: the recorder must still lose nothing. The
    README's by-hand graph (the nodes' defaults: the paper's drive, the Table 3 design) gives
    what ``simulate --road drive --controller hybrid`` gives, to 1e-9."""
    bag = tmp_path / "lockstep"
    env = graph_environment(140)
    common = ["--ros-args", "--log-level", "warn"]
    procs = [
        subprocess.Popen([exe("iwm_plant", "plant_node"), *common, "-p", "mode:=lockstep", "-p", "duration:=2.1",
                          "-p", "wait_subscribers:=1"], env=env, stderr=subprocess.PIPE, text=True),
        subprocess.Popen([exe("iwm_controller", "controller_node"), *common], env=env),
        subprocess.Popen([exe("iwm_road", "road_node"), *common, "-p", "duration:=0.7"], env=env),
        subprocess.Popen([exe("iwm_bag", "recorder"), *common, "-p", f"output:={bag}"], env=env),
    ]
    try:
        _, err = procs[0].communicate(timeout=120)
        assert procs[0].returncode == 0, err
        time.sleep(1.5)  # the controller's next report
    finally:
        for p in procs[1:]:
            p.send_signal(signal.SIGINT)
        for p in procs[1:]:
            assert p.wait(timeout=30) == 0
    timing = bag_timing(bag)
    plant = timing.diagnostics["/iwm_plant: timing (whole run)"]
    controller = timing.diagnostics["/iwm_controller: commands"]
    for topic in ("/iwm/state", "/iwm/outputs", "/clock"):
        assert timing.messages[topic] == int(plant[f"published {topic}"]), (topic, timing.messages, plant)
    # every command recorded; one per state, and one more per state re-offered (an answer
    # overdue by 50 ms of wall time, as a loaded machine makes them) that was answered again
    commands, reoffers = timing.messages["/iwm/damper_command"], int(plant["state re-offers"])
    assert commands == int(controller["published /iwm/damper_command"])
    assert 2100 <= commands <= 2100 + reoffers, (commands, reoffers)
    score = score_bag(bag)
    assert score.complete and score.overall is not None
    offline = subprocess.run([exe("iwm_core", "simulate"), "--road", "drive", "--duration", "0.7", "--controller",
                              "hybrid", "--json"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert offline.returncode == 0, offline.stderr
    simulated = json.loads(offline.stdout)
    assert simulated["design"] == "table3" and score.run is not None
    assert score.run.configuration("iwm_plant")["design"] == "table3"
    np.testing.assert_allclose(score.overall.as_array(), [simulated[k] for k in ("SMA", "TD", "SD", "MGD")],
                               rtol=1e-9)


def test_the_dds_profile_the_nodes_are_given_exists() -> None:
    assert DDS_PROFILE.is_file(), DDS_PROFILE
    assert "leaseDuration" in DDS_PROFILE.read_text()
    env = graph_environment(41, base={})
    assert Path(env[PROFILE_VARIABLE]).is_file()


def test_bad_node_parameters_give_one_line_and_status_2() -> None:
    for args, field in ((["-p", "speed_kmh:=-5.0"], "speed_kmh"), (["-p", "mode:=fast"], "mode"),
                        (["-p", "duration:=abc"], "duration"), (["-p", "wait_subscribers:=0x10"], "decimal")):
        result = subprocess.run([exe("iwm_plant", "plant_node"), "--ros-args", *args], capture_output=True,
                                text=True, timeout=60)
        assert result.returncode == 2, result.stderr
        errors = [line for line in result.stderr.splitlines() if "error" in line]
        assert len(errors) == 1 and field in errors[0] and "Traceback" not in result.stderr
    result = subprocess.run([exe("iwm_road", "road_node"), "--ros-args", "-p", "road:=Z"], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 2 and "road" in result.stderr and "Traceback" not in result.stderr
