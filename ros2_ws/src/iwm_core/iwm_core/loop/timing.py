"""Per-step timing of the plant loop, measured inside the plant (pure, no rclpy).

For each step the loop records when it began against its deadline t0 + k dt (steady
clock), and for the damper command it applied: its age in steps (1 = it answers the state
published one step before, the fresh case; 0 = no command has arrived yet) and its latency
(from publishing that state to receiving the answer). ``StepTiming`` keeps a window (closed
at every report, about 1 Hz, and added to the whole run), in 1 us histograms: bounded memory
for a run of any length, exact counts, percentiles to 1 us. These are the definitions every
report uses: the plant's summary, its ``/diagnostics`` and ``score --timing`` on a bag
(``iwm_bag.timing``, from the plant's per-step record).

Thresholds (``TimingThresholds``; the levels of ``/diagnostics``), real time:

| check                         | OK          | WARN          | ERROR                 |
|-------------------------------|-------------|---------------|-----------------------|
| real-time factor              | >= 0.999    | >= 0.99       | below                 |
| fresh-command fraction        | >= 99.9 %   | below         | -                     |
| command latency p99           | <= 1000 us  | above         | no command received   |
| fail-safe steps               | 0           | any           | -                     |
| road holds                    | 0           | < 1 %         | >= 1 %                |
| stalls (step > 4 ms late)     | 0           | any           | -                     |

WARN is a run that missed deadlines: stale answers, the fail-safe covering late ones, steps
started late; its data are whole and it goes on. ERROR is what makes a run's result wrong or
ends it: time not kept, the road missing under the wheel, no controller at all (and, in the
plant's whole-run status, an input or the recording lost, or the physics failed), the same
line ``score`` draws between a bag it accepts with warnings and one it calls incomplete. (A
loaded machine put every real-time run at ERROR with 98 % fresh commands while ``score``
called the bag complete: a monitor at red for a run nothing was wrong with.)

Lockstep promises something else: every step applies the answer to the state before it
(the run equals the offline run bit for bit), as fast as the graph goes. It is judged on
that: a step with any other command is an ERROR, a state published again because its
answer was overdue a WARN; speed and latency are reported, not judged.

Histograms end at 20 ms (the last bin holds the rest; the maximum is exact). A step is
late when it begins more than ``late_us`` (500 us, half a period) after its deadline; it
is still taken, the physics does not pause.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

__all__ = ["Histogram", "Level", "StepTiming", "TimingReport", "TimingThresholds", "assess", "assess_lockstep",
           "summary_text"]


class Level(IntEnum):
    """diagnostic_msgs/DiagnosticStatus levels."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(frozen=True)
class TimingThresholds:
    rtf_warn: float = 0.999
    rtf_error: float = 0.99
    fresh_warn: float = 0.999
    latency_p99_warn_us: float = 1000.0
    road_hold_error_fraction: float = 0.01
    late_us: float = 500.0
    stall_us: float = 4000.0


class Histogram:
    """Counts of non-negative values in 1 us bins up to ``limit_us`` (the last bin takes
    everything above); the exact maximum is kept apart."""

    def __init__(self, limit_us: int = 20_000) -> None:
        self.counts: NDArray[np.int64] = np.zeros(limit_us + 1, dtype=np.int64)
        self.count = 0
        self.max = 0.0

    def add(self, value_us: float) -> None:
        v = value_us if value_us > 0.0 else 0.0
        i = int(v)
        self.counts[i if i < self.counts.size else -1] += 1
        self.count += 1
        if v > self.max:
            self.max = v

    def percentiles(self, *qs: float) -> tuple[float, ...]:
        """The ``qs`` percentiles (0-100), each floored to its 1 us bin; NaN when empty."""
        if self.count == 0:
            return tuple(float("nan") for _ in qs)
        # only the bins up to the maximum can hold counts: keep the sum short (the loop's slack)
        top = min(int(self.max), self.counts.size - 1) + 1
        cumulative = np.cumsum(self.counts[:top])
        ranks = [max(int(np.ceil(q / 100.0 * self.count)), 1) for q in qs]
        return tuple(min(float(i), self.max) for i in np.searchsorted(cumulative, ranks).tolist())

    def merge(self, other: Histogram) -> None:
        top = min(int(other.max), self.counts.size - 1) + 1  # the only bins in use
        self.counts[:top] += other.counts[:top]
        self.count += other.count
        self.max = max(self.max, other.max)

    def clear(self) -> None:
        self.counts[:min(int(self.max), self.counts.size - 1) + 1] = 0  # the only bins in use
        self.count = 0
        self.max = 0.0


