"""Bags as the analysis workflow: self-describing recordings, replay, comparison, recovery."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from iwm_bag.cli import score as score_cli
from iwm_bag.decode import read_bag
from iwm_bag.read import bag_channels, iter_messages
from iwm_bag.recorder_node import RecorderNode
from iwm_bag.recovery import recover
from iwm_bag.replay_node import ReplayNode, parse_options
from iwm_bag.scoring import score_bag
from iwm_bag.write import bag_file
from iwm_controller.controller_node import ControllerNode
from iwm_core.cli import simulate as simulate_cli
from iwm_core.control.gains import load_gains, make_control
from iwm_core.control.laws import command_coefficients
from iwm_core.errors import ConfigError
from iwm_core.physics.plant import KernelArrays
from iwm_core.sim.scenario import node_plant_config
from iwm_runtime.environment import graph_environment
from iwm_runtime.spin import StopRequest

from .test_graph import _graph, run_plant, spin_until
from .test_installed_graph import exe

DURATION = 1.0  # s of sim time per recorded run


def _record(context: Context, folder: Path, law: str, duration: float = DURATION,
            recorder_params: tuple[Parameter, ...] = ()) -> Path:
    """A lockstep graph run with ``law``, recorded into the bag ``folder``."""
    lockstep = [Parameter("mode", value="lockstep"), Parameter("wait_subscribers", value=1)]
    executor, plant, nodes = _graph(context, lockstep, law, duration)
    recorder = RecorderNode(context=context, parameter_overrides=[Parameter("output", value=str(folder)),
                                                                  Parameter("flush_period", value=0.05),
                                                                  *recorder_params])
    executor.add_node(recorder)
    try:
        run_plant(executor, plant, timeout=60.0)
        assert plant.finished and plant.failed is None
        spin_until(executor, lambda: recorder.counts["/iwm/applied"] >= plant.counts.published["/iwm/applied"],
                   timeout=5.0)
        spin_until(executor, lambda: False, timeout=0.2)  # the final report
        recorder.close()
    finally:
        for n in [*nodes, recorder]:
            n.destroy_node()
        executor.shutdown()
    return folder


@pytest.fixture(scope="module")
def hybrid_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    import rclpy

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        return _record(ctx, tmp_path_factory.mktemp("bags") / "hybrid", "hybrid")
    finally:
        rclpy.try_shutdown(context=ctx)


def _commands(bag: Path) -> dict[int, tuple[float, ...]]:
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    found = {}
    for item in iter_messages(bag):
        if isinstance(item, tuple) and item[0] == "/iwm/damper_command":
            msg = typestore.deserialize_cdr(item[2].data, item[1])
            found[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = tuple(msg.effort)
    return found


def _states(bag: Path) -> dict[int, tuple[np.ndarray, np.ndarray, float]]:
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    found = {}
    for item in iter_messages(bag):
        if isinstance(item, tuple) and item[0] == "/iwm/state":
            msg = typestore.deserialize_cdr(item[2].data, item[1])
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            found[stamp] = (np.array(msg.position[:-1]), np.array(msg.velocity[:-1]), float(msg.position[-1]))
    return found


def test_a_bag_says_what_was_run_and_what_the_dampers_did(hybrid_bag: Path) -> None:
    from rosbags.rosbag2 import Reader

    run = read_bag(hybrid_bag)
    # every node's configuration, on the latched topic and as MCAP metadata
    assert {"/iwm_plant", "/iwm_controller", "/iwm_road", "/iwm_recorder"} <= set(run.configurations)
    assert run.configuration("iwm_road")["road"] == "C" and run.configuration("iwm_road")["seed"] == "3"
    assert run.configuration("iwm_controller")["law.in_force"] == "hybrid"
    assert float(run.configuration("iwm_plant")["design.k_s"]) == 23192.0  # the default design, Table 3
    # the plant's per-step record: coefficients in their ranges, forces = clip(c v, f_max)
    assert run.dampers == ("suspension", "absorber") and run.coefficients.shape == (1000, 2)
    limits = node_plant_config("dva", "", 60.0, True).damper_limits
    assert np.all(run.coefficients >= np.array(limits.c_min)) and np.all(run.coefficients <= np.array(limits.c_max))
    np.testing.assert_allclose(run.damper_forces, np.clip(run.coefficients * run.damper_velocities,
                                                          -np.array(limits.f_max), np.array(limits.f_max)))
    assert np.all(run.command_age == 1) and not run.fail_safe.any() and np.all(run.lateness == 0.0)  # lockstep
    # rosbag2 layout: metadata.yaml, counts, offered QoS (the road preview latched)
    with Reader(hybrid_bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}  # type: ignore[union-attr]
    # a batch of record_every = 10 steps a message, a point a step
    assert counts["/iwm/outputs"] == counts["/iwm/applied"] == 100 and counts == run.messages
    assert run.t.size == run.applied_t.size == 1000 and np.allclose(np.diff(run.t), 0.001)
    assert qos["/iwm/road_preview"][0].durability.name == "TRANSIENT_LOCAL"
    # DDS discovery does not carry history and depth: rosbag2 records them as unknown / 0 too
    assert qos["/iwm/state"][0].reliability.name == "RELIABLE" and qos["/iwm/state"][0].durability.name == "VOLATILE"
    assert "durability: transient_local" in bag_channels(hybrid_bag)["/iwm/config"][1]  # in the MCAP channel too


def test_log_time_is_the_recorders_clock_wall_or_sim(context: Context, hybrid_bag: Path, tmp_path: Path) -> None:
    wall = read_bag(hybrid_bag).arrivals["iwm/outputs"][:, 1]
    assert abs(wall[0] * 1e-9 - time.time()) < 3600  # wall time
    sim = _record(context, tmp_path / "sim", "hybrid", 0.5, (Parameter("use_sim_time", value=True),))
    arrivals = read_bag(sim).arrivals["iwm/outputs"]
    # under use_sim_time the log time is the plant's /clock (100 Hz): within 10 ms of the stamp
    gap_ns = np.abs(arrivals[:, 1] - arrivals[:, 0])
    assert np.all(gap_ns <= 10_000_000 + 1), gap_ns.max()


def _rerun(context: Context, bag: Path, out: Path, gains: dict[str, float], **controller_params: Any) -> ReplayNode:
    """Replay ``bag``'s states into a fresh controller with ``gains`` (the hybrid law unless
    ``controller_params`` say otherwise, e.g. a full car's), recording into ``out``."""
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=context)
    values = {"controller": "hybrid", **controller_params, **gains}
    controller = ControllerNode(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    recorder = RecorderNode(context=context, parameter_overrides=[Parameter("output", value=str(out)),
                                                                  Parameter("flush_period", value=0.05)])
    options = parse_options(["replay", str(bag), "--topics", "/iwm/state", "--answers", "/iwm/damper_command",
                             "--rate", "0", "--wait-subscribers", "2", "--settle", "0.5"])
    replay = ReplayNode(options, context=context)
    for n in (controller, recorder, replay):
        executor.add_node(n)
    try:
        assert replay.wait_for_subscribers(executor)
        replay.replay(executor, StopRequest())
        assert replay.failed is None
        spin_until(executor, lambda: recorder.counts["/iwm/damper_command"] >= replay.published["/iwm/state"],
                   timeout=5.0)
        recorder.close()
    finally:
        for n in (controller, recorder, replay):
            n.destroy_node()
        executor.shutdown()
    return replay


def test_replayed_states_into_a_fresh_controller_give_the_recorded_commands(context: Context, hybrid_bag: Path,
                                                                             tmp_path: Path) -> None:
    original = _commands(hybrid_bag)
    shipped = load_gains()
    replay = _rerun(context, hybrid_bag, tmp_path / "same", {})
    recorded_states = read_bag(hybrid_bag).messages["/iwm/state"]
    assert replay.published["/iwm/state"] == recorded_states == replay.answers
    again = _commands(tmp_path / "same")
    assert len(original) == 1000 and again == original  # step by step, bit for bit
    # other gains: the commands differ, exactly as the law computes them from the recorded states
    other = {"c_sky1": 2 * shipped.c_sky1 + 500.0, "c_grd": 0.5 * shipped.c_grd}
    _rerun(context, hybrid_bag, tmp_path / "other", other)
    changed = _commands(tmp_path / "other")
    config = node_plant_config("dva", "", 60.0, True)
    arrays = KernelArrays.from_config(config)
    from dataclasses import replace

    control = make_control("hybrid", replace(shipped, **other), config)
    gains = np.array(control.gains)
    out = np.zeros(2)
    states = _states(hybrid_bag)
    differ = 0
    for stamp, (x, v, z) in states.items():
        command_coefficients(control.law, gains, x, v, z if np.isfinite(z) else 0.0, arrays.idx, arrays.passive,
                             arrays.c_min, arrays.c_max, out)
        assert changed[stamp] == tuple(out), stamp
        differ += changed[stamp] != original[stamp]
    assert differ > 100


def test_score_of_passive_and_hybrid_bags_equals_simulate(context: Context, hybrid_bag: Path, tmp_path: Path,
                                                          capfd: pytest.CaptureFixture[str]) -> None:
    passive = _record(context, tmp_path / "passive", "passive")
    assert score_cli.main([str(passive), str(hybrid_bag), "--json", "--segment", "0.5"]) == 0
    scored = json.loads(capfd.readouterr().out)
    assert simulate_cli.main(["--road", "C", "--duration", str(DURATION), "--seed", "3", "--controller", "hybrid",
                              "--json"]) == 0
    offline = json.loads(capfd.readouterr().out)
    improvement = scored["bags"][1]["improvement_percent"]["all"]
    for key in ("SMA", "TD", "SD", "MGD"):
        assert improvement[key] == pytest.approx(offline["improvement_percent"][key], abs=1e-9), key
    assert scored["bags"][0]["ran"]["law"] == "passive" and scored["bags"][1]["ran"]["law"] == "hybrid"
    assert len(scored["bags"][1]["improvement_percent"]) == 3  # all and two segments
    # the Markdown table and the plots
    assert score_cli.main([str(passive), str(hybrid_bag), "--markdown", "--plot", str(tmp_path / "plots"),
                           "--timing"]) == 0
    text = capfd.readouterr().out
    assert "| segment | SMA m/s^2 |" in text and "improvement against passive" in text
    assert "command age (steps: count) 1: 1000" in text
    for name in ("time_series.png", "psd.png", "timing.png", "passive.csv", "hybrid.csv"):
        assert (tmp_path / "plots" / name).stat().st_size > 1000, name
    header = (tmp_path / "plots" / "hybrid.csv").read_text().splitlines()[0]
    assert header.startswith("t_s,SMA_m_per_s2,TD_m,SD_m,MGD_m,c_suspension_Ns_per_m")


def _rewrite_with_rosbags(bag: Path, other: Path, change: Any = None, rename: dict[str, str] | None = None,
                          until_ns: int | None = None) -> Path:
    """The bag's messages again, through rosbags' own rosbag2 writer (no MCAP metadata
    records); ``change(topic, msg, msgtype)`` may replace a message (deserialised with rosbags'
    Jazzy typestore) before it is written, ``rename`` gives topics other names, ``until_ns``
    keeps only what was logged before it (a file whose end never reached the disk)."""
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import StoragePlugin
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    channels = bag_channels(bag)
    with Writer(other, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {t: writer.add_connection((rename or {}).get(t, t), msgtype, typestore=typestore)
                       for t, (msgtype, _) in channels.items()}
        for item in iter_messages(bag):
            if not isinstance(item, tuple) or (until_ns is not None and item[2].log_time >= until_ns):
                continue
            data, msgtype = item[2].data, channels[item[0]][0]
            if change is not None:
                changed = change(item[0], typestore.deserialize_cdr(data, msgtype))
                data = data if changed is None else typestore.serialize_cdr(changed, msgtype)
            writer.write(connections[item[0]], item[2].log_time, data)
    return other


def test_a_bag_of_the_older_graph_a_joint_state_a_step_reads_the_same(hybrid_bag: Path, tmp_path: Path) -> None:
    # before the batches (trajectory_msgs/JointTrajectory, a point a step) each step was a
    # sensor_msgs/JointState of its own: such a bag still reads, step for step
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import StoragePlugin
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    JointState, Time = typestore.types["sensor_msgs/msg/JointState"], typestore.types["builtin_interfaces/msg/Time"]
    Header = typestore.types["std_msgs/msg/Header"]
    channels = bag_channels(hybrid_bag)
    older = tmp_path / "older"
    with Writer(older, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        kinds = {t: "sensor_msgs/msg/JointState" if t in ("/iwm/outputs", "/iwm/applied") else m
                 for t, (m, _) in channels.items()}
        connections = {t: writer.add_connection(t, m, typestore=typestore) for t, m in kinds.items()}
        for item in iter_messages(hybrid_bag):
            if not isinstance(item, tuple):
                continue
            topic, record = item[0], item[2]
            if kinds[topic] == channels[topic][0]:
                writer.write(connections[topic], record.log_time, record.data)
                continue
            batch = typestore.deserialize_cdr(record.data, channels[topic][0])
            start = batch.header.stamp.sec * 10**9 + batch.header.stamp.nanosec
            for p in batch.points:
                stamp = start + p.time_from_start.sec * 10**9 + p.time_from_start.nanosec
                step = JointState(header=Header(stamp=Time(sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id=""),
                                  name=list(batch.joint_names), position=p.positions, velocity=p.velocities,
                                  effort=p.effort)
                writer.write(connections[topic], record.log_time, typestore.serialize_cdr(step, kinds[topic]))
    mine, theirs = read_bag(hybrid_bag), read_bag(older)
    assert theirs.messages["/iwm/outputs"] == 1000 and mine.messages["/iwm/outputs"] == 100
    for name in ("t", "outputs", "applied_t", "coefficients", "damper_velocities", "damper_forces", "command_age",
                 "fail_safe", "lateness"):
        np.testing.assert_array_equal(getattr(theirs, name), getattr(mine, name), err_msg=name)
    assert score_bag(older, 0.5).overall == score_bag(hybrid_bag, 0.5).overall


def test_a_bag_written_by_rosbags_own_writer_scores_the_same(hybrid_bag: Path, tmp_path: Path) -> None:
    other = _rewrite_with_rosbags(hybrid_bag, tmp_path / "by_rosbags")
    mine, theirs = score_bag(hybrid_bag, 0.5), score_bag(other, 0.5)
    assert mine.overall == theirs.overall and mine.segments == theirs.segments and mine.messages == theirs.messages
    assert theirs.complete and theirs.mean_coefficients == mine.mean_coefficients


def test_a_rogues_states_and_commands_in_the_bag_are_not_timed_as_the_loops(hybrid_bag: Path, tmp_path: Path) -> None:
    # all traffic is recorded, a rogue's too: states stamped a step ahead of the plant's and
    # arriving first, answered at once under its own name. Timed as the loop's, they made a
    # quiet run read factor 1.17 and latency p99 3 s; a plant state lost behind a rogue's copy
    # of its stamp went unsaid. The timing and the step grid are the plant's and its
    # controller's, told apart by the frame id
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import StoragePlugin
    from rosbags.typesys import Stores, get_typestore

    from iwm_bag.timing import bag_timing

    typestore = get_typestore(Stores.ROS2_JAZZY)
    channels = bag_channels(hybrid_bag)
    lost = 500_000_000  # the plant's state of t = 0.5 s is not in either bag
    command_type = channels["/iwm/damper_command"][0]
    template = next(typestore.deserialize_cdr(item[2].data, command_type) for item in iter_messages(hybrid_bag)
                    if isinstance(item, tuple) and item[0] == "/iwm/damper_command")
    template.header.frame_id, template.effort = "/rogue", np.array([6000.0, 4000.0])

    def write(other: Path, rogue: bool) -> Path:
        with Writer(other, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            connections = {t: writer.add_connection(t, m, typestore=typestore) for t, (m, _) in channels.items()}
            for item in iter_messages(hybrid_bag):
                if not isinstance(item, tuple):
                    continue
                topic, msgtype, record = item
                if topic == "/iwm/state":
                    msg = typestore.deserialize_cdr(record.data, msgtype)
                    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                    if rogue:  # the next step's state, before this one arrives, and its answer
                        ahead = stamp + 1_000_000
                        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ahead, 1_000_000_000)
                        msg.header.frame_id = "/rogue"
                        writer.write(connections[topic], record.log_time - 2_000,
                                     typestore.serialize_cdr(msg, msgtype))
                        template.header.stamp.sec, template.header.stamp.nanosec = msg.header.stamp.sec, \
                            msg.header.stamp.nanosec
                        writer.write(connections["/iwm/damper_command"], record.log_time - 1_000,
                                     typestore.serialize_cdr(template, command_type))
                    if stamp == lost:
                        continue
                writer.write(connections[topic], record.log_time, record.data)
        return other

    clean, hostile = write(tmp_path / "clean", False), write(tmp_path / "hostile", True)
    assert read_bag(hostile).messages["/iwm/state"] == 2 * read_bag(clean).messages["/iwm/state"] + 1
    mine, theirs = bag_timing(clean), bag_timing(hostile)
    for name in ("real_time_factor", "period_us", "latency_us", "answered_before_next"):
        assert getattr(theirs, name) == getattr(mine, name), name
    assert "1 of 1000 steps missing (the first at t = 0.500 s)" in read_bag(hostile).missing["/iwm/state"]
    assert read_bag(hostile).missing == read_bag(clean).missing


def test_remapped_streams_are_found_by_the_recorders_own_record(hybrid_bag: Path, tmp_path: Path) -> None:
    # every node of the graph and the recorder remapped alike: the bag names the streams
    # /car/outs and /car/cmd, and says so in its "topics" record, which score reads
    import rclpy

    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args", "-r", "iwm/outputs:=/car/outs", "-r", "iwm/damper_command:=/car/cmd"])
    try:
        bag = _record(ctx, tmp_path / "remapped", "hybrid")
    finally:
        rclpy.try_shutdown(context=ctx)
    channels = bag_channels(bag)
    assert {"/car/outs", "/car/cmd"} <= set(channels) and "/iwm/outputs" not in channels
    plain, remapped = score_bag(hybrid_bag, 0.5), score_bag(bag, 0.5)
    assert plain.overall is not None and remapped.overall is not None
    assert remapped.complete and remapped.messages["/car/outs"] == plain.messages["/iwm/outputs"]
    np.testing.assert_allclose(remapped.overall.as_array(), plain.overall.as_array(), rtol=1e-12)
    assert remapped.mean_coefficients == pytest.approx(plain.mean_coefficients, rel=1e-12)


def test_score_topic_names_a_stream_a_foreign_bag_recorded_under_another_name(
        hybrid_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    other = _rewrite_with_rosbags(hybrid_bag, tmp_path / "foreign", rename={"/iwm/outputs": "/car/outs"})
    assert score_cli.main([str(other)]) == 2
    assert "no iwm/outputs messages to score" in capsys.readouterr().err
    assert score_cli.main([str(other), "--topic", "iwm/outputs:=/car/outs", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)["bags"][0]
    expected = score_bag(hybrid_bag).overall
    assert expected is not None
    assert {k: data[k] for k in expected.as_dict()} == pytest.approx(expected.as_dict(), rel=1e-12)
    assert score_cli.main([str(other), "--topic", "iwm/outs:=/car/outs"]) == 2
    assert "'iwm/outs': not one of the graph's topics" in capsys.readouterr().err
    assert score_cli.main([str(other), "--topic", "iwm/outputs"]) == 2
    assert "write TOPIC:=NAME" in capsys.readouterr().err


def test_a_bag_with_another_timing_entry_on_applied_still_reads(hybrid_bag: Path, tmp_path: Path) -> None:
    # the timing entries are read by name: a bag whose iwm/applied carries one more (a later
    # version's, say) reads the same ages, fail-safe flags and lateness
    import dataclasses

    def one_more(topic: str, msg: Any) -> Any:
        if topic != "/iwm/applied":
            return None
        return dataclasses.replace(msg, joint_names=[*msg.joint_names, "cpu_time"], points=[
            dataclasses.replace(p, positions=np.append(p.positions, 1e-4), velocities=np.append(p.velocities, 0.0),
                                effort=np.append(p.effort, 0.0)) for p in msg.points])

    other = _rewrite_with_rosbags(hybrid_bag, tmp_path / "more_entries", one_more)
    mine, theirs = read_bag(hybrid_bag), read_bag(other)
    assert theirs.dampers == mine.dampers == ("suspension", "absorber")
    for field in ("command_age", "fail_safe", "lateness", "coefficients", "damper_forces"):
        np.testing.assert_array_equal(getattr(theirs, field), getattr(mine, field))


def test_a_bag_without_the_plants_final_report_is_not_called_a_failed_run(hybrid_bag: Path, tmp_path: Path,
                                                                           capsys: pytest.CaptureFixture[str]) -> None:
    # a recorder that fell behind can lose the final report; the last one in the bag was made
    # while the plant ran (finished False): that is "not known", not "did not finish"
    import dataclasses

    def as_if_during_the_run(topic: str, msg: Any) -> Any:
        if topic != "/diagnostics" or not any(kv.key == "final" and kv.value == "True"
                                              for st in msg.status for kv in st.values):
            return None
        during = {"final": "False", "finished": "False"}
        return dataclasses.replace(msg, status=[dataclasses.replace(st, values=[
            dataclasses.replace(kv, value=during.get(kv.key, kv.value)) for kv in st.values]) for st in msg.status])

    assert read_bag(hybrid_bag).run_finished is True  # its final report says so
    other = _rewrite_with_rosbags(hybrid_bag, tmp_path / "no_final_report", as_if_during_the_run)
    assert read_bag(other).run_finished is None and not score_bag(other, 0.5).complete
    capsys.readouterr()
    assert score_cli.main([str(other)]) == 0
    out = capsys.readouterr().out
    assert "final report is not in the bag" in out and "did not finish" not in out


def test_a_bag_cut_after_the_plants_last_step_counts_the_steps_missing_at_its_end(
        hybrid_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # a recorder killed just after the plant's last step: the file ends where its last flush did,
    # without the run's last steps and the plant's final report (issue 34)
    logged = sorted(item[2].log_time for item in iter_messages(hybrid_bag) if isinstance(item, tuple))
    cut = _rewrite_with_rosbags(hybrid_bag, tmp_path / "cut", until_ns=logged[int(len(logged) * 0.8)])
    run = read_bag(cut)
    assert run.run_finished is None and run.t.size < read_bag(hybrid_bag).t.size
    last_output = int(round(run.t[-1] / 0.001))
    end = int(round(DURATION / 0.001)) - 1
    assert run.missing["/iwm/outputs"].startswith(f"{end - last_output} steps at the end missing (after t = "
                                                  f"{(last_output + 1) * 0.001:.3f} s of the run's {DURATION:g} s")
    assert "steps at the end missing" in run.missing["/iwm/state"] and not run.complete
    capsys.readouterr()
    assert score_cli.main([str(cut), "--json"]) == 0
    assert "steps at the end missing" in json.loads(capsys.readouterr().out)["bags"][0]["missing"]["/iwm/outputs"]
    assert score_cli.main([str(cut), "--strict"]) == 4
    assert "steps at the end missing" in capsys.readouterr().err
    # the whole bag, and one whose final report was lost but every step kept, claim no tail
    assert not any("at the end" in why for why in read_bag(hybrid_bag).missing.values())


def test_the_offline_bag_tools_take_a_str_path_as_a_users_script_gives_it(hybrid_bag: Path, tmp_path: Path) -> None:
    from iwm_bag.timing import bag_timing

    assert score_bag(str(hybrid_bag)).complete and read_bag(str(hybrid_bag)).path == hybrid_bag
    assert bag_timing(str(hybrid_bag)).steps > 0
    assert recover(str(hybrid_bag), str(tmp_path / "copy")).output == tmp_path / "copy"


def test_a_cut_bag_names_the_stretches_of_the_road_it_really_holds() -> None:
    # a drive bag cut at 14.4 s of sim time holds B 0-10 s and C 10-14.4 s, not "B 10 s, C 10 s, D 10 s"
    text = "B 10 s, C 10 s, D 10 s"
    assert score_cli.road_segments(text) == [("B", 0.0, 10.0), ("C", 10.0, 20.0), ("D", 20.0, 30.0)]
    assert score_cli.held_segments(text, 14.4) == "B 0-10 s, C 10-14.4 s"
    assert score_cli.held_segments(text, 4.4) == "B 0-4.4 s"
    assert score_cli.held_segments(text, 30.0) == "" and score_cli.held_segments(text, 29.999) == ""
    assert score_cli.road_segments("C") == [] and score_cli.held_segments("?", 1.0) == ""


def test_recover_keeps_a_damaged_bag_up_to_the_damage(hybrid_bag: Path, tmp_path: Path) -> None:
    from mcap.reader import make_reader

    data = bytearray(bag_file(hybrid_bag).read_bytes())
    with open(bag_file(hybrid_bag), "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) >= 4
    middle = summary.chunk_indexes[len(summary.chunk_indexes) // 2]
    data[middle.chunk_start_offset + middle.chunk_length // 2] ^= 0x01  # one flipped bit
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    result = recover(damaged)
    assert result.damage and "Error" in result.damage and result.output == tmp_path / "damaged_recovered"
    kept = read_bag(result.output)
    assert kept.file_complete and 0 < kept.messages["/iwm/outputs"] < 100
    # what is kept is exactly the start of the run, nothing guessed
    original = read_bag(hybrid_bag)
    n = kept.t.size
    np.testing.assert_array_equal(kept.outputs, original.outputs[:n])
    with pytest.raises(ConfigError, match="exists already"):
        recover(damaged)


@pytest.mark.skipif(sys.platform != "linux", reason="kill -9 of a process")
def test_kill_9_of_the_recorder_then_recover(tmp_path: Path) -> None:
    """Installed processes in real time; the recorder killed mid-run loses at most its
    last flush period, and ``recover`` makes the file a complete bag again."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    bag = tmp_path / "killed"
    env = graph_environment(60)
    common = ["--ros-args", "--log-level", "warn"]
    flush = 0.2
    recorder_log = open(tmp_path / "recorder.log", "w", encoding="utf-8")  # closed in the finally below
    recorder = subprocess.Popen([exe("iwm_bag", "recorder"), *common, "-p", f"output:={bag}",
                                 "-p", f"flush_period:={flush}"], env=env, stderr=recorder_log)
    others = [subprocess.Popen([exe("iwm_road", "road_node"), *common, "-p", "road:=C", "-p", "duration:=12.0"],
                               env=env),
              subprocess.Popen([exe("iwm_controller", "controller_node"), *common], env=env)]
    plant = subprocess.Popen([exe("iwm_plant", "plant_node"), *common, "-p", "duration:=12.0",
                              "-p", "wait_subscribers:=1"], env=env)
    try:
        # kill the recorder 3 s into the run (the plant starts once it sees the recorder): the
        # first state in the file says the run began (reading the whole growing file over and
        # over is too slow on a loaded machine: the run ended before such a loop saw 2 s of it)
        deadline = time.monotonic() + 60
        while not _a_state_flushed(bag) and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(3.0)
        killed_at = time.time_ns()
        running_at_kill = plant.poll() is None
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=10)
        # 4: a recorder gone, however it died (here its last samples are never acknowledged)
        assert plant.wait(timeout=60) == (4 if running_at_kill else 0)
        assert running_at_kill, "the run ended before the kill: make it longer"
    finally:
        for p in [*others, plant, recorder]:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in [*others, plant]:
            p.wait(timeout=20)
        recorder_log.close()
    assert not (bag / "metadata.yaml").exists()  # the recorder never closed the bag
    assert plant.returncode is not None
    result = recover(bag)
    assert not result.damage or "at byte" in result.damage
    recovered = result.output
    with AnyReader([recovered]) as reader:
        counted = {c.topic: c.msgcount for c in reader.connections}
        assert counted.get("/iwm/state", 0) > 1000, counted  # 3 s of wall time kept 2,000-3,000 states here
        states = sorted(reader.deserialize(raw, c.msgtype).header.stamp.nanosec // 1_000_000
                        + reader.deserialize(raw, c.msgtype).header.stamp.sec * 1000
                        for c, _, raw in reader.messages([c for c in reader.connections if c.topic == "/iwm/state"]))
    with open(bag_file(recovered), "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == sum(counted.values()) == sum(result.messages.values())
    # every state from the first up to the last kept, or a gap the recorder said as it came
    # (a busy 2-core VM loses a few in some runs, before any kill: issue 16; never silently)
    # state 0 may come more than once: the plant offers it again every 50 ms until its answer is
    # in (a loaded controller slow to answer; seen once in 10 runs beside 8 busy processes);
    # once the clock runs, every state goes out once
    assert states == sorted(states) and states.count(states[0]) == len(states) - len(set(states)) + 1
    assert states[0] == 0 or states.count(states[0]) == 1, states[:5]
    states = sorted(set(states))
    gaps = states[-1] - states[0] + 1 - len(states)
    if gaps:
        said = (tmp_path / "recorder.log").read_text(encoding="utf-8")
        assert "steps of /iwm/state missing" in said, (gaps, said)
    # the bound: nothing recorded before the last flush is lost (flush period + delivery slack)
    last_log = result.log_span_ns[1]
    print(f"kill -9 of the recorder: last message kept {(killed_at - last_log) * 1e-3:.0f} us before the kill "
          f"(flush period {flush * 1e6:.0f} us), {sum(result.messages.values())} messages kept")
    assert killed_at - last_log < (flush + 0.3) * 1e9, (killed_at - last_log) * 1e-9
    assert len(states) > 500


def _a_state_flushed(bag: Path) -> bool:
    """A state is in the growing file (read up to the first: a whole read takes seconds)."""
    if not bag_file(bag).exists():
        return False
    try:
        return any(isinstance(item, tuple) and item[0] == "/iwm/state" for item in iter_messages(bag))
    except ConfigError:  # not even the magic flushed yet
        return False


def _replay_node(context: Context, bag: Path, *args: str) -> ReplayNode:
    return ReplayNode(parse_options(["replay", str(bag), *args]), context=context)


def test_replay_leaves_out_what_it_is_told_and_plays_a_window_of_the_bag(context: Context, hybrid_bag: Path) -> None:
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=context)
    # --no-clock means no clock, even with every topic chosen; --exclude leaves topics out
    everything = _replay_node(context, hybrid_bag, "--no-clock", "--exclude", "/iwm/road_preview", "--rate", "0")
    assert "/clock" not in everything.publishers_by_topic and "/iwm/road_preview" not in everything.publishers_by_topic
    assert "/iwm/state" in everything.publishers_by_topic
    everything.destroy_node()
    remapped = ReplayNode(parse_options(["replay", str(hybrid_bag), "--topics", "/iwm/state", "--no-clock"]),
                          context=context, cli_args=["--ros-args", "-r", "/iwm/state:=/car/state"])
    assert "/iwm/state -> /car/state 0" in remapped.summary()  # the summary names where it went
    remapped.destroy_node()
    with pytest.raises(ConfigError, match="no topic /nope"):
        _replay_node(context, hybrid_bag, "--exclude", "/nope")
    with pytest.raises(ConfigError, match="--start-offset -1: must be in"):
        parse_options(["replay", str(hybrid_bag), "--start-offset", "-1"])
    # a window of the bag's recorded time (from its first message): its second quarter of states
    run = read_bag(hybrid_bag)
    log, start = np.sort(run.arrivals["iwm/state"][:, 1]), int(run.log_span_ns[0])
    # the window's ends half-way between two messages: a ns of rounding cannot move one across
    first, last = [(log[i - 1] + log[i]) // 2 for i in (len(log) // 4, len(log) // 2)]
    offset, length = (first - start) * 1e-9, (last - first) * 1e-9
    node = _replay_node(context, hybrid_bag, "--topics", "/iwm/state", "--no-clock", "--rate", "0",
                        "--start-offset", f"{offset:.9f}", "--playback-duration", f"{length:.9f}")
    executor.add_node(node)
    try:
        node.replay(executor, StopRequest())
    finally:
        node.destroy_node()
    lo, hi = int(float(f"{offset:.9f}") * 1e9), int(float(f"{offset:.9f}") * 1e9) + int(float(f"{length:.9f}") * 1e9)
    expected = int(np.sum((log - start >= lo) & (log - start < hi)))
    assert node.published["/iwm/state"] == expected and 0 < expected < len(log)
    executor.shutdown()


def test_replay_loops_until_stopped(context: Context, hybrid_bag: Path) -> None:
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=context)
    node = _replay_node(context, hybrid_bag, "--topics", "/iwm/outputs", "--no-clock", "--rate", "0", "--loop")
    executor.add_node(node)
    try:
        node.replay(executor, lambda: node.passes > 3)  # type: ignore[arg-type]
        summary = node.summary()
    finally:
        node.destroy_node()
        executor.shutdown()
    recorded = read_bag(hybrid_bag).messages["/iwm/outputs"]
    assert node.passes == 4 and node.published["/iwm/outputs"] == 3 * recorded  # the fourth pass stopped at once
    assert "(4 passes)" in summary


def test_replay_pauses_steps_and_resumes_over_its_services(context: Context, hybrid_bag: Path) -> None:
    import threading

    from rclpy.experimental import EventsExecutor
    from std_srvs.srv import Trigger

    executor = EventsExecutor(context=context)
    node = _replay_node(context, hybrid_bag, "--topics", "/iwm/outputs", "--no-clock", "--rate", "1",
                        "--start-paused")
    executor.add_node(node)
    client_node = rclpy.create_node("replay_client", context=context)
    client_executor = EventsExecutor(context=context)
    client_executor.add_node(client_node)
    clients = {name: client_node.create_client(Trigger, f"/iwm_replay/{name}")
               for name in ("pause", "resume", "toggle_paused", "play_next", "is_paused")}

    def call(name: str) -> Trigger.Response:
        assert clients[name].wait_for_service(timeout_sec=10.0)
        future = clients[name].call_async(Trigger.Request())
        client_executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done()
        return future.result()  # type: ignore[return-value]

    player = threading.Thread(target=node.replay, args=(executor, StopRequest()), daemon=True)
    player.start()
    try:
        assert call("is_paused").success
        for _ in range(3):
            assert call("play_next").success
        spin_until(client_executor, lambda: node.published["/iwm/outputs"] >= 3, timeout=5.0)
        time.sleep(0.3)
        assert node.published["/iwm/outputs"] == 3  # paused: three steps, three messages
        assert call("resume").success and not call("is_paused").success
        assert not call("play_next").success  # only a paused replay steps
        player.join(timeout=30.0)
        assert not player.is_alive()
        assert node.published["/iwm/outputs"] == read_bag(hybrid_bag).messages["/iwm/outputs"]
    finally:
        node.destroy_node()
        client_node.destroy_node()
        executor.shutdown()
        client_executor.shutdown()


def test_a_bag_whose_metadata_lies_is_not_complete(hybrid_bag: Path, tmp_path: Path) -> None:
    import shutil

    assert score_bag(hybrid_bag).complete
    meta = (hybrid_bag / "metadata.yaml").read_text()
    cases = {
        "version": (meta.replace("  version: 9", "  version: 999"), "version 999"),
        "counts": (meta.replace("  message_count: ", "  message_count: 1", 1), "message_count [1"),
        "type": (meta.replace("type: trajectory_msgs/msg/JointTrajectory", "type: trajectory_msgs/msg/JointTrajectorz"),
                 "'trajectory_msgs/msg/JointTrajectorz', the graph's is"),
    }
    for name, (text, said) in cases.items():
        assert text != meta, name
        bag = tmp_path / name
        shutil.copytree(hybrid_bag, bag)
        (bag / "metadata.yaml").write_text(text)
        scored = score_bag(bag)
        assert not scored.complete, name
        assert said in scored.missing["metadata.yaml"], (name, scored.missing)
