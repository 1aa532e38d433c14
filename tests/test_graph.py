"""The node graph in one process on a private context, spun by the EventsExecutor."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from iwm_controller.controller_node import ControllerNode
from iwm_core import paper
from iwm_core.control.gains import default_gains_file, load_gains, make_control
from iwm_core.control.law_ids import actuation_of
from iwm_core.physics.limits import load_damper_limits
from iwm_core.physics.parameters import apply_overrides, default_parameters
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import DriveSegment, drive_profile
from iwm_core.physics.srm import load_srm_parameters
from iwm_core.sim.simulation import run
from iwm_msgs_py.graph import TOPIC_COMMAND
from iwm_msgs_py.interfaces import CONTROL_QOS, DamperCommand, command_to_msg
from iwm_plant.loop import spin_plant
from iwm_plant.plant_node import PlantNode
from iwm_road.road_node import RoadNode

from .realtime import realtime_thread

SPEED_KMH = 60.0


def spin_until(executor: EventsExecutor, done: Callable[[], bool], timeout: float) -> None:
    end = time.monotonic() + timeout
    while not done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)


def run_plant(executor: EventsExecutor, plant: PlantNode, timeout: float) -> None:
    """The plant's own loop (realtime or lockstep) spinning every node, up to ``timeout`` s."""
    end = time.monotonic() + timeout
    spin_plant(executor, plant, stop=lambda: time.monotonic() > end)


def _graph(context: Context, plant_params: list[Parameter], controller: str | None, duration: float,
           road: str = "C", every_node: tuple[Parameter, ...] = (), road_params: tuple[Parameter, ...] = ()
           ) -> tuple[EventsExecutor, PlantNode, list[Node]]:
    executor = EventsExecutor(context=context)
    road_node = RoadNode(context=context, parameter_overrides=[
        Parameter("road", value=road), Parameter("duration", value=duration), Parameter("seed", value=3), *every_node,
        *road_params])
    plant = PlantNode(context=context, parameter_overrides=[Parameter("duration", value=duration), *plant_params,
                                                            *every_node])
    nodes: list[Node] = [road_node, plant]
    if controller:
        nodes.append(ControllerNode(context=context, parameter_overrides=[Parameter("controller", value=controller),
                                                                          *every_node]))
    for n in nodes:
        executor.add_node(n)
    return executor, plant, nodes


def test_lockstep_graph_reproduces_the_offline_run_exactly(context: Context) -> None:
    duration = 1.0
    executor, plant, nodes = _graph(context, [Parameter("mode", value="lockstep")], "hybrid", duration)
    try:
        run_plant(executor, plant, timeout=60.0)
        assert plant.finished and plant.failed is None
        online = plant.rms.value().as_array()
    finally:
        for n in nodes:
            n.destroy_node()
        executor.shutdown()
    np.testing.assert_allclose(online, _offline_rms("hybrid", duration), rtol=1e-12)


@pytest.mark.parametrize("controller", ["preview", "clipped-optimal"])
def test_lockstep_graph_of_a_full_state_law_reproduces_the_offline_run(context: Context, controller: str) -> None:
    # the preview law reads the road node's look-ahead sensor (15 m: the law's 0.5 s is 8.3 m);
    # both full-state laws send the next step's command beside this one's (never applied in lockstep)
    duration = 1.0
    executor, plant, nodes = _graph(context, [Parameter("mode", value="lockstep")], controller, duration,
                                    road_params=(Parameter("preview_m", value=15.0),))
    controller_node = nodes[2]
    assert isinstance(controller_node, ControllerNode)
    try:
        run_plant(executor, plant, timeout=60.0)
        assert plant.finished and plant.failed is None
        online = plant.rms.value().as_array()
        assert controller_node.road_ahead.short_preview == 0 and plant.counts.predicted == 0
        assert controller_node.road_ahead.strips > 0 or controller == "clipped-optimal"
    finally:
        for n in nodes:
            n.destroy_node()
        executor.shutdown()
    np.testing.assert_allclose(online, _offline_rms(controller, duration), rtol=1e-9)


