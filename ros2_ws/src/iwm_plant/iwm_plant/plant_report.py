"""The plant's reports: ``/diagnostics`` entries (last period, whole run) and the summary
printed when it ends. The figures are ``StepTiming``'s; the counts are the node's."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from iwm_core.loop.timer_probe import ProbeCounts
from iwm_core.loop.timing import Level, TimingReport, summary_text
from iwm_core.physics.metrics import PerformanceRms
from iwm_core.physics.models import OUTPUT_NAMES
from iwm_msgs_py.graph import WHOLE_RUN_REPORT, WINDOW_REPORT

__all__ = ["DiagnosticEntry", "PlantCounts", "done_table", "report_entries"]

DiagnosticEntry = tuple[int, str, str, str, list[tuple[str, str]]]  # level, name, message, hardware id, values
UNITS = {"SMA": "m/s^2", "TD": "m", "SD": "m", "MGD": "m"}


@dataclass
class PlantCounts:
    """What the plant did besides its timing: messages published per topic (resolved name),
    refusals by reason and sender, its peers."""

    published: dict[str, int] = field(default_factory=dict)
    road_refused: int = 0
    refused_by_source: dict[str, int] = field(default_factory=dict)  # commands refused, by sender
    reoffers: int = 0
    predicted: int = 0  # late steps covered by the older answer's prediction of them
    controller: str = ""
    road: str = ""
    foreign: tuple[str, ...] = ()
    conflicts: tuple[str, ...] = ()
    flood: str = ""  # the last window's flood of refused commands, by sender ("" for none)
    unnamed: str = "(unnamed)"  # how a sender without a frame id is named (its node, found by discovery)

    def refuse(self, source: str) -> None:
        """One command refused from ``source`` (a sender other than the plant's controller).

        Parameters
        ----------
        source : str
            The sender's name (its frame id; ``(unnamed)`` when empty).
        """
        self.refused_by_source[source] = self.refused_by_source.get(source, 0) + 1


def probe_values(probe: ProbeCounts | None) -> list[tuple[str, str]]:
    """The machine's timer floor measured beside the run (``TimerProbe``), as report values."""
    if probe is None:
        return []
    return [("machine timer wake-ups probed", str(probe.wakeups)),
            ("machine timer wake-ups > 1 ms late", str(probe.late_1ms)),
            ("machine timer wake-ups > 0.5 ms late", str(probe.late_half_ms))]


def report_entries(name: str, window: TimingReport, total: TimingReport, counts: PlantCounts, cpu: float,
                   finished: bool, failed: str, final: bool = False,
                   probe: ProbeCounts | None = None) -> list[DiagnosticEntry]:
    """The two statuses of a report: the last period's timing, the whole run's with counts
    and the machine's timer floor beside it (``final``: the report made when the run ended,
    not one made while it ran).

    Parameters
    ----------
    name : str
        The plant's fully qualified name (the statuses' prefix).
    window : TimingReport
        The last report period's timing.
    total : TimingReport
        The whole run's.
    counts : PlantCounts
        The plant's counts (steps, published, refused, ...).
    cpu : float
        The process's CPU share of one core over the run.
    finished : bool
        The run has reached its duration.
    failed : str
        Why the run failed (empty: it did not).
    final : bool, optional
        The report made at the end of the run.
    probe : ProbeCounts, optional
        The machine's timer floor measured beside the run.

    Returns
    -------
    list of DiagnosticEntry
        The two statuses.
    """
    findings = [*(f"two nodes named {c}" for c in counts.conflicts), *([counts.flood] if counts.flood else [])]
    # a fault (an input or the recording lost, the physics failed) is an ERROR whatever the timing
    level = max(int(total.level), int(Level.WARN) if findings else 0, int(Level.ERROR) if failed else 0)
    message = "; ".join([total.message, *findings, *([failed] if failed else [])])
    return [(int(window.level), f"{name}{WINDOW_REPORT}", window.message, name, window.key_values()),
            (level, f"{name}{WHOLE_RUN_REPORT}", message, name,
             [*total.key_values(), ("road chunks refused", str(counts.road_refused)),
              ("late steps on a prediction", str(counts.predicted)),
              *((f"published {topic}", str(n)) for topic, n in counts.published.items()),
              ("cpu (% of a core)", f"{cpu:.0f}"), ("finished", str(finished)), ("failed", failed),
              ("final", str(final)),
              ("bound controller", counts.controller), ("bound road node", counts.road),
              ("foreign command publishers", " ".join(counts.foreign)),
              ("refused commands by sender", ", ".join(f"{s or counts.unnamed} {n}"
                                                       for s, n in sorted(counts.refused_by_source.items()))),
              ("name conflicts", " ".join(counts.conflicts)),
              ("state re-offers", str(counts.reoffers)), *probe_values(probe)])]


def done_table(steps: int, sim_time: float, rms: PerformanceRms) -> str:
    """The plant's last line of a finished run: the RMS of the four outputs, readable.

    Parameters
    ----------
    steps : int
        Steps taken.
    sim_time : float
        Sim time reached (s).
    rms : PerformanceRms
        The run's RMS.

    Returns
    -------
    str
        The line.
    """
    values = rms.as_dict()
    cells = "  ".join(f"{k} {values[k]:.4g} {UNITS[k]}" for k in OUTPUT_NAMES)
    return f"done: {steps} steps ({sim_time:.3f} s of sim time); RMS {cells}"


def car_done_table(steps: int, sim_time: float, names: tuple[str, ...], rms: np.ndarray) -> str:
    """The full car's last line: each corner's SMA, the body's modes and the seat (RMS)."""
    value = dict(zip(names, rms.tolist()))
    corners = " ".join(f"{c} {value[f'{c}.SMA']:.4g}" for c in ("fl", "fr", "rl", "rr"))
    return (f"done: {steps} steps ({sim_time:.3f} s of sim time); RMS SMA {corners} m/s^2, heave "
            f"{value['heave_acc']:.4g} m/s^2, pitch {value['pitch_acc']:.4g} rad/s^2, roll {value['roll_acc']:.4g} "
            f"rad/s^2, seat {value['seat_acc']:.4g} m/s^2")


def summary(total: TimingReport, title: str, cpu: float, counts: PlantCounts, probe: ProbeCounts | None = None,
            duty: float = 0.0) -> str:
    """The readable timing summary printed when the plant ends (also on Ctrl-C)."""
    lines = [summary_text(total, title), f"  cpu              {cpu:.0f} % of a core",
             "  published        " + ", ".join(f"{t} {n}" for t, n in counts.published.items())]
    if probe is not None and probe.wakeups and total.steps:
        lines.append(f"  machine timer    {probe.late_1ms} of {probe.wakeups} wake-ups > 1 ms late "
                     f"({100 * probe.late_share:.2f} %), a bare 1 kHz sleep loop in a thread of the plant, "
                     f"{100 * duty:.0f} % of the run; the steps not fresh {100 * (1 - total.fresh_fraction):.2f} %")
    if counts.refused_by_source:
        lines.append("  refused from     " + ", ".join(f"{s or counts.unnamed} {n}"
                                                      for s, n in sorted(counts.refused_by_source.items())))
    return "\n".join(lines)
