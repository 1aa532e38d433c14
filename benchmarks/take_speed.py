"""A 1 kHz stream's cost to its reader: EventsExecutor callbacks against batched takes.

A publisher process sends a pre-serialised 6-joint JointState every 1 ms (a sleep loop);
this process reads it for ``--seconds`` s in one of two ways and prints the CPU time of its
main thread and of the whole process (its DDS threads too) per message:
- ``events``: a raw subscription on an EventsExecutor spun with ``spin_once`` (one wake-up
  and one callback a message: how the controller and plant take their inputs);
- ``taken``: a ``TakenSubscription`` (no executor) emptied every ``--period`` s (how the
  recorder takes what it records);
- ``waited``: a ``TakenSubscription`` waited on (rcl's wait set on it alone) and taken at
  once, a message at a time (a latency-bound reader without an executor).

Usage: python benchmarks/take_speed.py [--seconds S] [--period S]
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import time

import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from iwm_msgs_py.interfaces import RECORD_QOS, STREAM_QOS
from iwm_runtime.rclpy_private import TakenSubscription

TOPIC = "take_speed"


def _cpu(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def publish(seconds: float) -> None:
    rclpy.init()
    node = Node("take_speed_publisher")
    pub = node.create_publisher(JointState, TOPIC, STREAM_QOS)
    msg = JointState(name=[f"joint{i}" for i in range(6)], position=[0.1] * 6, velocity=[0.2] * 6)
    data = serialize_message(msg)
    time.sleep(2.0)  # discovery
    start = time.monotonic()
    k = 0
    while time.monotonic() - start < seconds:
        k += 1
        pause = start + k * 1e-3 - time.monotonic()
        if pause > 0:
            time.sleep(pause)
        pub.publish(data)
    node.destroy_node()
    rclpy.shutdown()


def read(way: str, seconds: float, period: float) -> tuple[int, float, float]:
    rclpy.init()
    node = Node("take_speed_reader")
    count = [0]
    executor = None
    if way == "events":
        executor = EventsExecutor()
        node.create_subscription(JointState, TOPIC, lambda _data: count.__setitem__(0, count[0] + 1), STREAM_QOS,
                                 raw=True)
        executor.add_node(node)
    else:
        reader = TakenSubscription(node, JointState, TOPIC, RECORD_QOS)
    sender = subprocess.Popen([sys.executable, __file__, "--publish", str(seconds + 3.0)])
    time.sleep(3.0)  # discovery and the publisher's first messages
    main0, all0, start = _cpu(resource.RUSAGE_THREAD), _cpu(resource.RUSAGE_SELF), time.monotonic()
    while time.monotonic() - start < seconds:
        if executor is not None:
            executor.spin_once(timeout_sec=0.1)
        elif way == "waited":
            if reader.wait(0.1):
                while reader.take() is not None:
                    count[0] += 1
        else:
            time.sleep(period)
            while reader.take() is not None:
                count[0] += 1
    main, whole = _cpu(resource.RUSAGE_THREAD) - main0, _cpu(resource.RUSAGE_SELF) - all0
    sender.wait()
    if executor is None:
        reader.destroy()
    node.destroy_node()
    rclpy.shutdown()
    return count[0], main, whole


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="s of reading per way")
    parser.add_argument("--period", type=float, default=0.01, help="s between two takes (taken)")
    parser.add_argument("--publish", type=float, default=0.0, help=argparse.SUPPRESS)
    parser.add_argument("--way", choices=("events", "taken", "waited"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.publish:
        publish(args.publish)
        return
    if args.way:
        n, main_s, whole_s = read(args.way, args.seconds, args.period)
        print(f"{args.way:7s} {n:6d} messages: main thread {1e6 * main_s / max(n, 1):6.1f} us a message, "
              f"process {1e6 * whole_s / max(n, 1):6.1f} us", flush=True)
        return
    print(f"reading a 1 kHz JointState for {args.seconds:g} s each way (taken every {args.period:g} s); "
          f"{time.strftime('%Y-%m-%d %H:%M %Z')}")
    for way in ("events", "taken", "waited"):  # a process each: one rclpy context, one reader
        subprocess.run([sys.executable, __file__, "--way", way, "--seconds", str(args.seconds),
                        "--period", str(args.period)], check=True)


if __name__ == "__main__":
    main()