def test_realtime_plant_without_controller_falls_back_to_passive(context: Context) -> None:
    executor, plant, nodes = _graph(context, [Parameter("mode", value="realtime"),
                                              Parameter("wait_controller", value=False)], None, 0.3)
    try:
        run_plant(executor, plant, timeout=20.0)
        assert plant.finished and plant.failed is None
        total = plant.timing.close()
        # no command ever: passive from the start, every step counted as a fail-safe step
        assert total.failsafe_steps == total.steps == 300 and total.fresh_fraction == 0.0
    finally:
        for n in nodes:
            n.destroy_node()
        executor.shutdown()


def test_realtime_graph_in_one_process_keeps_time_and_accounts_for_every_step(context: Context) -> None:
    """What must hold whatever the machine does: every step taken on the steady clock (the
    loop catches up after a stall, it never skips), every step's command accounted for
    (fresh, held or fail-safe), the controller answering, the RMS that of the offline run
    within what held commands move it. The loop runs at SCHED_FIFO where allowed, as the
    nodes do: a test process competing with the machine's load at normal priority measures
    the load. The strict figures (fresh >= 99.9 %, separate processes, 60 s, quiet and
    loaded) are benchmarks/realtime.py's: one process here does the work of two on one core,
    so each stall of the machine leaves it behind for tens of steps. use_sim_time on every
    node must not stall the plant's steady-clock loop."""
    duration = 3.0
    executor, plant, nodes = _graph(context, [Parameter("mode", value="realtime")], "hybrid", duration,
                                    every_node=(Parameter("use_sim_time", value=True),))
    controller = nodes[2]
    assert isinstance(controller, ControllerNode)
    try:
        with realtime_thread():
            run_plant(executor, plant, timeout=30.0)
        assert plant.finished and plant.failed is None and plant.lost is None
        total = plant.timing.close()
        ages = plant.timing.age_counts()
        online = plant.rms.value().as_array()
    finally:
        for n in nodes:
            n.destroy_node()
        executor.shutdown()
    # on the steady clock: no step skipped, and the run ended no later than its last deadline
    # plus its worst lateness (a loop that slept dt after each step would drift past that);
    # how close to 1 the factor is measures the machine (CI, the VM slow: 0.975, 1,816 stalls)
    assert total.steps == 3000 and total.wall_time <= total.sim_time + total.lateness_max * 1e-6 + 0.002, total
    assert total.real_time_factor > 0.9, total
    assert sum(ages.values()) == 3000 and ages.get(0, 0) == 0  # step 0 too applied a command
    held = sum(n for age, n in ages.items() if 2 <= age <= 1 + plant.policy.config.command_timeout_steps)
    assert ages.get(1, 0) + held + total.failsafe_steps == 3000 and ages.get(1, 0) == round(3000 * total.fresh_fraction)
    assert total.failsafe_steps < 30 and controller.commands >= 0.5 * plant.counts.published["/iwm/state"]
    # held commands (up to 20 ms old) move SMA, TD and SD by a few %, MGD most: the stale damper
    # excites the 130 Hz bearing mode (measured here at 44 % fresh: MGD +25 %, the others < 5 %)
    deviation = np.abs(online / _offline_rms("hybrid", duration) - 1)
    print(f"one process, real time: fresh {100 * total.fresh_fraction:.1f} %, RMS off the offline run by "
          f"{', '.join(f'{100 * d:.2f} %' for d in deviation)} (SMA, TD, SD, MGD)")
    assert np.all(deviation[:3] < 0.10) and deviation[3] < 0.6


