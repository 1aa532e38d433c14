"""Executors measured on this graph: lockstep round trips per second, in one process.

The plant in lockstep mode takes a step only when the controller's command for the last
state arrives, so steps per wall second = state-to-command round trips per second
(plant -> controller -> plant, plus the road node's preview). Each executor is spun from
the main thread with spin_once, as the nodes' run loop does.

Usage: python benchmarks/executors.py [--sim-seconds S]
"""

from __future__ import annotations

import argparse
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter

from iwm_controller.controller_node import ControllerNode
from iwm_plant.plant_node import PlantNode
from iwm_road.road_node import RoadNode


def measure(make_executor, sim_seconds: float) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        executor = make_executor(ctx)
        nodes = [RoadNode(context=ctx, parameter_overrides=[Parameter("road", value="C"),
                                                             Parameter("duration", value=sim_seconds)]),
                 PlantNode(context=ctx, parameter_overrides=[Parameter("mode", value="lockstep"),
                                                              Parameter("duration", value=sim_seconds)]),
                 ControllerNode(context=ctx)]
        for n in nodes:
            executor.add_node(n)
        plant = nodes[1]
        start = time.perf_counter()
        deadline = start + 30 * sim_seconds + 30
        while not plant.finished and time.perf_counter() < deadline:  # type: ignore[attr-defined]
            executor.spin_once(timeout_sec=0.01)
        wall = time.perf_counter() - start
        steps = plant.plant.steps  # type: ignore[attr-defined]
        for n in nodes:
            n.destroy_node()
        executor.shutdown()
        return steps / wall, wall / max(steps, 1) * 1e3
    finally:
        rclpy.try_shutdown(context=ctx)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-seconds", type=float, default=3.0)
    args = parser.parse_args()
    cases = {
        "EventsExecutor (spin_once, main thread)": lambda c: EventsExecutor(context=c),
        "SingleThreadedExecutor (spin_once)": lambda c: SingleThreadedExecutor(context=c),
        "MultiThreadedExecutor(2) (spin_once)": lambda c: MultiThreadedExecutor(2, context=c),
    }
    print(f"{'executor':<42}{'steps / wall s':>16}{'ms per round trip':>20}")
    for name, make in cases.items():
        rate, ms = measure(make, args.sim_seconds)
        print(f"{name:<42}{rate:>16.0f}{ms:>20.3f}")


if __name__ == "__main__":
    main()
