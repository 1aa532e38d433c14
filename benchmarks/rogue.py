"""A hostile publisher on the damper-command topic, for the benchmarks and by hand.

    python benchmarks/rogue.py [--rate 1000] [--kind mixed]

At ``--rate`` Hz it publishes, in turn: a command correctly stamped for the newest state
but from another source (minimum coefficients), one with a NaN coefficient, one with
wrong damper names, and one stamped in the future. Every one of them must be refused by
the plant, counted, and leave the valid stream and the loop's timing alone. Runs until
Ctrl-C (or ``--duration`` seconds).
"""

from __future__ import annotations

import argparse
import time

import rclpy
from rclpy.experimental import EventsExecutor
from sensor_msgs.msg import JointState

from iwm_msgs_py.interfaces import CONTROL_QOS, STREAM_QOS, TOPIC_COMMAND, TOPIC_STATE, DamperCommand, command_to_msg

DAMPERS = ("suspension", "absorber")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rate", type=float, default=1000.0, help="messages per second")
    p.add_argument("--duration", type=float, default=0.0, help="s to run, 0 = until Ctrl-C")
    args = p.parse_args()
    rclpy.init()
    node = rclpy.create_node("rogue")
    pub = node.create_publisher(JointState, TOPIC_COMMAND, STREAM_QOS)
    newest = [0]

    def on_state(msg: JointState) -> None:
        newest[0] = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    node.create_subscription(JointState, TOPIC_STATE, on_state, CONTROL_QOS)
    kinds = [
        lambda: DamperCommand(newest[0], DAMPERS, (0.0, 0.0), "/rogue"),  # another source
        lambda: DamperCommand(newest[0], DAMPERS, (float("nan"), 1000.0), "/iwm_controller"),  # NaN
        lambda: DamperCommand(newest[0], ("spring",), (1000.0,), "/iwm_controller"),  # wrong names
        lambda: DamperCommand(newest[0] + 10**9, DAMPERS, (900.0, 900.0), "/iwm_controller"),  # future
    ]
    sent = [0]

    def tick() -> None:
        command = kinds[sent[0] % len(kinds)]()
        pub.publish(command_to_msg(command, source=command.source))
        sent[0] += 1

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
        print(f"rogue: {sent[0]} hostile commands published")
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