def _offline_rms(controller: str, duration: float, seed: int = 3) -> np.ndarray:
    # the nodes' default design (the paper's Table 3, the main job's)
    params = apply_overrides(default_parameters("dva"), dict(paper.TABLE3))
    config = PlantConfig(params, load_srm_parameters(), SPEED_KMH / 3.6,
                         limits=load_damper_limits(("suspension", "absorber")), actuation=actuation_of(controller))
    road = drive_profile((DriveSegment("C", duration),), config.speed, seed=seed)
    gains = load_gains(default_gains_file(controller))
    result = run(config, road, duration=duration, control=make_control(controller, gains, config))
    return result.overall.as_array()


def test_lockstep_force_actuation_reproduces_the_offline_ideal_hybrid(context: Context) -> None:
    # the plant of force actuation and the hybrid-ideal controller: commands of coefficients
    # and forces on the wire, the same steps as the offline run
    duration = 1.0
    executor, plant, nodes = _graph(context, [Parameter("mode", value="lockstep"),
                                              Parameter("actuation", value="force")], "hybrid-ideal", duration)
    try:
        run_plant(executor, plant, timeout=60.0)
        assert plant.finished and plant.failed is None and plant.refused_to_start is None
        assert plant.timing.refused == 0
        online = plant.rms.value().as_array()
        pushed = plant.plant.damper_step().pushes
    finally:
        for n in nodes:
            n.destroy_node()
        executor.shutdown()
    assert np.all(pushed != 0.0)  # the actuators were commanded
    np.testing.assert_allclose(online, _offline_rms("hybrid-ideal", duration), rtol=1e-12)


def test_a_force_law_for_semi_active_dampers_refuses_the_start(context: Context) -> None:
    executor, plant, nodes = _graph(context, [Parameter("mode", value="lockstep")], "hybrid-ideal", 0.2)
    try:
        run_plant(executor, plant, timeout=30.0)
        assert not plant.started
        assert plant.refused_to_start is not None
        assert "runs actuation = force, the plant semi-active" in plant.refused_to_start, plant.refused_to_start
    finally:
        for n in nodes:
            n.destroy_node()
        executor.shutdown()


def _plant_and_rogue(context: Context, duration: float) -> tuple[EventsExecutor, PlantNode, list[Node], Publisher]:
    """A realtime plant with no controller (passive), and a node "rogue" with a command
    publisher: the graph's nodes (the rogue last) and the publisher."""
    executor, plant, nodes = _graph(context, [Parameter("mode", value="realtime"),
                                              Parameter("wait_controller", value=False)], None, duration)
    rogue = rclpy.create_node("rogue", context=context)
    executor.add_node(rogue)
    return executor, plant, [*nodes, rogue], rogue.create_publisher(JointState, TOPIC_COMMAND, CONTROL_QOS)


def test_refused_commands_never_override_the_valid_stream(context: Context) -> None:
    executor, plant, nodes, pub = _plant_and_rogue(context, 5.0)
    dampers = ("suspension", "absorber")

    def spin_while(condition: Callable[[], bool], timeout: float = 5.0) -> None:
        end = time.monotonic() + timeout
        spin_plant(executor, plant, stop=lambda: not condition() or time.monotonic() > end)

    def newest() -> int:
        return plant.plant.steps * plant.dt_ns  # stamp of the newest state

    try:
        spin_while(lambda: plant.plant.steps < 50, timeout=10.0)
        controller = "/iwm_controller"  # the rogue takes the controller's name: its content is refused
        pub.publish(command_to_msg(DamperCommand(newest(), dampers, (5000.0, 300.0)), controller))
        spin_while(lambda: plant.command[0] != 5000.0)
        np.testing.assert_array_equal(plant.command, [5000.0, 300.0])
        for bad in (DamperCommand(newest(), dampers, (float("nan"), 1000.0)),  # non-finite
                    DamperCommand(newest(), ("spring",), (1000.0,)),  # wrong names
                    DamperCommand(newest() + 10**9, dampers, (900.0, 900.0)),  # from the future
                    DamperCommand(0, dampers, (900.0, 900.0)),  # stale: state 0 is long gone
                    DamperCommand(newest() + 1, dampers, (900.0, 900.0)),  # off the step grid
                    DamperCommand(newest(), dampers, (900.0, 900.0), "/rogue")):  # another sender
            before = plant.timing.refused
            pub.publish(command_to_msg(bad, bad.source or controller))
            spin_while(lambda: plant.timing.refused == before)  # noqa: B023 (called within the iteration)
            assert plant.timing.refused == before + 1, bad
            np.testing.assert_array_equal(plant.command, [5000.0, 300.0])  # not overridden, not passive
    finally:
        for n in nodes:
            n.destroy_node()
        executor.shutdown()


