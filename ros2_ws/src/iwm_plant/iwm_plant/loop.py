"""The plant's loops: start-up wait, the real-time deadline loop, lockstep; and ``main``.

The real-time loop owns the executor on the main thread (the fastest executor measured
here: EventsExecutor with ``spin_once``): between deadlines it runs callbacks (commands,
road chunks) with a timeout that ends at the next deadline, t0 + k dt on the steady clock;
at the deadline it takes the step. When behind, it still drains one ready event per step
so that commands and road keep flowing, and it catches up step by step (no step is
skipped, none integrates wall-clock jitter). Diagnostics and the garbage collector's
young generation run in the slack of a period whose command has already arrived, so they never delay one.

Everything else on the executor (other nodes in a test process) is spun by the same loop.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

from rclpy.executors import Executor
from rclpy.node import Node

from iwm_core.errors import ConfigError
from iwm_msgs_py.params import help_text
from iwm_msgs_py.process import apply_process_settings, collect_young
from iwm_msgs_py.spin import run_node

from .plant_node import PlantNode
from .plant_params import PARAMETERS, SUMMARY

__all__ = ["main", "spin_lockstep", "spin_plant", "spin_realtime", "wait_until_ready"]

WAIT_LOG_PERIOD = 3.0  # s of wall time between "waiting for ..." lines
# A /diagnostics report is made in pieces of about 0.1-0.2 ms, each in a period whose
# command is already in and with at least this much time left before the deadline ...
REPORT_SLACK_NS = 300_000
# ... or, when no answer comes (no controller), after this many steps anyway.
REPORT_WAIT_STEPS = 100
# Lockstep: an answer this overdue (wall time) gets its state published again.
REOFFER_NS = 50_000_000


def _keep_going(node: PlantNode, stop: Callable[[], bool] | None) -> bool:
    return node.context.ok() and not node.finished and not (stop is not None and stop())


def wait_until_ready(executor: Executor, node: PlantNode, stop: Callable[[], bool] | None = None) -> bool:
    """Spin until the plant has its road, controller and subscribers; say what it waits for
    every few seconds. False when stopped first."""
    next_log = time.monotonic() + WAIT_LOG_PERIOD
    while _keep_going(node, stop):
        missing = node.waiting_for()
        if not missing:
            return True
        if time.monotonic() >= next_log:
            node.get_logger().info("waiting for " + "; ".join(missing))
            next_log += WAIT_LOG_PERIOD
        executor.spin_once(timeout_sec=0.02)
    return False


def spin_realtime(executor: Executor, node: PlantNode, stop: Callable[[], bool] | None = None) -> None:
    """Step on the deadlines t0 + k dt of the steady clock until done or stopped. Called
    again after a stop, it resumes: the next step is due one period later."""
    dt_ns = node.dt_ns
    if not node.started:
        if not wait_until_ready(executor, node, stop):
            return
        t0 = time.monotonic_ns()
        node.begin(t0)
    else:
        t0 = node.resume(time.monotonic_ns())
    k = node.plant.steps + 1
    report_pending_since = -1  # step at which a report fell due, -1: none due
    while _keep_going(node, stop):
        deadline = t0 + k * dt_ns
        now = time.monotonic_ns()
        if now >= deadline:
            executor.spin_once(timeout_sec=0.0)  # behind: still let one ready message in
        while now < deadline:
            if report_pending_since >= 0 and deadline - now > REPORT_SLACK_NS and (
                    node.answered() or k - report_pending_since > REPORT_WAIT_STEPS):
                # the answer is in (or long overdue): the rest of the period is free
                if node.report_work(now):
                    collect_young()
                    report_pending_since = -1
            else:
                executor.spin_once(timeout_sec=(deadline - now) * 1e-9)
            now = time.monotonic_ns()
        node.take_step(now, deadline)
        k += 1
        if report_pending_since < 0 and node.report_due(now):
            report_pending_since = k
    node.publish_final_diagnostics()


def spin_lockstep(executor: Executor, node: PlantNode, stop: Callable[[], bool] | None = None) -> None:
    """Steps are taken by the command callback; this loop only spins and reports."""
    if not node.started:
        if not wait_until_ready(executor, node, stop):
            return
        node.begin(time.monotonic_ns())
    while _keep_going(node, stop):
        executor.spin_once(timeout_sec=0.01)
        now = time.monotonic_ns()
        node.step_if_answered(now)
        node.check_lockstep_progress(now, REOFFER_NS)
        if node.report_due(now):
            while not node.report_work(now):
                pass
            collect_young()
    node.publish_final_diagnostics()


def spin_plant(executor: Executor, node: PlantNode, stop: Callable[[], bool] | None = None) -> None:
    """The loop of the node's mode."""
    (spin_realtime if node.cfg.mode == "realtime" else spin_lockstep)(executor, node, stop)


def _run(executor: Executor, node: Node) -> None:
    assert isinstance(node, PlantNode)
    # Lockstep runs flat out: as a SCHED_FIFO process it would take the CPU from the
    # recorder (RT throttling leaves normal processes 5 % of a busy core) and lose messages.
    priority = node.cfg.rt_priority if node.cfg.mode == "realtime" else 0
    if priority != node.cfg.rt_priority:
        node.get_logger().info("process: lockstep runs with normal scheduling (rt_priority is for realtime)")
    for note in apply_process_settings(priority, node.cfg.cpu):
        node.get_logger().info(f"process: {note}")
    spin_plant(executor, node)
    unacknowledged = node.deliver() if node.started else []
    if unacknowledged:
        node.get_logger().warning(f"not acknowledged within 2 s by every subscriber: {', '.join(unacknowledged)}")


def _exit(node: Node) -> int:
    assert isinstance(node, PlantNode)
    if node.started:
        print(node.summary(), file=sys.stderr, flush=True)
    if node.failed:
        return 1  # the physics left its valid region (air gap closed)
    if node.lost:
        print(f"plant_node: error: {node.lost}", file=sys.stderr, flush=True)
        return 4  # an input was lost: road, controller or recording
    return 0


def main(args: list[str] | None = None) -> None:
    run_node(PlantNode, "plant_node", args, loop=_run, on_exit=_exit, config_errors=(ConfigError,),
             help_text=help_text("plant_node", SUMMARY, PARAMETERS))
