"""The machine's timer floor probe: a bare 1 kHz sleep loop, the plant's thread and the benchmark's."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from iwm_core.loop.timer_probe import PERIOD_NS, ProbeCounts, TimerProbe, sleep_loop
from iwm_core.loop.timing import StepTiming
from iwm_plant.plant_report import PlantCounts, summary


def test_the_loop_wakes_at_its_deadlines_never_before() -> None:
    assert TimerProbe.load() is None  # compiled first: the time below is the loop's
    start = time.monotonic_ns()
    late = sleep_loop(200)
    wall = time.monotonic_ns() - start
    assert late.shape == (200,) and late.min() >= 0  # absolute deadlines: never early
    # 200 deadlines 1 ms apart from one period after the call: the loop ends after the last
    assert 200 * PERIOD_NS <= wall < 200 * PERIOD_NS + int(np.max(late)) + 50_000_000


def test_the_loop_runs_without_the_gil() -> None:
    # a Python thread spinning beside it would hold the GIL: a loop that needs it would fall
    # behind by the interpreter's 5 ms switch interval; this one keeps its deadlines
    stop = threading.Event()
    spins = [0]

    def spin() -> None:
        while not stop.is_set():
            spins[0] += 1

    TimerProbe.load()
    thread = threading.Thread(target=spin)
    thread.start()
    try:
        late = sleep_loop(300)
    finally:
        stop.set()
        thread.join()
    assert spins[0] > 0
    assert np.median(late) < 2_000_000, np.median(late)  # holding the GIL would put every wake-up ~5 ms late


def test_counts_take_the_late_wake_ups_by_threshold() -> None:
    counts = ProbeCounts()
    assert np.isnan(counts.late_share)
    counts.add(np.array([0, 400_000, 600_000, 1_000_000, 1_000_001, 9_000_000], np.int64))
    assert (counts.wakeups, counts.late_half_ms, counts.late_1ms) == (6, 4, 2)
    assert counts.late_share == pytest.approx(2 / 6)


def test_the_probe_thread_probes_its_share_of_the_time_and_stops_within_a_burst() -> None:
    probe = TimerProbe(duty=0.5, burst_s=0.1).start()
    assert probe.error is None
    time.sleep(0.55)  # bursts at 0, 0.2, 0.4 s
    start = time.monotonic()
    probe.stop()
    assert time.monotonic() - start < 0.2
    assert probe.counts.wakeups in (200, 300), probe.counts


@pytest.mark.parametrize(("duty", "burst"), [(0.0, 1.0), (1.5, 1.0), (0.5, 0.0)])
def test_a_probe_outside_its_range_is_refused(duty: float, burst: float) -> None:
    with pytest.raises(ValueError, match="duty"):
        TimerProbe(duty, burst)


def test_the_summary_puts_the_machines_share_beside_the_graphs() -> None:
    timing = StepTiming(0.001)
    timing.start(0)
    for k in range(1, 101):
        timing.record_step(k * 1_000_000, k * 1_000_000, 1 if k > 2 else 3, 200_000, False, False)
    counts = ProbeCounts(wakeups=4000, late_half_ms=3, late_1ms=2)
    text = summary(timing.close(), "plant timing", 30.0, PlantCounts(), counts, 0.2)
    assert "2 of 4000 wake-ups > 1 ms late (0.05 %)" in text and "20 % of the run" in text
    assert "the steps not fresh 2.00 %" in text