# without a frame id the sender is named by the topic's other publishers (a node of an earlier
# test may still be known to discovery beside the rogue: "(no frame id: /iwm_replay, /rogue)")
@pytest.mark.parametrize(("frame_id", "named"), [("/rogue", "from /rogue"), ("", "from (no frame id: ")],
                         ids=["named", "without_frame_id"])
def test_a_flood_of_states_from_another_node_is_reported_by_name_within_a_second(context: Context, frame_id: str,
                                                                                named: str) -> None:
    # the controller refuses a state that is not its plant's by the frame id, before it is
    # deserialised, counted per sender; a sender over FLOOD_PER_S refused states in a report
    # period (its 1 s timer) is named in that period's report: about a second after the
    # flood begins at most (0.96 s in the realtime benchmark; the slack below is for a busy
    # CI's timers and this test's own publishing in the same executor)
    from iwm_msgs_py.graph import FLOOD_PER_S, TOPIC_STATE
    from iwm_msgs_py.interfaces import STREAM_QOS, state_wire

    executor = EventsExecutor(context=context)
    controller = ControllerNode(context=context, parameter_overrides=[Parameter("controller", value="hybrid")])
    rogue = rclpy.create_node("rogue", context=context)
    pub = rogue.create_publisher(JointState, TOPIC_STATE, STREAM_QOS)
    wire = state_wire(("body", "rotor", "stator", "axle", "wheel"), source=frame_id)  # "": its node found by discovery
    zeros = np.zeros(6)
    for n in (controller, rogue):
        executor.add_node(n)
    try:
        spin_until(executor, lambda: pub.get_subscription_count() > 0, timeout=10.0)
        began, sent = time.monotonic(), 0
        while not controller.flood and time.monotonic() - began < 5.0:
            for _ in range(10):  # about 1 kHz: 10 every 10 ms
                pub.publish(wire.encode(sent * 1_000_000, position=zeros, velocity=zeros))
                sent += 1
            spin_until(executor, lambda: False, timeout=0.01)
        took = time.monotonic() - began
        assert controller.flood.startswith("flood: ") and f"refused states/s {named}" in controller.flood
        assert "/rogue" in controller.flood
        assert took < 2.0, took
        assert controller.reader.refused_by_source[frame_id] > FLOOD_PER_S and controller.commands == 0
    finally:
        for n in (controller, rogue):
            n.destroy_node()
        executor.shutdown()


