"""Where a plant step's CPU microseconds go, and what the pre-serialised messages save.

    python benchmarks/wire_speed.py

Times, per call (us, median of repeated batches, one process): building each message as
an object vs writing it into its CDR layout; rclpy's (de)serialisation vs the layout's
encode/decode; publishing with 0 and 1 matched readers (objects vs bytes); the physics
step; the timing record; a whole plant step as the real-time loop takes it; what foreign
traffic costs the loop: a command refused by its sender's name, a valid one, a refused state
at the controller, and one run-time parameter change of the controller (checked, applied).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np
import rclpy
from nav_msgs.msg import Path
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from iwm_msgs_py.interfaces import (
    STREAM_QOS,
    PlantState,
    RoadChunk,
    road_to_msg,
    road_wire,
    state_from_msg,
    state_to_msg,
    state_wire,
)
from iwm_plant.plant_node import PlantNode

BODIES = ("body", "axle", "wheel", "rotor", "stator")


def per_call_us(f: Callable[[], object], n: int = 2000, repeats: int = 5) -> float:
    f()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(n):
            f()
        times.append((time.perf_counter() - t) / n * 1e6)
    return statistics.median(times)


def _refusals(plant: PlantNode) -> list[tuple[str, float]]:
    """The loop's cost of foreign traffic, per message, and of a parameter change."""
    from rclpy.parameter import Parameter as RosParameter

    from iwm_controller.controller_node import ControllerNode
    from iwm_msgs_py.interfaces import DamperCommand, command_to_msg, command_wire

    dampers = plant.model.damper_names
    plant.policy.command_step = None
    foreign = serialize_message(command_to_msg(DamperCommand(0, dampers, (0.0, 0.0)), "/aaa_controller"))
    valid = command_wire(dampers, source=plant.controller.name).encode(0, effort=(1000.0, 800.0))
    controller = ControllerNode(parameter_overrides=[Parameter("plant_node", value="iwm_plant")])
    n = len(controller.bodies)
    rogue_state = state_wire(controller.bodies, source="/rogue").encode(0, position=np.zeros(n + 1),
                                                                        velocity=np.zeros(n + 1))
    gains = iter(range(10**9))
    rows = [("refused command (another sender), plant",
             per_call_us(lambda: plant._on_command(foreign, time.time_ns()))),
            ("accepted command (the controller's), plant",
             per_call_us(lambda: plant._on_command(valid, time.time_ns()))),
            ("refused state (another sender), controller", per_call_us(lambda: controller._on_state(rogue_state))),
            ("parameter change c_sky1 (check, apply), controller",
             per_call_us(lambda: (controller.set_parameters([RosParameter("c_sky1", value=float(next(gains) % 5000))]),
                                  controller._apply_change()), n=200))]
    controller.destroy_node()
    return rows


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("wire_speed")
    executor = EventsExecutor()
    executor.add_node(node)
    x, v = np.linspace(0, 1, 5), np.linspace(1, 2, 5)
    state = PlantState(123_000_000, BODIES, tuple(x), tuple(v), 0.01)
    wire = state_wire(BODIES)
    pos, vel = np.append(x, 0.01), np.append(v, 0.0)
    msg = state_to_msg(state)
    data = serialize_message(msg)
    rows = [
        ("state: build JointState object", per_call_us(lambda: state_to_msg(state))),
        ("state: rclpy serialize_message", per_call_us(lambda: serialize_message(msg))),
        ("state: encode into CDR layout", per_call_us(lambda: wire.encode(1, position=pos, velocity=vel))),
        ("state: rclpy deserialize + checks",
         per_call_us(lambda: state_from_msg(deserialize_message(data, JointState)))),
        ("state: decode by layout", per_call_us(lambda: wire.decode(data))),
    ]
    n = 100
    times = np.arange(n, dtype=np.int64) * 1_000_000
    dist, height = np.arange(n) * 0.0167, np.zeros(n)
    chunk = RoadChunk(0, tuple(times.tolist()), tuple(dist), tuple(height))
    path_data = serialize_message(road_to_msg(chunk))
    rw = road_wire()
    rows += [
        ("road chunk (100 poses): build Path + serialize", per_call_us(lambda: serialize_message(road_to_msg(chunk)),
                                                                       n=50)),
        ("road chunk: encode into CDR layout", per_call_us(lambda: rw.encode(times, dist, height), n=200)),
        ("road chunk: rclpy deserialize", per_call_us(lambda: deserialize_message(path_data, Path), n=50)),
        ("road chunk: decode by layout", per_call_us(lambda: rw.decode(path_data), n=200)),
    ]
    pub = node.create_publisher(JointState, "wire_speed/state", STREAM_QOS)
    rows += [("publish object, 0 readers", per_call_us(lambda: pub.publish(msg))),
             ("publish bytes, 0 readers", per_call_us(lambda: pub.publish(data)))]
    got = []
    node.create_subscription(JointState, "wire_speed/state", got.append, STREAM_QOS, raw=True)
    end = time.monotonic() + 2.0
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)

    def publish_and_take(item: object) -> None:
        pub.publish(item)  # type: ignore[arg-type]
        executor.spin_once(timeout_sec=0.01)

    rows += [("publish object + take raw, 1 reader", per_call_us(lambda: publish_and_take(msg), n=500)),
             ("publish bytes + take raw, 1 reader", per_call_us(lambda: publish_and_take(data), n=500))]
    plant = PlantNode(parameter_overrides=[Parameter("wait_controller", value=False)])
    road = road_wire(source=plant.road_peer.name).encode(np.arange(20_000, dtype=np.int64) * 1_000_000,
                                                          np.arange(20_000) * 0.0167, np.zeros(20_000))
    plant._on_road(road)
    plant.begin()
    plant.start_clock(time.monotonic_ns())
    coefficients = plant.passive.copy()
    rows += [
        ("physics: Plant.step (RK4, radial force)", per_call_us(lambda: plant.plant.step(0.0, 0.0, coefficients))),
        ("timing: record_step", per_call_us(lambda: plant.timing.record_step(1, 1, 1, 300_000, False, False))),
    ]
    plant.plant.reset()
    plant.policy.road.consumed = 0
    rows.append(("whole plant step (step, publish state/outputs, record)",
                 per_call_us(lambda: plant.take_step(time.monotonic_ns(), time.monotonic_ns()), n=1000, repeats=3)))
    rows += _refusals(plant)
    width = max(len(r[0]) for r in rows)
    for label, us in rows:
        print(f"{label:<{width}}  {us:8.1f} us")
    plant.destroy_node()
    node.destroy_node()
    executor.shutdown()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
