"""Fault injection on the node graph (one process, private context): each case asserts
what the graph does. Lockstep cases also assert the result still equals the offline run,
since a recovered lockstep run must be the same run."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import rclpy
from nav_msgs.msg import Path as PathMsg
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from iwm_controller.controller_node import ControllerNode
from iwm_msgs_py.cdr import stamp_ns
from iwm_msgs_py.graph import TOPIC_APPLIED, TOPIC_COMMAND, TOPIC_OUTPUTS, TOPIC_ROAD, TOPIC_STATE
from iwm_msgs_py.interfaces import (
    CONTROL_QOS,
    ROAD_QOS,
    STREAM_QOS,
    DamperCommand,
    PlantState,
    RoadChunk,
    command_to_msg,
    road_to_msg,
    state_to_msg,
)
from iwm_plant.loop import spin_plant
from iwm_plant.plant_node import PlantNode
from iwm_plant.startup import waiting_for
from iwm_road.road_node import RoadNode

from .test_graph import _offline_rms

DURATION = 0.6  # s of sim time per case


class Graph:
    """Nodes on one executor; created and destroyed by the test, torn down at the end."""

    def __init__(self, context: Context) -> None:
        self.context = context
        self.executor = EventsExecutor(context=context)
        self.nodes: list[Node] = []

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def remove(self, node: Node) -> None:
        """The node is gone (a killed process): off the executor first, so that no event
        still queued for it runs against its destroyed handles."""
        self.nodes.remove(node)
        self.executor.remove_node(node)
        for _ in range(5):
            self.executor.spin_once(timeout_sec=0.01)
        node.destroy_node()

    def road(self, seed: int = 3, duration: float = DURATION) -> RoadNode:
        return self.add(RoadNode(context=self.context, parameter_overrides=[
            Parameter("road", value="C"), Parameter("duration", value=duration), Parameter("seed", value=seed)]))  # type: ignore[return-value]

    def plant(self, mode: str = "lockstep", *extra: Parameter) -> PlantNode:
        return self.add(PlantNode(context=self.context, parameter_overrides=[
            Parameter("mode", value=mode), Parameter("duration", value=DURATION), *extra]))  # type: ignore[return-value]

    def controller(self) -> ControllerNode:
        return self.add(ControllerNode(context=self.context))  # type: ignore[return-value]

    def spin(self, plant: PlantNode, until: Callable[[], bool] = lambda: False, timeout: float = 30.0) -> None:
        end = time.monotonic() + timeout
        spin_plant(self.executor, plant, stop=lambda: until() or time.monotonic() > end)

    def close(self) -> None:
        for n in list(self.nodes):
            self.remove(n)
        self.executor.shutdown()


@pytest.fixture
def graph(context: Context) -> Iterator[Graph]:
    g = Graph(context)
    try:
        yield g
    finally:
        g.close()


def assert_offline(plant: PlantNode) -> None:
    assert plant.finished and plant.failed is None and plant.lost is None, plant.lost
    np.testing.assert_allclose(plant.rms.value().as_array(), _offline_rms("hybrid", DURATION), rtol=1e-12)


def test_lockstep_plant_first_controller_last(graph: Graph) -> None:
    plant = graph.plant()
    graph.road()
    graph.spin(plant, timeout=1.0)  # waits: no controller yet
    assert not plant.started and any("controller" in w for w in waiting_for(plant))
    graph.controller()
    graph.spin(plant, until=lambda: plant.finished)
    assert_offline(plant)


class LossyController(ControllerNode):
    """A controller whose network loses the first answer to state ``lose_at``."""

    lose_at = 100

    def __init__(self, **kwargs: object) -> None:
        self.dropped = 0
        super().__init__(**kwargs)

    def _on_state(self, data: bytes) -> None:
        if stamp_ns(data) == self.lose_at * 1_000_000 and not self.dropped:  # the state's header stamp
            self.dropped += 1
            return
        super()._on_state(data)


def test_lockstep_re_offers_a_state_whose_answer_was_lost(graph: Graph) -> None:
    plant, _ = graph.plant(), graph.road()
    controller = graph.add(LossyController(context=graph.context))
    graph.spin(plant, until=lambda: plant.finished)
    assert controller.dropped == 1 and plant.counts.reoffers >= 1  # type: ignore[attr-defined]
    assert_offline(plant)


def test_lockstep_resumes_when_the_controller_restarts(graph: Graph) -> None:
    plant, _, controller = graph.plant(), graph.road(), graph.controller()
    graph.spin(plant, until=lambda: plant.plant.steps >= 200)
    graph.remove(controller)  # killed mid-run
    graph.spin(plant, timeout=0.3)
    stuck_at = plant.plant.steps
    graph.controller()  # restarted under the same name
    graph.spin(plant, until=lambda: plant.finished)
    assert 200 <= stuck_at < 600 and plant.counts.reoffers >= 1
    assert_offline(plant)


def test_lockstep_resumes_when_the_road_node_restarts(graph: Graph) -> None:
    plant, road, _ = graph.plant(), graph.road(), graph.controller()
    graph.spin(plant, until=lambda: plant.plant.steps >= 150)
    graph.remove(road)
    graph.spin(plant, timeout=0.5)
    graph.road()  # the same profile again, latched from its start
    graph.spin(plant, until=lambda: plant.finished)
    assert_offline(plant)


def test_lockstep_without_its_controller_stops_with_the_reason(graph: Graph) -> None:
    plant, _, controller = graph.plant("lockstep", Parameter("stall_timeout", value=0.5)), graph.road(), \
        graph.controller()
    graph.spin(plant, until=lambda: plant.plant.steps >= 100)
    graph.remove(controller)
    graph.spin(plant, until=lambda: plant.finished, timeout=10.0)
    assert plant.finished and plant.lost is not None and "stalled at step" in plant.lost
    assert "/iwm_controller" in plant.lost


def _rogue(graph: Graph, answer_states: bool) -> tuple[Node, list[int]]:
    """A node publishing minimum coefficients, correctly stamped, on the command topic."""
    rogue = graph.add(rclpy.create_node("rogue", context=graph.context))
    pub = rogue.create_publisher(JointState, TOPIC_COMMAND, STREAM_QOS)
    sent: list[int] = []

    def on_state(msg: JointState) -> None:
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        pub.publish(command_to_msg(DamperCommand(stamp, ("suspension", "absorber"), (0.0, 0.0)), source="/rogue"))
        sent.append(stamp)

    if answer_states:
        rogue.create_subscription(JointState, TOPIC_STATE, on_state, CONTROL_QOS)
    return rogue, sent


def test_a_second_command_publisher_never_commands_the_dampers(graph: Graph) -> None:
    plant, _, _ = graph.plant(), graph.road(), graph.controller()
    _, sent = _rogue(graph, answer_states=True)
    graph.spin(plant, until=lambda: plant.finished)
    assert len(sent) > 100 and plant.timing.refused >= len(sent) // 2
    assert plant.counts.refused_by_source["/rogue"] == plant.timing.refused  # refused by its name
    plant.reports.check_inputs(time.monotonic_ns())  # what each 1 Hz report does (a fast run may end before the first)
    assert plant.controller.name == "/iwm_controller" and plant.controller.others == {"/rogue"}
    assert_offline(plant)  # the valid stream alone commanded every step


@pytest.mark.parametrize("name", ["aaa_controller", "a"])
def test_a_node_that_sorts_first_never_takes_the_dampers(graph: Graph, name: str) -> None:
    """The plant takes its controller by the name it is given, not the first by name: a
    node answering every state with its own name, full-hard, before the real one starts."""
    rogue = graph.add(rclpy.create_node(name, context=graph.context))
    pub = rogue.create_publisher(JointState, TOPIC_COMMAND, STREAM_QOS)
    rogue.create_subscription(JointState, TOPIC_STATE, lambda msg: pub.publish(command_to_msg(DamperCommand(
        msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, ("suspension", "absorber"), (6000.0, 4000.0)),
        source=rogue.get_fully_qualified_name())), CONTROL_QOS)
    plant, _ = graph.plant(), graph.road()
    graph.spin(plant, timeout=1.0)
    assert not plant.started and any("/iwm_controller" in w for w in waiting_for(plant))  # not bound to the rogue
    graph.controller()
    graph.spin(plant, until=lambda: plant.finished)
    assert plant.counts.refused_by_source.get(f"/{name}", 0) > 100
    assert_offline(plant)


def test_a_second_node_under_the_controllers_name_is_reported(graph: Graph) -> None:
    plant, _, _ = graph.plant(), graph.road(), graph.controller()
    graph.add(ControllerNode(context=graph.context))  # started by mistake under the same name
    graph.spin(plant, until=lambda: plant.plant.steps >= 50)
    end = time.monotonic() + 5.0
    while not plant.controller.conflict and time.monotonic() < end:
        graph.executor.spin_once(timeout_sec=0.05)
        plant.reports.check_inputs(time.monotonic_ns())
    assert plant.controller.conflict == 2 and plant.counts.conflicts == ("/iwm_controller",)


def test_a_rogue_road_ahead_of_the_real_one_is_refused(graph: Graph) -> None:
    """A valid flat profile for steps 500-599 from another node, published before the real road."""
    rogue = graph.add(rclpy.create_node("rogue_road", context=graph.context))
    pub = rogue.create_publisher(PathMsg, TOPIC_ROAD, ROAD_QOS)
    times = tuple(range(500 * 1_000_000, 600 * 1_000_000, 1_000_000))
    pub.publish(road_to_msg(RoadChunk(500, times, tuple(0.0167 * k for k in range(500, 600)), (0.0,) * 100,
                                      source="/rogue_road")))
    plant = graph.plant()
    graph.spin(plant, timeout=0.5)
    assert plant.counts.road_refused >= 1 and 500 not in plant.policy.road  # refused by its sender's name
    graph.road(), graph.controller()
    graph.spin(plant, until=lambda: plant.finished)
    assert_offline(plant)


def test_a_peer_running_another_design_stops_the_start_naming_it(graph: Graph) -> None:
    plant = graph.plant()
    graph.road()
    graph.add(ControllerNode(context=graph.context, parameter_overrides=[Parameter("speed_kmh", value=80.0)]))
    graph.spin(plant, timeout=5.0)
    assert not plant.started and plant.refused_to_start is not None
    assert "/iwm_controller runs speed_kmh = 80.0, the plant 60.0" in plant.refused_to_start


def test_realtime_road_lost_stops_the_run_with_the_reason(graph: Graph) -> None:
    plant = graph.plant("realtime", Parameter("duration", value=5.0), Parameter("road_timeout", value=0.1))
    road, _ = graph.road(duration=0.3), graph.controller()  # a road that ends before the run
    graph.spin(plant, until=lambda: plant.finished, timeout=20.0)
    assert plant.lost is not None and "road lost" in plant.lost
    assert 300 <= plant.plant.steps < 600  # stopped within road_timeout (+ the preview it had)
    del road


def test_realtime_controller_lost_stops_the_run_after_stall_timeout(graph: Graph) -> None:
    plant = graph.plant("realtime", Parameter("duration", value=5.0), Parameter("stall_timeout", value=0.3))
    _, controller = graph.road(duration=5.0), graph.controller()
    graph.spin(plant, until=lambda: plant.plant.steps >= 200)
    graph.remove(controller)
    removed_at = plant.plant.steps
    graph.spin(plant, until=lambda: plant.finished, timeout=20.0)
    assert plant.lost is not None and "controller lost" in plant.lost
    total = plant.timing.close()
    # every step once the last command's hold (command_timeout, 20 steps) ran out is a
    # fail-safe step, counted, until stall_timeout (wall time) stopped the run; how many steps
    # that is depends on the machine's speed (a loaded one: 0.4x real time in this process)
    held = 20 + 5  # the hold, and the answers still in flight at the removal
    assert total.failsafe_steps >= total.steps - removed_at - held > 0, (total.steps, removed_at)


@pytest.mark.parametrize(("chunk", "reason"), [
    (PathMsg(), "empty"),
    (road_to_msg(RoadChunk(0, (0, 1_000_000), (0.0, 0.01), (0.0, float("nan")))), "non-finite"),
    (road_to_msg(RoadChunk(0, (0, 1_000_000), (0.0, 0.01), (0.0, 1000.0))), "height"),
    (road_to_msg(RoadChunk(0, (2_000_000, 1_000_000), (0.02, 0.01), (0.0, 0.0))), "order"),
])
def test_bad_road_chunks_are_refused_and_the_run_goes_on(graph: Graph, chunk: PathMsg, reason: str) -> None:
    plant, _, _ = graph.plant(), graph.road(), graph.controller()
    bad = graph.add(rclpy.create_node("bad_road", context=graph.context))
    pub = bad.create_publisher(PathMsg, TOPIC_ROAD, ROAD_QOS)
    graph.spin(plant, until=lambda: plant.plant.steps >= 50)
    refused = plant.counts.road_refused
    chunk.header.frame_id = "/iwm_road"  # under the road node's name: the content is what is refused
    pub.publish(chunk)
    graph.spin(plant, until=lambda: plant.finished)
    assert plant.counts.road_refused == refused + 1
    assert_offline(plant)


def test_a_nan_state_is_refused_by_the_controller_with_a_count(graph: Graph) -> None:
    controller = graph.controller()
    probe = graph.add(rclpy.create_node("probe", context=graph.context))
    pub = probe.create_publisher(JointState, TOPIC_STATE, STREAM_QOS)
    answers: list[bytes] = []
    probe.create_subscription(JointState, TOPIC_COMMAND, answers.append, CONTROL_QOS, raw=True)
    bodies = controller.bodies
    nan_state = PlantState(0, bodies, (float("nan"),) * len(bodies), (0.0,) * len(bodies), 0.0, "/iwm_plant")
    good_state = PlantState(1_000_000, bodies, (0.0,) * len(bodies), (0.1,) * len(bodies), 0.0, "/iwm_plant")
    foreign = PlantState(2_000_000, bodies, (0.0,) * len(bodies), (0.1,) * len(bodies), 0.0, "/probe")
    end = time.monotonic() + 5.0
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        graph.executor.spin_once(timeout_sec=0.01)
    pub.publish(serialize_message(state_to_msg(nan_state)))
    pub.publish(serialize_message(state_to_msg(good_state)))
    pub.publish(serialize_message(state_to_msg(foreign)))  # not the plant's: refused by its sender's name
    end = time.monotonic() + 5.0
    while (not answers or controller.refused < 2) and time.monotonic() < end:
        graph.executor.spin_once(timeout_sec=0.01)
    assert controller.refused == 2 and controller.commands == 1 and len(answers) == 1
    assert controller.reader.refused_by_source == {"/probe": 1}


def test_the_plant_ends_only_once_its_recorder_says_the_last_step_is_in_the_bag(graph: Graph, tmp_path: Path) -> None:
    # DDS acknowledges what a reader received, not what reached the file: a recorder killed just
    # after the plant's last step lost its last flush period while the plant exited 0 (issue 34)
    from iwm_bag.recorder_node import RecorderNode
    from iwm_plant.loop import confirm_recording

    recorder = graph.add(RecorderNode(context=graph.context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag"))]))
    plant, _ = graph.plant("lockstep", Parameter("wait_subscribers", value=1)), graph.road()
    graph.controller()
    graph.spin(plant, until=lambda: plant.finished)
    confirm_recording(graph.executor, plant)
    assert plant.lost is None
    for topic in plant.outbox.recorded_topics():
        assert plant.inputs.written[topic] >= plant.counts.published[topic] > 0
        assert recorder.counts[topic] == plant.counts.published[topic]  # type: ignore[attr-defined]


def test_a_subscriber_that_never_says_what_it_wrote_is_a_recording_lost(graph: Graph) -> None:
    from iwm_plant.loop import confirm_recording

    listener = graph.add(Node("listener", context=graph.context))
    got: list[object] = []
    for topic in (TOPIC_OUTPUTS, TOPIC_APPLIED):  # every recorded stream, as a recorder takes them
        listener.create_subscription(JointTrajectory, topic, got.append, STREAM_QOS)
    listener.create_subscription(JointState, TOPIC_STATE, lambda _: None, STREAM_QOS)
    listener.create_subscription(Clock, "clock", lambda _: None, STREAM_QOS)
    plant, _ = graph.plant("lockstep", Parameter("wait_subscribers", value=1),
                           Parameter("confirm_recording", value=0.3)), graph.road()
    graph.controller()
    graph.spin(plant, until=lambda: plant.finished)
    assert plant.finished and plant.lost is None and got  # received, acknowledged, said nothing
    start = time.monotonic()
    confirm_recording(graph.executor, plant)
    assert plant.lost is not None and plant.lost.startswith("recording not confirmed") and "0 of" in plant.lost
    assert 0.3 <= time.monotonic() - start < 2.0
    plant.lost = None  # ros2 bag record: confirm_recording 0, not waited for
    plant.cfg = dataclasses.replace(plant.cfg, confirm_recording=0.0)
    confirm_recording(graph.executor, plant)
    assert plant.lost is None


def test_a_plant_whose_recorder_cannot_write_says_why_and_does_not_start(graph: Graph, tmp_path: Path,
                                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    # a disk already full: the recorder says so and exits 3; the plant waited for it for ever,
    # saying only that it waits (issue 34)
    import errno

    from iwm_bag.recorder_node import RecorderNode
    from iwm_bag.write import BagWriter
    from iwm_plant.loop import wait_until_ready

    def full(*_: object, **__: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(BagWriter, "write", full)
    recorder = graph.add(RecorderNode(context=graph.context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag"))]))
    plant, _ = graph.plant("lockstep", Parameter("wait_subscribers", value=1)), graph.road()
    graph.controller()
    end = time.monotonic() + 20.0
    assert not wait_until_ready(graph.executor, plant, stop=lambda: time.monotonic() > end)
    assert recorder.write_error is not None and "No space left on device" in recorder.write_error  # type: ignore[attr-defined]
    assert plant.refused_to_start is not None and "No space left on device" in plant.refused_to_start
    assert time.monotonic() < end  # said, not waited out