def test_a_flood_of_commands_from_another_node_is_reported_by_name(context: Context) -> None:
    # the plant refuses a command from another sender than its bound controller by the frame
    # id, counted per sender; one over FLOOD_PER_S refused a second is named in the next report
    from iwm_plant.reporting import FLOOD_PER_S

    executor, plant, nodes, pub = _plant_and_rogue(context, 10.0)
    dampers = ("suspension", "absorber")
    try:
        end = time.monotonic() + 10.0
        spin_plant(executor, plant, stop=lambda: plant.plant.steps >= 50 or time.monotonic() > end)
        began = time.monotonic()

        def flood_said() -> bool:
            for _ in range(2):  # about 2 a step
                pub.publish(command_to_msg(DamperCommand(plant.plant.steps * plant.dt_ns, dampers, (900.0, 900.0),
                                                         "/rogue"), "/rogue"))
            return bool(plant.counts.flood) or time.monotonic() - began > 5.0

        spin_plant(executor, plant, stop=flood_said)
        took = time.monotonic() - began
        assert plant.counts.flood.startswith("flood: ") and "refused commands/s from /rogue" in plant.counts.flood
        # within a report period or two (beside 8 busy processes the rogue's own rate builds slowly: 2.9 s seen)
        assert took < 2 * plant.cfg.diagnostics_period + 2.0, took
        assert plant.counts.refused_by_source["/rogue"] > FLOOD_PER_S * 0.5
    finally:
        for n in nodes:
            n.destroy_node()
        executor.shutdown()