@dataclass
class _Tally:
    steps: int = 0
    late: int = 0
    stalls: int = 0
    fresh: int = 0
    failsafe: int = 0
    road_holds: int = 0
    refused: int = 0
    wall_start_ns: int = 0
    wall_end_ns: int = 0
    period: Histogram = field(default_factory=Histogram)
    lateness: Histogram = field(default_factory=Histogram)
    latency: Histogram = field(default_factory=Histogram)
    age: Histogram = field(default_factory=lambda: Histogram(100))

    def merge(self, other: _Tally) -> None:
        """Add a closed window to this (the whole run's) tally."""
        for name in ("steps", "late", "stalls", "fresh", "failsafe", "road_holds", "refused"):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        self.wall_end_ns = other.wall_end_ns
        for mine, theirs in ((self.period, other.period), (self.lateness, other.lateness),
                             (self.latency, other.latency), (self.age, other.age)):
            mine.merge(theirs)

    def clear(self, start_ns: int) -> None:
        """Empty, for a new window starting at ``start_ns`` (reuses the histograms' memory)."""
        self.steps = self.late = self.stalls = self.fresh = self.failsafe = self.road_holds = self.refused = 0
        self.wall_start_ns = self.wall_end_ns = start_ns
        for h in (self.period, self.lateness, self.latency, self.age):
            h.clear()


@dataclass(frozen=True)
class TimingReport:
    """Timing of a window or a whole run. Times in us unless named otherwise."""

    steps: int
    sim_time: float  # s
    wall_time: float  # s
    real_time_factor: float
    period_p50: float
    period_p99: float
    period_max: float
    lateness_p99: float
    lateness_max: float
    latency_p50: float
    latency_p99: float
    latency_max: float
    fresh_fraction: float  # of steps, the command applied answered the previous state
    age_max: float  # steps
    late_steps: int
    stalls: int
    failsafe_steps: int
    road_holds: int
    refused_commands: int
    level: Level = Level.OK
    message: str = "ok"

    def key_values(self) -> list[tuple[str, str]]:
        """Named values with units, for diagnostic_msgs/KeyValue."""
        return [
            ("steps", str(self.steps)), ("sim time (s)", f"{self.sim_time:.3f}"),
            ("wall time (s)", f"{self.wall_time:.3f}"), ("real-time factor", f"{self.real_time_factor:.5f}"),
            ("period p50 (us)", f"{self.period_p50:.0f}"), ("period p99 (us)", f"{self.period_p99:.0f}"),
            ("period max (us)", f"{self.period_max:.0f}"), ("lateness p99 (us)", f"{self.lateness_p99:.0f}"),
            ("lateness max (us)", f"{self.lateness_max:.0f}"),
            ("command latency p50 (us)", f"{self.latency_p50:.0f}"),
            ("command latency p99 (us)", f"{self.latency_p99:.0f}"),
            ("command latency max (us)", f"{self.latency_max:.0f}"),
            ("fresh-command fraction", f"{self.fresh_fraction:.5f}"),
            ("command age max (steps)", f"{self.age_max:.0f}"),
            ("late steps", str(self.late_steps)), ("stalls", str(self.stalls)),
            ("fail-safe steps", str(self.failsafe_steps)), ("road holds", str(self.road_holds)),
            ("refused commands", str(self.refused_commands)),
        ]


class StepTiming:
    """Records every step of the loop into the current window; ``report()`` closes the
    window and adds it to the whole run (one tally per step keeps the step cheap)."""

    def __init__(self, dt: float, thresholds: TimingThresholds | None = None, lockstep: bool = False) -> None:
        self.dt = dt
        self.thresholds = thresholds or TimingThresholds()
        self.lockstep = lockstep
        self.reoffers = 0  # lockstep: states published again (whole run)
        self._window = _Tally()
        self._total = _Tally()
        self._last_start_ns = 0

    def start(self, t0_ns: int) -> None:
        """The loop's time origin: step k is due at t0 + k dt."""
        self._window.clear(t0_ns)
        self._total.clear(t0_ns)
        self._last_start_ns = t0_ns

    def resume(self, now_ns: int) -> None:
        """The loop restarts at ``now_ns`` after a pause: the pause is no period."""
        self._last_start_ns = now_ns

    def record_step(self, start_ns: int, deadline_ns: int, age_steps: int, latency_ns: int | None,
                    failsafe: bool, road_hold: bool) -> None:
        lateness_us = (start_ns - deadline_ns) * 1e-3
        t = self._window
        t.steps += 1
        t.wall_end_ns = start_ns
        t.period.add((start_ns - self._last_start_ns) * 1e-3)
        self._last_start_ns = start_ns
        t.lateness.add(lateness_us)
        t.age.add(float(age_steps))
        if latency_ns is not None:
            t.latency.add(latency_ns * 1e-3)
        th = self.thresholds
        t.late += lateness_us > th.late_us
        t.stalls += lateness_us > th.stall_us
        t.fresh += age_steps == 1
        t.failsafe += failsafe
        t.road_holds += road_hold

    def age_counts(self) -> dict[int, int]:
        """Steps per command age (steps; 0: no command yet) over the whole run so far, the
        last age bin holding the rest."""
        counts = self._total.age.counts + self._window.age.counts
        return {int(age): int(n) for age, n in enumerate(counts) if n}

    @property
    def refused(self) -> int:
        """Commands refused in the whole run."""
        return self._total.refused + self._window.refused

    def record_refused(self) -> None:
        self._window.refused += 1

    def report(self, now_ns: int | None = None) -> TimingReport:
        """The current window's report; the window joins the whole run and a new one starts."""
        window = self._window
        report = self._make(window)
        self._total.merge(window)
        window.clear(window.wall_end_ns if now_ns is None else now_ns)
        return report

    def total(self) -> TimingReport:
        """The whole run up to the last closed window."""
        return self._make(self._total)

    def close(self) -> TimingReport:
        """Close the current window and report the whole run."""
        self.report()
        return self.total()

    def _make(self, t: _Tally) -> TimingReport:
        wall = (t.wall_end_ns - t.wall_start_ns) * 1e-9
        sim = t.steps * self.dt
        period, latency = t.period.percentiles(50, 99), t.latency.percentiles(50, 99)
        lateness = t.lateness.percentiles(99)
        report = TimingReport(
            steps=t.steps, sim_time=sim, wall_time=wall, real_time_factor=sim / wall if wall > 0 else float("nan"),
            period_p50=period[0], period_p99=period[1], period_max=t.period.max,
            lateness_p99=lateness[0], lateness_max=t.lateness.max,
            latency_p50=latency[0], latency_p99=latency[1], latency_max=t.latency.max,
            fresh_fraction=t.fresh / t.steps if t.steps else float("nan"), age_max=t.age.max,
            late_steps=t.late, stalls=t.stalls, failsafe_steps=t.failsafe, road_holds=t.road_holds,
            refused_commands=t.refused)
        level, message = assess(report, self.thresholds, self.lockstep, self.reoffers)
        return TimingReport(**{**report.__dict__, "level": level, "message": message})


