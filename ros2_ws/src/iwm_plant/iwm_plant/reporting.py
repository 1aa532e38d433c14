"""The plant's reports: ``/diagnostics`` in pieces that fit the loop's slack, the survey of
its inputs made at each report (foreign publishers, name conflicts, floods, a lost recorder),
CPU accounting and the summary printed when it ends. The figures are the node's
``StepTiming``; what the entries say is ``plant_report``'s."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticArray

from iwm_core.loop.timer_probe import ProbeCounts
from iwm_core.loop.timing import TimingReport
from iwm_msgs_py.graph import FLOOD_PER_S, TOPIC_DIAGNOSTICS
from iwm_msgs_py.interfaces import DIAGNOSTICS_QOS
from iwm_msgs_py.wire import encode_diagnostic_array

from .plant_report import DiagnosticEntry, report_entries, summary

if TYPE_CHECKING:
    from .plant_node import PlantNode

__all__ = ["PlantReporter"]



class PlantReporter:
    """Reports of one plant node, every ``diagnostics_period`` of wall time once the clock
    started: ``due`` says when, ``work`` makes the report in three pieces of about 0.1 ms."""

    def __init__(self, node: PlantNode) -> None:
        self.node = node
        self.pub = node.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, DIAGNOSTICS_QOS)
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
        self._next_ns = now_ns + int(self.node.cfg.diagnostics_period * 1e9)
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
        return self.node.clock_started and now_ns >= self._next_ns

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
            self._next_ns = now_ns + int(self.node.cfg.diagnostics_period * 1e9)
            self._pending_window = self.node.timing.report(now_ns)
            self.check_inputs(now_ns)
            return False
        if self._pending_entries is None:
            self._pending_entries = self._entries(self._pending_window, self.node.timing.total())
            return False
        self._publish(self._pending_entries)
        self._pending_window = self._pending_entries = None
        return True

    def final(self) -> None:
        """The whole run's report, once more, when the run ends."""
        total = self.node.timing.close()
        self._publish(self._entries(total, total, final=True))

    def check_inputs(self, now_ns: int) -> None:
        """Other publishers and name conflicts (logged once each), a flood of refused commands
        by sender, a lost recorder (the run goes on; its exit status will be 4).

        Parameters
        ----------
        now_ns : int
            The steady clock now (ns).
        """
        node, counts = self.node, self.node.counts
        for peer in (node.controller, node.road_peer):
            for line in peer.survey(node):
                node.get_logger().warning(line)
        counts.foreign = tuple(sorted(node.controller.others))
        counts.conflicts = tuple(p.name for p in (node.controller, node.road_peer) if p.conflict)
        since, before = self._flood_mark
        seconds = max((now_ns - since) * 1e-9, 1e-3)
        floods = [f"{(n - before.get(s, 0)) / seconds:.0f} refused commands/s from {s or '(unnamed)'}"
                  for s, n in counts.refused_by_source.items() if (n - before.get(s, 0)) / seconds > FLOOD_PER_S]
        counts.flood = "flood: " + ", ".join(floods) if floods else ""
        if floods:
            node.inputs.warn_command(f"{counts.flood} on {node.inputs.command_sub.topic_name}")
        self._flood_mark = (now_ns, dict(counts.refused_by_source))
        if self.recorder_gone(f"at t = {node.plant.time:.3f} s"):
            node.get_logger().error(f"{node.lost}; the run goes on, its exit status will be 4")

    def recorder_gone(self, when: str) -> bool:
        """Fewer outputs subscribers than ``wait_subscribers``: the recording is lost (``node.lost``
        set, exit status 4). True when this call found it.

        Parameters
        ----------
        when : str
            When it was found, for the message (e.g. ``at t = 1.000 s``).

        Returns
        -------
        bool
            The recording was found lost now.
        """
        node = self.node
        need, have = node.cfg.wait_subscribers, node.outbox.outputs_pub.get_subscription_count()
        if not need or have >= need or node.lost:
            return False
        topic = node.outbox.outputs_pub.topic_name
        node.lost = f"recording lost {when}: {have} of {need} subscriber(s) of {topic} left"
        return True

    def cpu_percent(self) -> float:
        """CPU time of the process (all threads) since the first step, in % of one core."""
        cpu, wall_ns = self._cpu_start
        wall = (time.monotonic_ns() - wall_ns) * 1e-9
        return 100.0 * (time.process_time() - cpu) / wall if wall > 0 else float("nan")

    def summary(self) -> str:
        node = self.node
        return summary(node.timing.close(), f"{node.get_name()} ({node.cfg.mode}) timing", self.cpu_percent(),
                       node.counts, self._probe_counts(), node.cfg.timer_probe)

    def _entries(self, window: TimingReport, total: TimingReport, final: bool = False) -> list[DiagnosticEntry]:
        node = self.node
        return report_entries(node.get_fully_qualified_name(), window, total, node.counts, self.cpu_percent(),
                              node.finished, node.failed or node.lost or "", final, self._probe_counts())

    def _probe_counts(self) -> ProbeCounts | None:
        """The machine's timer floor measured so far (None without a probe)."""
        probe = self.node.kernel.probe
        return probe.counts if probe is not None else None

    def _publish(self, entries: list[DiagnosticEntry]) -> None:
        if self.node.context.ok():
            self.pub.publish(encode_diagnostic_array(self.node.plant.steps * self.node.dt_ns, entries))