def test_a_loop_always_behind_its_deadlines_still_reports(context: Context, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    # reports are made in a period's slack; a loop with none (every step 1.5 ms for a 1 ms
    # period) makes a due one between two steps after REPORT_FORCE_STEPS, or a loop slowed by
    # a flood would never say so
    from iwm_plant.loop import REPORT_FORCE_STEPS

    executor, plant, nodes, _ = _plant_and_rogue(context, 10.0)
    take_step = plant.take_step

    def slow_step(now: int, deadline: int) -> None:
        take_step(now, deadline)
        time.sleep(0.0015)

    monkeypatch.setattr(plant, "take_step", slow_step)
    made: list[int] = []
    work = plant.reports.work

    def counted(now: int) -> bool:
        done = work(now)
        if done:
            made.append(plant.plant.steps)
        return done

    monkeypatch.setattr(plant.reports, "work", counted)
    try:
        end = time.monotonic() + 10.0
        spin_plant(executor, plant, stop=lambda: len(made) >= 2 or time.monotonic() > end)
        assert len(made) >= 2, made  # one a diagnostics period (1 s), though never in slack
        assert plant.timing.total().late_steps > REPORT_FORCE_STEPS
    finally:
        for n in nodes:
            n.destroy_node()
        executor.shutdown()


def test_recorded_bag_scores_like_the_plant_and_survives_a_kill(context: Context, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from iwm_bag.recorder_node import RecorderNode
    from iwm_bag.scoring import score_bag
    from iwm_bag.timing import bag_timing
    from iwm_bag.write import bag_file

    bag = tmp_path / "run"
    lockstep = [Parameter("mode", value="lockstep"), Parameter("wait_subscribers", value=1)]  # waits for the recorder
    executor, plant, nodes = _graph(context, lockstep, "hybrid", 1.0)
    recorder = RecorderNode(context=context, parameter_overrides=[Parameter("output", value=str(bag)),
                                                                  Parameter("flush_period", value=0.05)])
    executor.add_node(recorder)
    try:
        run_plant(executor, plant, timeout=60.0)
        spin_until(executor, lambda: recorder.counts["/iwm/outputs"] >= plant.counts.published["/iwm/outputs"],
                   timeout=5.0)
        spin_until(executor, lambda: False, timeout=0.1)  # one more flush period
        # a copy taken before finish() is what a killed recorder leaves behind
        partial = tmp_path / "killed.mcap"
        partial.write_bytes(bag_file(bag).read_bytes())
        recorder.close()
    finally:
        for n in [*nodes, recorder]:
            n.destroy_node()
        executor.shutdown()
    full = score_bag(bag, segment_seconds=0.5)
    # a batch of 10 steps a message (record_every), every step in the bag
    assert full.complete and full.messages["/iwm/outputs"] == 100 and plant.rms.count == 1000
    assert abs(full.sim_duration - 0.999) < 1e-9
    assert full.overall is not None
    np.testing.assert_allclose(full.overall.as_array(), plant.rms.value().as_array(), rtol=1e-12)
    assert len(full.segments) == 2 and set(full.mean_coefficients) == {"suspension", "absorber"}
    killed = score_bag(partial)
    assert killed.messages["/iwm/outputs"] >= 90  # at most the last flush period lost
    # the bag alone tells the run's timing: lockstep answers every state before the next
    timing = bag_timing(bag)
    report = timing.diagnostics["/iwm_plant: timing (whole run)"]
    # a state whose answer is late (a busy machine) is offered again and answered again:
    # 1,001-1,003 commands in 2 of 4 runs beside 8 busy processes, each extra a re-offer's
    reoffers = int(report["state re-offers"])
    assert timing.fresh_fraction == 1.0
    assert timing.messages["/iwm/damper_command"] - 1000 in range(reoffers + 1)
    assert timing.messages["/iwm/state"] == 1000 + reoffers
    assert report["steps"] == "1000" and report["fresh-command fraction"] == "1.00000"
    assert report["published /iwm/outputs"] == "100" and report["finished"] == "True"


def test_the_plant_waits_for_its_kernel_and_refuses_to_start_when_it_fails(context: Context, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    # the compiled kernel loads in a thread while the plant is discoverable; the first step
    # waits for it, and a kernel that does not load refuses the start with the reason
    import threading

    from iwm_core.physics.plant import Plant
    from iwm_plant.startup import waiting_for

    release = threading.Event()
    warm_up = Plant.warm_up

    def slow(plant: Plant) -> None:
        release.wait(10.0)
        warm_up(plant)

    monkeypatch.setattr(Plant, "warm_up", slow)
    plant = PlantNode(context=context)
    try:
        assert not plant.kernel.ready() and "the compiled kernel (loading)" in waiting_for(plant)
        release.set()
        plant.kernel._thread.join(10.0)
        assert plant.kernel.ready() and plant.kernel.error is None
        assert "the compiled kernel (loading)" not in waiting_for(plant) and plant.refused_to_start is None
    finally:
        plant.destroy_node()

    def broken(plant: Plant) -> None:
        raise OSError("numba cache unreadable")

    monkeypatch.setattr(Plant, "warm_up", broken)
    plant = PlantNode(context=context)
    try:
        plant.kernel._thread.join(10.0)
        waiting_for(plant)
        assert plant.refused_to_start == "the compiled kernel did not load (OSError: numba cache unreadable)"
    finally:
        plant.destroy_node()


def test_plant_node_takes_optimize_output_as_params_file(context: Context, tmp_path) -> None:  # type: ignore[no-untyped-def]
    best = tmp_path / "best_params.yaml"
    best.write_text("k_s: 23192.0\nc_s: 1680.0\nk_d: 43179.0\nc_d: 1440.0\n")  # the format optimize writes
    plant = PlantNode(context=context, parameter_overrides=[Parameter("params_file", value=str(best))])
    try:
        assert plant.plant.config.params.k_s == 23192.0
        np.testing.assert_array_equal(plant.passive, [1680.0, 1440.0])
    finally:
        plant.destroy_node()


def test_late_road_holds_the_last_height(context: Context) -> None:
    from iwm_msgs_py.interfaces import RoadChunk, road_to_msg

    plant = PlantNode(context=context, parameter_overrides=[Parameter("mode", value="realtime")])
    try:
        height = 0.05  # m: the plant starts at equilibrium on it and must stay there
        plant.inputs.on_road(serialize_message(road_to_msg(RoadChunk(
            0, tuple(k * 1_000_000 for k in range(10)), tuple(0.01 * k for k in range(10)), (height,) * 10,
            "/iwm_road"))))
        plant.begin()
        for _ in range(30):  # 9 steps with road, then 21 with the road late
            plant.take_step(0, 0)
        assert plant.plant.steps == 30 and plant.timing.close().road_holds == 21
        assert plant.policy.last_height == height
        n = plant.model.n_dof
        np.testing.assert_allclose(plant.plant.state[:n], height, atol=1e-12)  # no phantom road step
    finally:
        plant.destroy_node()


def test_two_namespaced_graphs_side_by_side_each_score_like_their_offline_run(context: Context, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Two wheel corners, /fl and /fr, in lockstep on one executor: different seeds and laws,
    their traffic apart (relative topic names), each bag named by its namespace."""
    from iwm_bag.recorder_node import RecorderNode
    from iwm_bag.scoring import score_bag

    duration = 0.5
    corners = {"/fl": (3, "hybrid"), "/fr": (4, "skyhook")}
    executor = EventsExecutor(context=context)
    nodes: list[Node] = []
    plants: dict[str, PlantNode] = {}
    recorders: dict[str, RecorderNode] = {}
    for ns, (seed, law) in corners.items():
        road = RoadNode(context=context, namespace=ns, parameter_overrides=[
            Parameter("road", value="C"), Parameter("duration", value=duration), Parameter("seed", value=seed)])
        plant = PlantNode(context=context, namespace=ns, parameter_overrides=[
            Parameter("duration", value=duration), Parameter("mode", value="lockstep"),
            Parameter("wait_subscribers", value=1)])
        controller = ControllerNode(context=context, namespace=ns,
                                    parameter_overrides=[Parameter("controller", value=law)])
        recorder = RecorderNode(context=context, namespace=ns, parameter_overrides=[
            Parameter("output", value=str(tmp_path / ns.strip('/'))), Parameter("flush_period", value=0.05)])
        plants[ns], recorders[ns] = plant, recorder
        nodes += [road, plant, controller, recorder]
    for n in nodes:
        executor.add_node(n)
    try:
        assert plants["/fl"].outbox.state_pub.topic_name == "/fl/iwm/state"
        publishers = {f"{e.node_namespace}/{e.node_name}"
                      for e in plants["/fl"].get_publishers_info_by_topic("/fl/iwm/damper_command")}
        for plant in plants.values():
            run_plant(executor, plant, timeout=60.0)
            assert plant.finished and plant.failed is None
        spin_until(executor, lambda: all(r.counts[f"{ns}/iwm/outputs"] >= 50 for ns, r in recorders.items()),
                   timeout=10.0)
        for r in recorders.values():
            r.close()
    finally:
        for n in nodes:
            n.destroy_node()
        executor.shutdown()
    assert publishers <= {"/fl/iwm_controller"}  # the /fr controller is not commanding /fl
    for ns, (seed, law) in corners.items():
        offline = _offline_rms(law, duration, seed=seed)
        np.testing.assert_allclose(plants[ns].rms.value().as_array(), offline, rtol=1e-12)
        score = score_bag(tmp_path / ns.strip('/'))
        assert score.namespace == ns and f"{ns}/iwm/outputs" in score.messages
        assert not any(t.startswith("/fr" if ns == "/fl" else "/fl") for t in score.messages)
        # a clock per corner, and only this corner's reports: no time going backwards
        assert score.messages[f"{ns}/clock"] == 50 and "/clock" not in score.messages
        assert score.run is not None and all(name.startswith(f"{ns}/") for name in score.run.diagnostics)
        assert score.overall is not None
        np.testing.assert_allclose(score.overall.as_array(), offline, rtol=1e-12)


def test_a_remapped_topic_is_recorded_under_the_name_subscribed(context: Context, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from iwm_bag.recorder_node import RecorderNode

    bag = tmp_path / "remap"
    recorder = RecorderNode(context=context, cli_args=["--ros-args", "-r", "iwm/outputs:=/elsewhere/outputs"],
                            parameter_overrides=[Parameter("output", value=str(bag))])
    try:
        assert "/elsewhere/outputs" in recorder.counts and "/iwm/outputs" not in recorder.counts
    finally:
        recorder.close()
        recorder.destroy_node()
