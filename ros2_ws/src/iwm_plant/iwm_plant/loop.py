"""The plant's loops: start-up wait, the real-time deadline loop, lockstep; and ``main``.

Start-up: the plant waits for 2 s of its road, its controller and ``wait_subscribers`` recorders
(saying what it waits for every few seconds), checks that its peers run what it runs, and
publishes state 0. In real time it then waits for the answer to state 0 (offering the state
again every REOFFER_NS) and starts its clock when it arrives: step 0 applies a command
like every other step, none is a fail-safe step for want of a first answer.

The real-time loop owns the executor on the main thread (the fastest executor measured
here: EventsExecutor with ``spin_once``): between deadlines it runs callbacks (road chunks,
parameter requests) with a timeout that ends at the next deadline, t0 + k dt on the steady
clock; at the deadline it takes the commands that came in the period (not the executor's:
``PlantInputs.take_commands``, so the loop wakes once a step, not also on each answer) and
the step. A command that arrived before its deadline is applied at it, as when it was
taken on arrival. When behind, it still lets one ready event in per step so that the road
keeps flowing, and it catches up step by step (no step is skipped, none integrates
wall-clock jitter). Diagnostics and the garbage collector's young generation run in the
slack of a period, REPORT_SLACK_NS before its deadline at the latest, so they never delay a
step; a loop with no slack for REPORT_FORCE_STEPS steps makes its due report between two
steps anyway.

Everything else on the executor (other nodes in a test process) is spun by the same loop.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

from rclpy.executors import Executor
from rclpy.node import Node

from iwm_core.errors import ConfigError
from iwm_runtime.params import help_text
from iwm_runtime.process import apply_process_settings, collect_young, freeze_long_lived
from iwm_runtime.spin import StopRequest, run_node

from .plant_node import DELIVER_TIMEOUT, PlantNode
from .plant_params import PARAMETERS, SUMMARY, parameter_types_of_node
from .startup import waiting_for

__all__ = ["main", "spin_lockstep", "spin_plant", "spin_realtime", "wait_for_first_answer", "wait_until_ready"]

WAIT_LOG_PERIOD = 3.0  # s of wall time between "waiting for ..." lines
# A /diagnostics report is made in pieces of about 0.1-0.2 ms, each with at least this much
# time left before the deadline.
REPORT_SLACK_NS = 300_000
# A loop behind its deadlines has no slack at all: a report due this many steps makes its
# pieces at the step boundary anyway, or a loop slowed by a flood would never say so (a
# plant beside 8 busy processes refused 1,900 commands/s for 5 s and reported nothing).
REPORT_FORCE_STEPS = 500
# Lockstep: an answer this overdue (wall time) gets its state published again.
REOFFER_NS = 50_000_000


def _keep_going(node: PlantNode, stop: Callable[[], bool] | None) -> bool:
    return node.context.ok() and not node.finished and not (stop is not None and stop())


def check_lockstep_progress(node: PlantNode, now_ns: int, reoffer_ns: int) -> None:
    """Lockstep: publish the pending state again when its answer is overdue, or the clock
    when the road is what is missing (a restarted road node serves from the clock); stop
    after ``stall_timeout`` without a step."""
    if not node.clock_started or node.finished:
        return
    idle = now_ns - node.progress_ns
    k = node.plant.steps
    if idle > node.cfg.stall_timeout * 1e9:
        waiting = f"the road at step {k}" if node.answered() else f"the answer to state {k} from " \
                                                                     f"{node.controller.name}"
        node.lose(f"stalled at step {k} (t = {k * node.cfg.dt:.3f} s) for {idle * 1e-9:.1f} s waiting for "
                   f"{waiting}")
    elif idle > reoffer_ns * (node.reoffers_this_step + 1):
        if node.answered():  # waiting for the road: tell a (restarted) road node where we are
            node.outbox.publish_clock(k)
            node.reoffers_this_step += 1
        else:
            node.reoffer_state()


def wait_until_ready(executor: Executor, node: PlantNode, stop: Callable[[], bool] | None = None) -> bool:
    """Spin until the plant has its road, controller and subscribers; say what it waits for
    every few seconds. False when stopped first, or when a peer runs something else
    (``node.refused_to_start``).

    Parameters
    ----------
    executor : Executor
        The executor the plant is in.
    node : PlantNode
        The plant.
    stop : callable, optional
        True once a stop is requested.

    Returns
    -------
    bool
        The plant may take its first step.
    """
    next_log = time.monotonic() + WAIT_LOG_PERIOD
    while _keep_going(node, stop):
        missing = waiting_for(node)
        if node.refused_to_start:
            node.get_logger().error(f"not started: {node.refused_to_start}")
            return False
        if not missing:
            return True
        if time.monotonic() >= next_log:
            node.get_logger().info("waiting for " + "; ".join(missing))
            next_log += WAIT_LOG_PERIOD
        executor.spin_once(timeout_sec=0.02)
    return False


def wait_for_first_answer(executor: Executor, node: PlantNode, stop: Callable[[], bool] | None = None) -> bool:
    """Real time: after state 0 went out, spin until its answer is in (state 0 offered again
    every REOFFER_NS); False when stopped, or after ``stall_timeout`` without it (lost).

    Parameters
    ----------
    executor : Executor
        The executor the plant is in.
    node : PlantNode
        The plant.
    stop : callable, optional
        True once a stop is requested.

    Returns
    -------
    bool
        The answer to state 0 is in.
    """
    if not node.cfg.wait_controller:
        return True
    start = last = time.monotonic_ns()
    while _keep_going(node, stop):
        node.inputs.take_commands()
        if node.answered():
            return True
        now = time.monotonic_ns()
        if now - start > node.cfg.stall_timeout * 1e9:
            node.lost = (f"controller lost: no answer to state 0 from {node.controller.name} within "
                         f"{node.cfg.stall_timeout:g} s of its publication")
            node.finished = True
            node.get_logger().error(f"{node.lost}; plant stopped")
            return False
        if now - last > REOFFER_NS:
            node.reoffer_state()
            last = now
        executor.spin_once(timeout_sec=0.001)
    return False


def spin_realtime(executor: Executor, node: PlantNode, stop: Callable[[], bool] | None = None) -> None:
    """Step on the deadlines t0 + k dt of the steady clock until done or stopped. Called
    again after a stop, it resumes: the next step is due one period later.

    Parameters
    ----------
    executor : Executor
        The executor the plant is in.
    node : PlantNode
        The plant.
    stop : callable, optional
        True once a stop is requested.
    """
    dt_ns = node.dt_ns
    if not node.started:
        if not wait_until_ready(executor, node, stop):
            return
        node.begin()
        freeze_long_lived()  # the kernel is loaded: its objects out of the young collections
    if not node.clock_started:
        if not wait_for_first_answer(executor, node, stop):
            if node.lost:
                node.reports.final()
            return
        t0 = time.monotonic_ns()
        node.start_clock(t0)
    else:
        t0 = node.resume(time.monotonic_ns())
    k = node.plant.steps + 1
    report_pending_since = -1  # step at which a report fell due, -1: none due
    while _keep_going(node, stop):
        deadline = t0 + k * dt_ns
        now = time.monotonic_ns()
        if now >= deadline:
            # behind: still let in what is ready (never wait): a road chunk, or (in one
            # process) the controller's state, which the answer taken below needs
            executor.spin_once(timeout_sec=0.0)
            now = time.monotonic_ns()
        while now < deadline:
            if report_pending_since >= 0 and deadline - now > REPORT_SLACK_NS:
                if node.reports.work(now):
                    collect_young()
                    report_pending_since = -1
            else:
                executor.spin_once(timeout_sec=(deadline - now) * 1e-9)
            now = time.monotonic_ns()
        node.inputs.take_commands()
        node.take_step(now, deadline)
        k += 1
        if report_pending_since >= 0 and k - report_pending_since > REPORT_FORCE_STEPS:
            while not node.reports.work(time.monotonic_ns()):
                pass
            report_pending_since = -1
        if report_pending_since < 0 and node.reports.due(now):
            report_pending_since = k
    node.outbox.publish_records()  # whatever ended the loop, the steps taken since the last batch are kept
    node.kernel.stop_probe()
    node.reports.final()


def spin_lockstep(executor: Executor, node: PlantNode, stop: Callable[[], bool] | None = None) -> None:
    """Steps are taken by the command callback; this loop only spins and reports.

    Parameters
    ----------
    executor : Executor
        The executor the plant is in.
    node : PlantNode
        The plant.
    stop : callable, optional
        True once a stop is requested.
    """
    if not node.started:
        if not wait_until_ready(executor, node, stop):
            return
        node.start_clock(time.monotonic_ns())
        node.begin()
        freeze_long_lived()
    while _keep_going(node, stop):
        executor.spin_once(timeout_sec=0.01)
        now = time.monotonic_ns()
        node.step_if_answered(now)
        check_lockstep_progress(node, now, REOFFER_NS)
        if node.reports.due(now):
            while not node.reports.work(now):
                pass
            collect_young()
    node.outbox.publish_records()
    node.reports.final()


def spin_plant(executor: Executor, node: PlantNode, stop: Callable[[], bool] | None = None) -> None:
    """The loop of the node's mode.

    Parameters
    ----------
    executor : Executor
        The executor the plant is in.
    node : PlantNode
        The plant.
    stop : callable, optional
        True once a stop is requested.
    """
    (spin_realtime if node.cfg.mode == "realtime" else spin_lockstep)(executor, node, stop)


def _run(executor: Executor, node: Node, stop: StopRequest) -> None:
    assert isinstance(node, PlantNode)
    # Lockstep runs flat out: as a SCHED_FIFO process it would take the CPU from the
    # recorder (RT throttling leaves normal processes 5 % of a busy core) and lose messages.
    priority = node.cfg.rt_priority if node.cfg.mode == "realtime" else 0
    if priority != node.cfg.rt_priority:
        node.get_logger().info("process: lockstep runs with normal scheduling (rt_priority is for realtime)")
    for note in apply_process_settings(priority, node.cfg.cpu):
        node.get_logger().info(f"process: {note}")
    spin_plant(executor, node, stop)
    unacknowledged = node.deliver() if node.started else []
    recorded_only = [t for t in unacknowledged if t in node.outbox.recorded_topics()]
    if recorded_only and node.cfg.wait_subscribers and not node.lost:
        # a recorder that died (kill -9 as much as Ctrl-C) never acknowledges the last samples
        node.lost = (f"recording lost: {', '.join(recorded_only)} not acknowledged by every subscriber within "
                     f"{DELIVER_TIMEOUT:g} s of the end")
    elif unacknowledged:
        node.get_logger().warning(f"not acknowledged within {DELIVER_TIMEOUT:g} s by every subscriber: "
                                  f"{', '.join(unacknowledged)}")
    if node.started:
        # a recorder killed near the end: its reader dropped at the lease's end while the last
        # samples were being acknowledged, so nothing was left unacknowledged
        node.reports.recorder_gone("at the end of the run")
    confirm_recording(executor, node)


def confirm_recording(executor: Executor, node: PlantNode) -> None:
    """A run that reached its end, recorded (``wait_subscribers``): wait ``confirm_recording`` s
    for a recorder of the namespace to report every outputs and damper-record batch the plant
    published written to its bag; the acknowledgements say only that the recorder received
    them, and one killed after the last step (before its next flush) loses them. None in time:
    the recording is lost (``node.lost``, exit status 4).

    Parameters
    ----------
    executor : Executor
        The executor the plant is in.
    node : PlantNode
        The plant, its run over.
    """
    cfg = node.cfg
    if not (node.finished and cfg.wait_subscribers and cfg.confirm_recording > 0) or node.lost or node.failed:
        return
    needed = {t: node.counts.published[t] for t in node.outbox.recorded_topics()}
    end = time.monotonic() + cfg.confirm_recording
    while node.context.ok() and time.monotonic() < end:
        if all(node.inputs.written.get(t, -1) >= n for t, n in needed.items()):
            return
        executor.spin_once(timeout_sec=0.01)
    said = ", ".join(f"{node.inputs.written.get(t, 0)} of {n} on {t}" for t, n in needed.items())
    node.lost = (f"recording not confirmed: no recorder of the namespace reported the run's last step written to its "
                 f"bag within {cfg.confirm_recording:g} s of the end (written: {said})")


def _exit(node: Node, stop: StopRequest) -> int:
    assert isinstance(node, PlantNode)
    if node.started:
        print(node.reports.summary(), file=sys.stderr, flush=True)
    if node.refused_to_start:
        print(f"plant_node: error: not started: {node.refused_to_start}", file=sys.stderr, flush=True)
        return 2  # a peer runs another speed, model or design
    if node.failed:
        return 1  # the physics left its valid region (air gap closed)
    if node.lost:
        print(f"plant_node: error: {node.lost}", file=sys.stderr, flush=True)
        return 4  # an input was lost: road, controller or recording
    if stop() and node.started and not node.finished:
        # the user's stop: the bag's final report says the run did not finish
        print(f"plant_node: stopped at step {node.plant.steps} (t = {node.plant.time:.3f} s), before the end of "
              "the run", file=sys.stderr, flush=True)
    return 0


def main(args: list[str] | None = None) -> None:
    """The plant node's process: ``ros2 run iwm_plant plant_node``.

    Parameters
    ----------
    args : list of str, optional
        The arguments (default: ``sys.argv``), ``--ros-args`` and what follows included.
    """
    run_node(PlantNode, "plant_node", args, loop=_run, on_exit=_exit, config_errors=(ConfigError,),
             help_text=lambda: help_text("plant_node", SUMMARY, PARAMETERS),
             parameter_types=parameter_types_of_node, node_name="iwm_plant")