def assess(r: TimingReport, th: TimingThresholds, lockstep: bool = False, reoffers: int = 0) -> tuple[Level, str]:
    """The worst level of the checks in the module docstring, and what caused it."""
    if r.steps == 0:
        return Level.WARN, "no steps taken"
    if lockstep:
        return assess_lockstep(r, reoffers)
    findings: list[tuple[Level, str]] = []

    def check(value: float, warn: bool, error: bool, text: str) -> None:
        if error:
            findings.append((Level.ERROR, text.format(value)))
        elif warn:
            findings.append((Level.WARN, text.format(value)))

    check(r.real_time_factor, r.real_time_factor < th.rtf_warn, r.real_time_factor < th.rtf_error,
          "real-time factor {:.4f}")
    check(100 * r.fresh_fraction, r.fresh_fraction < th.fresh_warn, False, "fresh commands {:.2f} %")
    lat = r.latency_p99
    if np.isnan(lat):
        findings.append((Level.ERROR, "no command received"))
    else:
        check(lat, lat > th.latency_p99_warn_us, False, "command latency p99 {:.0f} us")
    check(r.failsafe_steps, r.failsafe_steps > 0, False, "{} fail-safe steps")
    check(r.road_holds, r.road_holds > 0, r.road_holds >= th.road_hold_error_fraction * r.steps, "{} road holds")
    check(r.stalls, r.stalls > 0, False, "{} stalls (steps over 4 ms late)")
    if not findings:
        return Level.OK, "on deadline"
    return max(level for level, _ in findings), "; ".join(text for _, text in findings)


def assess_lockstep(r: TimingReport, reoffers: int) -> tuple[Level, str]:
    """Lockstep's promise: every step applied the answer to the state before it."""
    other = r.steps - round(r.fresh_fraction * r.steps)
    if other or r.failsafe_steps or r.road_holds:
        return Level.ERROR, f"{other} steps did not apply the answer to the state before them"
    if reoffers:
        return Level.WARN, f"every step answered; {reoffers} states published again (an answer was overdue)"
    return Level.OK, "every step answered"


def summary_text(r: TimingReport, title: str = "plant timing") -> str:
    """A readable multi-line summary (printed when the plant finishes or is stopped)."""
    return "\n".join([
        f"{title}: {Level(r.level).name} ({r.message})",
        f"  steps            {r.steps} ({r.sim_time:.3f} s of sim time in {r.wall_time:.3f} s of wall time, "
        f"real-time factor {r.real_time_factor:.5f})",
        f"  period           p50 {r.period_p50:.0f} us, p99 {r.period_p99:.0f} us, max {r.period_max:.0f} us",
        f"  lateness         p99 {r.lateness_p99:.0f} us, max {r.lateness_max:.0f} us; "
        f"{r.late_steps} late steps, {r.stalls} stalls",
        f"  command latency  p50 {r.latency_p50:.0f} us, p99 {r.latency_p99:.0f} us, max {r.latency_max:.0f} us",
        f"  fresh commands   {100 * r.fresh_fraction:.3f} % of steps applied the answer to the state before "
        f"(age max {r.age_max:.0f} steps)",
        f"  fail-safe steps  {r.failsafe_steps}; road holds {r.road_holds}; refused commands {r.refused_commands}",
    ])
