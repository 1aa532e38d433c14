"""The plant's reports: ``/diagnostics`` in pieces that fit the loop's slack, the survey of
its inputs made at each report (foreign publishers, name conflicts, floods, a lost recorder),
CPU accounting and the summary printed when it ends. The figures are the node's
``StepTiming``; what the entries say is ``plant_report``'s."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from iwm_core.loop.timer_probe import ProbeCounts
from iwm_core.loop.timing import StepTiming, TimingReport
from iwm_msgs_py.graph import FLOOD_PER_S, TOPIC_DIAGNOSTICS
from iwm_msgs_py.interfaces import DIAGNOSTICS_QOS
from iwm_msgs_py.wire import encode_diagnostic_array
from iwm_runtime.node_names import unnamed_sender

from .plant_report import DiagnosticEntry, PlantCounts, report_entries, summary

if TYPE_CHECKING:
    from iwm_core.physics.plant import Plant
    from iwm_core.sim.car_plant import CarPlant

    from .inputs import PlantInputs
    from .kernel_load import KernelLoad
    from .outbox import PlantOutbox
    from .plant_params import PlantNodeConfig

__all__ = ["PlantReporter", "ReportedRun"]


@dataclass(frozen=True)
class ReportedRun:
    """What a plant's reports read: its settings (``diagnostics_period``, ``wait_subscribers``,
    ``mode``, ``timer_probe``: none of them run-time), counts, timing, inputs, streams, kernel
    load and plant, and its run's state now.

    ``status()`` is (clock started, finished, why the physics failed, which input was lost:
    empty strings when none); ``lose_recording(why)`` marks the recording lost (exit status 4).
    """

    cfg: PlantNodeConfig
    counts: PlantCounts
    timing: StepTiming
    inputs: PlantInputs
    outbox: PlantOutbox
    kernel: KernelLoad
    plant: Plant | CarPlant
    status: Callable[[], tuple[bool, bool, str, str]]
    lose_recording: Callable[[str], None]



class PlantReporter:
    """Reports of one plant node, every ``diagnostics_period`` of wall time once the clock
    started: ``due`` says when, ``work`` makes the report in three pieces of about 0.1 ms."""

    def __init__(self, node: Node, run: ReportedRun) -> None:
        self.node, self.run = node, run
        self.pub = node.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, DIAGNOSTICS_QOS)
        self._dt_ns = int(round(run.cfg.dt * 1e9))
        self._next_ns = 0
        self._cpu_start = (0.0, 0)
        self._flood_mark: tuple[int, dict[str, int]] = (0, {})
        self._pending_window: TimingReport | None = None
        self._pending_entries: list[DiagnosticEntry] | None = None

    def start(self, now_ns: int) -> None:
        """The run's clock starts (steady clock, ns): reports and CPU time count from here.

        Parameters
        ----------
        now_ns : int
            The steady clock now (ns).
        """
        self._cpu_start = (time.process_time(), now_ns)
        self._next_ns = now_ns + int(self.run.cfg.diagnostics_period * 1e9)
        self._flood_mark = (now_ns, {})

    def due(self, now_ns: int) -> bool:
        """A report is due (``diagnostics_period`` since the last).

        Parameters
        ----------
        now_ns : int
            The steady clock now (ns).

        Returns
        -------
        bool
            It is.
        """
        return self.run.status()[0] and now_ns >= self._next_ns

    def work(self, now_ns: int) -> bool:
        """One piece of a due report: the last window's figures (and the input survey), the
        whole run's, then the message. True once it is out.

        Parameters
        ----------
        now_ns : int
            The steady clock now (ns).

        Returns
        -------
        bool
            The report is out.
        """
        if self._pending_window is None:
            self._next_ns = now_ns + int(self.run.cfg.diagnostics_period * 1e9)
            self._pending_window = self.run.timing.report(now_ns)
            self.check_inputs(now_ns)
            return False
        if self._pending_entries is None:
            self._pending_entries = self._entries(self._pending_window, self.run.timing.total())
            return False
        self._publish(self._pending_entries)
        self._pending_window = self._pending_entries = None
        return True

    def final(self) -> None:
        """The whole run's report, once more, when the run ends."""
        total = self.run.timing.close()
        self._publish(self._entries(total, total, final=True))

    def check_inputs(self, now_ns: int) -> None:
        """Other publishers and name conflicts (logged once each), a flood of refused commands
        by sender, a lost recorder (the run goes on; its exit status will be 4).

        Parameters
        ----------
        now_ns : int
            The steady clock now (ns).
        """
        run, counts = self.run, self.run.counts
        peers = (run.inputs.controller, run.inputs.road_peer)
        for peer in peers:
            for line in peer.survey(self.node):
                self.node.get_logger().warning(line)
        counts.foreign = tuple(sorted(run.inputs.controller.others))
        counts.conflicts = tuple(p.name for p in peers if p.conflict)
        since, before = self._flood_mark
        seconds = max((now_ns - since) * 1e-9, 1e-3)
        if "" in counts.refused_by_source:
            counts.unnamed = unnamed_sender(self.node, run.inputs.command_sub.topic_name, run.inputs.controller.name)
        floods = [f"{(n - before.get(s, 0)) / seconds:.0f} refused commands/s from {s or counts.unnamed}"
                  for s, n in counts.refused_by_source.items() if (n - before.get(s, 0)) / seconds > FLOOD_PER_S]
        counts.flood = "flood: " + ", ".join(floods) if floods else ""
        if floods:
            run.inputs.warn_command(f"{counts.flood} on {run.inputs.command_sub.topic_name}")
        self._flood_mark = (now_ns, dict(counts.refused_by_source))
        if self.recorder_gone(f"at t = {run.plant.time:.3f} s"):
            self.node.get_logger().error(f"{run.status()[3]}; the run goes on, its exit status will be 4")

    def recorder_gone(self, when: str) -> bool:
        """Fewer outputs subscribers than ``wait_subscribers``: the recording is lost (``lose_recording``,
        exit status 4). True when this call found it.

        Parameters
        ----------
        when : str
            When it was found, for the message (e.g. ``at t = 1.000 s``).

        Returns
        -------
        bool
            The recording was found lost now.
        """
        run = self.run
        need, have = run.cfg.wait_subscribers, run.outbox.outputs_pub.get_subscription_count()
        if not need or have >= need or run.status()[3]:
            return False
        topic = run.outbox.outputs_pub.topic_name
        why = f" ({run.inputs.recorder_error})" if run.inputs.recorder_error else ""
        run.lose_recording(f"recording lost {when}: {have} of {need} subscriber(s) of {topic} left{why}")
        return True

    def cpu_percent(self) -> float:
        """CPU time of the process (all threads) since the first step, in % of one core."""
        cpu, wall_ns = self._cpu_start
        wall = (time.monotonic_ns() - wall_ns) * 1e-9
        return 100.0 * (time.process_time() - cpu) / wall if wall > 0 else float("nan")

    def summary(self) -> str:
        run = self.run
        return summary(run.timing.close(), f"{self.node.get_name()} ({run.cfg.mode}) timing", self.cpu_percent(),
                       run.counts, self._probe_counts(), run.cfg.timer_probe)

    def _entries(self, window: TimingReport, total: TimingReport, final: bool = False) -> list[DiagnosticEntry]:
        _, finished, failed, lost = self.run.status()
        return report_entries(self.node.get_fully_qualified_name(), window, total, self.run.counts,
                              self.cpu_percent(), finished, failed or lost, final, self._probe_counts())

    def _probe_counts(self) -> ProbeCounts | None:
        """The machine's timer floor measured so far (None without a probe)."""
        probe = self.run.kernel.probe
        return probe.counts if probe is not None else None

    def _publish(self, entries: list[DiagnosticEntry]) -> None:
        if self.node.context.ok():
            self.pub.publish(encode_diagnostic_array(self.run.plant.steps * self._dt_ns, entries))
