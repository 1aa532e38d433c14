"""A hostile participant beside the graph, for the benchmarks and by hand.

    python benchmarks/rogue.py [--kind mixed|name|states|params] [--rate 1000] [--name rogue] [--duration S]
                               [--count 1000] [--after 5] [--target /iwm_controller]

- ``mixed`` (default): at ``--rate`` Hz, in turn: a command correctly stamped for the newest
  state but from another sender (minimum coefficients), one with a NaN coefficient, one
  with wrong damper names, one stamped in the future (the last three under the controller's
  name: refused by their content).
- ``name``: a node named ``--name`` (e.g. ``aaa_controller``, which sorts before the real one)
  that answers every state, with its stamp and its own name, full-hard, and also sends the
  same at ``--rate`` Hz: refused by its name, whatever it sorts like.
- ``states``: floods the state topic at ``--rate`` Hz with valid-looking states under its own
  name: the controller refuses them by name and reports the flood.
- ``params``: ``--count`` ``set_parameters`` requests at once to the controller (``--target``),
  ``--after`` s after the first state, each setting ``c_sky1`` to the value it has (the law
  unchanged: what the run loses is the burst's cost alone); then waits for every answer.

Every message must be refused and counted, and leave the valid stream and the loop's timing
alone. Runs until Ctrl-C (or ``--duration`` seconds).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import rclpy
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from iwm_msgs_py.graph import TOPIC_COMMAND, TOPIC_STATE
from iwm_msgs_py.interfaces import CONTROL_QOS, STREAM_QOS, DamperCommand, command_to_msg, command_wire, state_wire

DAMPERS = ("suspension", "absorber")
BODIES = ("body", "rotor", "stator", "axle", "wheel")


def _parameter_burst(node: Node, target: str, count: int, after: float, newest: list[int],
                     sent: list[int]) -> Callable[[], None]:
    """A tick that, ``after`` s past the first state seen, sends ``count`` requests at once."""
    get = node.create_client(GetParameters, f"{target}/get_parameters")
    put = node.create_client(SetParameters, f"{target}/set_parameters")
    state: dict[str, Any] = {"first": None, "value": None, "pending": []}

    def tick() -> None:
        if not newest[0] or state["pending"] or not put.service_is_ready():
            return
        now = time.monotonic()
        state["first"] = state["first"] or now
        if state["value"] is None:
            state["value"] = get.call_async(GetParameters.Request(names=["c_sky1"]))
            return
        if now - state["first"] < after or not state["value"].done():
            return
        value = state["value"].result().values[0].double_value
        request = SetParameters.Request(parameters=[Parameter("c_sky1", value=value).to_parameter_msg()])
        state["pending"] = [put.call_async(request) for _ in range(count)]
        sent[0] += count
        print(f"rogue: {count} set_parameters requests sent to {target} (c_sky1 = {value:g})", flush=True)
    return tick


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--kind", choices=("mixed", "name", "states", "params"), default="mixed")
    p.add_argument("--count", type=int, default=1000, help="params: requests sent at once")
    p.add_argument("--after", type=float, default=5.0, help="params: s after the first state")
    p.add_argument("--target", default="/iwm_controller", help="params: the node whose parameters are set")
    p.add_argument("--rate", type=float, default=1000.0, help="messages per second (in (0, 20000])")
    p.add_argument("--name", default="rogue", help="the rogue node's name")
    p.add_argument("--duration", type=float, default=0.0, help="s to run, 0 = until Ctrl-C")
    args = p.parse_args()
    if not 0 < args.rate <= 20_000:
        p.error(f"--rate {args.rate:g}: must be in (0, 20000]")
    rclpy.init()
    node = rclpy.create_node(args.name)
    me = node.get_fully_qualified_name()
    newest = [0]
    sent = [0]

    def on_state(msg: JointState) -> None:
        newest[0] = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    node.create_subscription(JointState, TOPIC_STATE, on_state, CONTROL_QOS)
    if args.kind == "states":
        pub = node.create_publisher(JointState, TOPIC_STATE, STREAM_QOS)
        wire = state_wire(BODIES, source=me)
        zeros = np.zeros(len(BODIES) + 1)

        def tick() -> None:
            pub.publish(wire.encode(newest[0] + 1_000_000, position=zeros, velocity=zeros))
            sent[0] += 1
    else:
        pub = node.create_publisher(JointState, TOPIC_COMMAND, STREAM_QOS)
        hard = command_wire(DAMPERS, source=me)
        kinds = [
            lambda: DamperCommand(newest[0], DAMPERS, (0.0, 0.0), me),  # another sender
            lambda: DamperCommand(newest[0], DAMPERS, (float("nan"), 1000.0), "/iwm_controller"),  # NaN
            lambda: DamperCommand(newest[0], ("spring",), (1000.0,), "/iwm_controller"),  # wrong names
            lambda: DamperCommand(newest[0] + 10**9, DAMPERS, (900.0, 900.0), "/iwm_controller"),  # future
        ]

        def tick() -> None:
            if args.kind == "name":
                pub.publish(hard.encode(newest[0], effort=(6000.0, 4000.0)))
            else:
                command = kinds[sent[0] % len(kinds)]()
                pub.publish(command_to_msg(command, source=command.source))
            sent[0] += 1

        if args.kind == "name":  # and an answer to every state, as a controller would
            def answer(msg: JointState) -> None:
                on_state(msg)
                pub.publish(hard.encode(newest[0], effort=(6000.0, 4000.0)))
                sent[0] += 1
            node.create_subscription(JointState, TOPIC_STATE, answer, CONTROL_QOS)

    if args.kind == "params":
        tick = _parameter_burst(node, args.target, args.count, args.after, newest, sent)
        args.rate = 100.0  # the burst's clock only
    node.create_timer(1.0 / args.rate, tick)
    executor = EventsExecutor()
    executor.add_node(node)
    end = time.monotonic() + args.duration if args.duration > 0 else float("inf")
    try:
        while rclpy.ok() and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        print(f"rogue {me} ({args.kind}): {sent[0]} hostile messages published")
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
