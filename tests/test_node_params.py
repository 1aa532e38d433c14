"""Run-time parameters through the parameter service, and the start-up rules every node keeps."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from iwm_controller.controller_node import CHANGE_PERIOD, ControllerNode
from iwm_plant.loop import spin_plant
from iwm_plant.plant_node import PlantNode
from iwm_road.road_node import RoadNode
from iwm_runtime.environment import graph_environment

from .test_graph import _offline_rms
from .test_installed_graph import exe


def _set(executor: EventsExecutor, client: AsyncParameterClient, *params: Parameter) -> list[object]:
    assert client.wait_for_services(timeout_sec=10.0)
    future = client.set_parameters(list(params))
    end = time.monotonic() + 10.0
    while not future.done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)
    assert future.done()
    return list(future.result().results)  # type: ignore[union-attr]


def test_controller_law_and_gains_change_at_the_next_step_and_bad_values_are_refused(context: Context,
                                                                                      tmp_path: Path) -> None:
    from iwm_bag.recorder_node import RecorderNode

    executor = EventsExecutor(context=context)
    road = RoadNode(context=context, parameter_overrides=[Parameter("road", value="C"),
                                                          Parameter("duration", value=2.0)])
    plant = PlantNode(context=context, parameter_overrides=[Parameter("mode", value="lockstep"),
                                                            Parameter("duration", value=2.0),
                                                            Parameter("wait_subscribers", value=1)])
    controller = ControllerNode(context=context)
    tool = rclpy.create_node("param_tool", context=context)
    client = AsyncParameterClient(tool, "/iwm_controller")
    recorder = RecorderNode(context=context, parameter_overrides=[Parameter("output", value=str(tmp_path / "p"))])
    for n in (road, plant, controller, tool, recorder):
        executor.add_node(n)
    try:
        spin_plant(executor, plant, stop=lambda: plant.plant.steps >= 200)
        assert not np.allclose(plant.command, plant.passive)  # the hybrid law is working
        bad = _set(executor, client, Parameter("c_sky1", value=-5.0))
        assert not bad[0].successful and "c_sky1" in bad[0].reason  # type: ignore[attr-defined]
        bad = _set(executor, client, Parameter("controller", value="fuzzy"))
        assert not bad[0].successful and "must be one of" in bad[0].reason  # type: ignore[attr-defined]
        assert controller.cfg.controller == "hybrid" and controller.changes == 0  # old values kept
        ok = _set(executor, client, Parameter("controller", value="passive"))
        assert ok[0].successful  # type: ignore[attr-defined]
        step = plant.plant.steps
        spin_plant(executor, plant, stop=lambda: plant.plant.steps >= step + 1)
        np.testing.assert_array_equal(plant.command, plant.passive)  # the very next command
        assert controller.changes == 1
        # one request of two parameters is one change; an integer is taken for a double gain (a
        # CHANGE_PERIOD after the change before: sooner, it would wait for that, as in a burst)
        wait_until = time.monotonic() + CHANGE_PERIOD
        spin_plant(executor, plant, stop=lambda: time.monotonic() > wait_until)
        _set(executor, client, Parameter("controller", value="skyhook"), Parameter("c_sky1", value=9000))
        step = plant.plant.steps
        spin_plant(executor, plant, stop=lambda: plant.plant.steps >= step + 1)
        assert controller.gain_values.c_sky1 == 9000.0 and controller.cfg.controller == "skyhook"
        assert controller.changes == 2
        # a burst of requests (as many as the parameter service queues: 10, rclpy's default;
        # DDS drops the rest) is taken as the changes between two states, not one by one
        began = time.monotonic()
        futures = [client.set_parameters([Parameter("c_sky2", value=float(100 + i))]) for i in range(10)]
        end = time.monotonic() + 30.0
        while not all(f.done() for f in futures) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.001)
        took, done = time.monotonic() - began, time.monotonic() + 2 * CHANGE_PERIOD
        spin_plant(executor, plant, stop=lambda: plant.plant.steps >= step + 50 and time.monotonic() > done)
        while controller.gain_values.c_sky2 != 109.0 and time.monotonic() < done + 5.0:  # the plant may be done
            executor.spin_once(timeout_sec=0.01)
        assert all(f.done() for f in futures), sum(f.done() for f in futures)
        assert controller.gain_values.c_sky2 == 109.0  # the last value wins
        # coalesced: one change at most each CHANGE_PERIOD (and the one after the burst), not one a request
        assert controller.changes - 2 <= 2 + took / CHANGE_PERIOD and not plant.lost, (controller.changes, took)
        # the values in force set again are no change: no log, no iwm/config, no law rebuilt
        changes, again = controller.changes, time.monotonic() + 3 * CHANGE_PERIOD
        assert _set(executor, client, Parameter("c_sky2", value=109.0))[0].successful  # type: ignore[attr-defined]
        while time.monotonic() < again:
            executor.spin_once(timeout_sec=0.01)
        assert controller.changes == changes
        # one request is applied whole or not at all: a bad value refuses its good neighbour too
        c_sp = controller.get_parameter("c_sp").value
        mixed = _set(executor, client, Parameter("c_sp", value=1000.0), Parameter("c_dp", value=float("nan")))
        assert [r.successful for r in mixed] == [False, False]  # type: ignore[attr-defined]
        assert "c_dp" in mixed[0].reason and "refused together" in mixed[0].reason  # type: ignore[attr-defined]
        assert controller.get_parameter("c_sp").value == c_sp != 1000.0
        end = time.monotonic() + 5.0
        while recorder.counts["/parameter_events"] < 3 and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        assert recorder.counts["/parameter_events"] >= 3  # the bag shows when the law and gains changed
    finally:
        recorder.close()
        for n in (road, plant, controller, tool, recorder):
            n.destroy_node()
        executor.shutdown()
    from iwm_bag.decode import read_bag

    run = read_bag(tmp_path / "p")
    latest = run.configuration("iwm_controller")  # the configuration in force, not one change behind
    assert latest["law.in_force"] == "skyhook" and float(latest["gains.c_sky1"]) == 9000.0
    assert float(latest["gains.c_sky2"]) == 109.0
    assert [law for _, law in run.law_stretches] == ["hybrid", "passive", "skyhook"]


def test_plant_command_timeout_is_a_run_time_parameter(context: Context) -> None:
    plant = PlantNode(context=context)
    try:
        result = plant.set_parameters([Parameter("command_timeout", value=0.005)])[0]
        assert result.successful and plant.policy.config.command_timeout_steps == 5
        refused = plant.set_parameters([Parameter("command_timeout", value=50.0)])[0]
        assert not refused.successful and plant.policy.config.command_timeout_steps == 5
        read_only = plant.set_parameters([Parameter("dt", value=0.002)])[0]
        assert not read_only.successful
    finally:
        plant.destroy_node()


def test_a_law_of_the_other_actuation_is_refused_at_run_time(context: Context) -> None:
    for start, other, kind in (("hybrid", "hybrid-ideal", "force"), ("hybrid-ideal", "clipped-optimal", "semi-active")):
        controller = ControllerNode(context=context, parameter_overrides=[Parameter("controller", value=start)])
        try:
            refused = controller.set_parameters([Parameter("controller", value=other)])[0]
            assert not refused.successful and f"commands {kind} slots" in refused.reason, refused.reason
            assert controller.get_parameter("controller").value == start
            same_kind = "skyhook" if start == "hybrid" else "passive"
            assert controller.set_parameters([Parameter("controller", value=same_kind)])[0].successful
        finally:
            controller.destroy_node()


def test_a_second_plant_against_a_running_road_node_gets_its_road_from_the_start(context: Context) -> None:
    duration = 0.6
    executor = EventsExecutor(context=context)
    road = RoadNode(context=context, parameter_overrides=[Parameter("road", value="C"),
                                                          Parameter("duration", value=duration),
                                                          Parameter("seed", value=3)])
    controller = ControllerNode(context=context)
    executor.add_node(road)
    executor.add_node(controller)
    try:
        for _ in range(2):  # the second plant starts after the first ran to its end
            plant = PlantNode(context=context, parameter_overrides=[Parameter("mode", value="lockstep"),
                                                                    Parameter("duration", value=duration)])
            executor.add_node(plant)
            end = time.monotonic() + 60.0
            spin_plant(executor, plant, stop=lambda: time.monotonic() > end)  # noqa: B023
            assert plant.finished and plant.failed is None
            np.testing.assert_allclose(plant.rms.value().as_array(), _offline_rms("hybrid", duration), rtol=1e-12)
            executor.remove_node(plant)
            plant.destroy_node()
    finally:
        road.destroy_node()
        controller.destroy_node()
        executor.shutdown()


NODES = [("iwm_plant", "plant_node"), ("iwm_road", "road_node"), ("iwm_controller", "controller_node"),
         ("iwm_bag", "recorder")]


@pytest.mark.parametrize(("package", "name"), NODES)
def test_help_prints_the_parameters_and_touches_nothing(package: str, name: str, tmp_path: Path) -> None:
    result = subprocess.run([exe(package, name), "--help"], capture_output=True, text=True, timeout=60,
                            cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "usage:" in result.stdout and "parameters" in result.stdout
    assert "starting (pid" not in result.stdout  # the help alone
    assert list(tmp_path.iterdir()) == []  # no bag, no log, nothing


@pytest.mark.parametrize(("package", "name", "args", "up"), [
    ("iwm_controller", "controller_node", [], "waiting for states on /fl/iwm/state from /fl/iwm_plant"),
    ("iwm_bag", "recorder", ["-p", "output:=bag"], "recording 10 topics to"),
])
def test_a_restarted_node_says_at_once_it_is_starting_then_what_it_waits_for(
        package: str, name: str, args: list[str], up: str, tmp_path: Path) -> None:
    # a node's modules took 13-23 s to load beside a loaded machine: it says it is starting before
    # them (stdout: a refused start stays one line on stderr), then, once made, what it waits for
    node = subprocess.Popen([exe(package, name), "--ros-args", "-r", "__ns:=/fl", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=graph_environment(32))
    assert node.stdout is not None and node.stderr is not None
    first = node.stdout.readline()
    said = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = node.stderr.readline()
        said.append(line)
        if not line or up in line:
            break
    node.send_signal(signal.SIGINT)
    node.communicate(timeout=30)
    assert first == f"{name}: starting (pid {node.pid})\n"
    assert up in said[-1], said


@pytest.mark.parametrize(("package", "name", "args", "expected"), [
    ("iwm_plant", "plant_node", ["-p", "durration:=5.0"], "did you mean duration"),
    ("iwm_road", "road_node", ["-p", "sed:=4"], "did you mean seed"),
    ("iwm_controller", "controller_node", ["-p", "c_skyy1:=100.0"], "did you mean c_sky1"),
    ("iwm_bag", "recorder", ["-p", "outptu:=x.mcap"], "did you mean output"),
    ("iwm_plant", "plant_node", ["--params-file", "no/such/file.yaml"], "does not exist"),
    ("iwm_road", "road_node", ["--params-file", "."], "not a regular file"),
    ("iwm_controller", "controller_node", ["-p", "gains_file:=no/such/gains.yaml"], "gains.yaml"),
    ("iwm_plant", "plant_node", ["-p", "params_file:=no/such/params.yaml"], "params.yaml"),
    ("iwm_road", "road_node", ["-p", "duration:=100000.0"], "road samples"),
    ("iwm_bag", "recorder", ["-p", "output:=''"], "output = '': empty"),
    ("iwm_bag", "recorder", ["-p", "output:=/proc/no/such/bag"], "'/proc/no/such/bag': cannot make the folder"),
    ("iwm_plant", "plant_node", ["-p", "timer_probe:=2.0"], "timer_probe"),
])
def test_start_up_errors_are_one_line_and_status_2_from_any_directory(package: str, name: str, args: list[str],
                                                                       expected: str, tmp_path: Path) -> None:
    env = graph_environment(30)
    result = subprocess.run([exe(package, name), "--ros-args", *args], capture_output=True, text=True, timeout=60,
                            cwd=tmp_path, env=env)
    assert result.returncode == 2, result.stderr
    errors = [line for line in result.stderr.splitlines() if "error" in line.lower()]
    assert len(errors) == 1 and expected in errors[0], result.stderr
    assert "Traceback" not in result.stderr


def test_a_node_started_with_the_graphs_shared_params_file_ignores_the_others_parameters(tmp_path: Path) -> None:
    shared = tmp_path / "graph.yaml"
    shared.write_text("/**:\n  ros__parameters:\n    duration: 2.0\n    road: C\n    c_sky1: 3000\n")
    node = subprocess.Popen([exe("iwm_controller", "controller_node"), "--ros-args", "--params-file", str(shared)],
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=graph_environment(31))
    assert node.stderr is not None
    seen = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = node.stderr.readline()
        seen.append(line)
        if not line or "ignoring" in line:
            break
    node.send_signal(signal.SIGINT)
    rest = node.communicate(timeout=30)[1]
    text = "".join(seen) + rest
    assert node.returncode == 0, text
    assert "ignoring duration, road: parameters of other nodes of the graph" in text, text
    assert "unknown parameter" not in text


def test_the_design_by_name_is_the_shipped_design_file() -> None:
    from iwm_core.errors import ConfigError
    from iwm_core.sim.scenario import design_values, node_plant_config
    from iwm_core.yaml_files import CONFIG_DIR

    by_name = node_plant_config("dva", "", 60.0, True, design="table3")
    by_file = node_plant_config("dva", str(CONFIG_DIR / "paper_table3.yaml"), 60.0, True)
    assert design_values(by_name) == design_values(by_file)
    assert design_values(by_name) == design_values(node_plant_config("dva", "", 60.0, True))  # the default
    assert design_values(by_name) != design_values(node_plant_config("dva", "", 60.0, True, design="table1"))
    with pytest.raises(ConfigError, match="Table 3 optimum is of the dva model"):
        node_plant_config("traditional", "", 60.0, True, design="table3")
