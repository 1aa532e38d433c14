"""The node graph in one process on a private context, spun by the EventsExecutor."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from iwm_controller.controller_node import ControllerNode
from iwm_core.control import load_gains, make_control
from iwm_core.limits import load_damper_limits
from iwm_core.parameters import default_parameters
from iwm_core.plant import PlantConfig
from iwm_core.roads import DriveSegment, drive_profile
from iwm_core.simulation import run
from iwm_core.srm import load_srm_parameters
from iwm_msgs_py.interfaces import CONTROL_QOS, TOPIC_COMMAND, DamperCommand, command_to_msg
from iwm_plant.plant_node import PlantNode
from iwm_road.road_node import RoadNode

SPEED_KMH = 60.0


@pytest.fixture
def context() -> Iterator[Context]:
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


def spin_until(executor: EventsExecutor, done: Callable[[], bool], timeout: float) -> None:
    end = time.monotonic() + timeout
    while not done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)


def _graph(context: Context, plant_params: list[Parameter], controller: str | None, duration: float,
           road: str = "C") -> tuple[EventsExecutor, PlantNode, list[Node]]:
    executor = EventsExecutor(context=context)
    road_node = RoadNode(context=context, parameter_overrides=[
        Parameter("road", value=road), Parameter("duration", value=duration), Parameter("seed", value=3)])
    plant = PlantNode(context=context, parameter_overrides=[Parameter("duration", value=duration), *plant_params])
    nodes: list[Node] = [road_node, plant]
    if controller:
        nodes.append(ControllerNode(context=context, parameter_overrides=[Parameter("controller", value=controller)]))
    for n in nodes:
        executor.add_node(n)
    return executor, plant, nodes


def test_lockstep_graph_reproduces_the_offline_run_exactly(context: Context) -> None:
    duration = 1.0
    executor, plant, nodes = _graph(context, [Parameter("mode", value="lockstep")], "hybrid", duration)
    try:
        spin_until(executor, lambda: plant.finished, timeout=60.0)
        assert plant.finished and plant.failed is None
        online = plant.rms.value().as_array()
    finally:
        for n in nodes:
            n.destroy_node()
        executor.shutdown()
    params = default_parameters("dva")
    config = PlantConfig(params, load_srm_parameters(), SPEED_KMH / 3.6,
                         limits=load_damper_limits(("suspension", "absorber")))
    road = drive_profile((DriveSegment("C", duration),), config.speed, seed=3)
    offline = run(config, road, duration=duration, control=make_control("hybrid", load_gains(), config))
    np.testing.assert_allclose(online, offline.overall.as_array(), rtol=1e-12)


def test_realtime_plant_without_controller_falls_back_to_passive(context: Context) -> None:
    executor, plant, nodes = _graph(context, [Parameter("mode", value="realtime")], None, 0.3)
    try:
        spin_until(executor, lambda: plant.finished, timeout=20.0)
        assert plant.finished and plant.failed is None
        assert plant.failsafe_steps > 250  # no command ever: passive after the 20 ms timeout
    finally:
        for n in nodes:
            n.destroy_node()
        executor.shutdown()


def test_malformed_commands_are_refused(context: Context) -> None:
    executor, plant, nodes = _graph(context, [Parameter("mode", value="realtime")], None, 5.0)
    rogue = rclpy.create_node("rogue", context=context)
    pub = rogue.create_publisher(JointState, TOPIC_COMMAND, CONTROL_QOS)
    executor.add_node(rogue)
    try:
        spin_until(executor, lambda: plant.plant.steps > 20, timeout=10.0)
        pub.publish(command_to_msg(DamperCommand(0, ("suspension", "absorber"), (float("nan"), 1000.0))))
        spin_until(executor, lambda: False, timeout=0.1)
        np.testing.assert_array_equal(plant.command, plant.passive)
        pub.publish(command_to_msg(DamperCommand(0, ("spring",), (1000.0,))))
        spin_until(executor, lambda: False, timeout=0.1)
        np.testing.assert_array_equal(plant.command, plant.passive)
        pub.publish(command_to_msg(DamperCommand(0, ("suspension", "absorber"), (5000.0, 300.0))))
        spin_until(executor, lambda: plant.command[0] == 5000.0, timeout=2.0)
        np.testing.assert_array_equal(plant.command, [5000.0, 300.0])
    finally:
        for n in [*nodes, rogue]:
            n.destroy_node()
        executor.shutdown()
