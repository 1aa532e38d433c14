"""The plant's step timing and road buffer (pure): percentiles against numpy, levels
against their stated thresholds, every road check refusing what it should."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from iwm_core.loop.road_buffer import RoadBuffer, RoadChunkError
from iwm_core.loop.timing import Histogram, Level, StepTiming, summary_text

DT_NS = 1_000_000


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(min_value=0.0, max_value=19_999.0), min_size=1, max_size=400))
def test_histogram_percentiles_match_numpy_to_a_bin(values: list[float]) -> None:
    h = Histogram()
    for v in values:
        h.add(v)
    for q, ours in zip((50, 99), h.percentiles(50, 99)):
        exact = float(np.percentile(values, q, method="inverted_cdf"))
        assert exact - 1.0 < ours <= exact  # floored to its 1 us bin
    assert h.max == max(values)


def _run(timing: StepTiming, steps: int, lateness_ns: int = 20_000, age: int = 1, latency_ns: int = 300_000) -> None:
    for k in range(1, steps + 1):
        timing.record_step(k * DT_NS + lateness_ns, k * DT_NS, age, latency_ns, age > 20, False)


def test_a_clean_run_is_ok_and_its_figures_are_exact() -> None:
    timing = StepTiming(1e-3)
    timing.start(0)
    _run(timing, 2000)
    report = timing.close()
    assert report.level == Level.OK and report.steps == 2000 and report.fresh_fraction == 1.0
    assert report.period_p50 == 1000.0 and report.latency_p99 == 300.0 and report.late_steps == 0
    assert abs(report.real_time_factor - 2.0 / (2.0 + 20e-6)) < 1e-12
    text = summary_text(report)
    assert "OK" in text and "fresh commands   100.000 %" in text


def test_stale_commands_and_late_steps_raise_the_level() -> None:
    timing = StepTiming(1e-3)
    timing.start(0)
    _run(timing, 995)
    _run(timing, 5, age=2)  # 0.5 % not fresh: WARN (>= 99 %)
    assert timing.report().level == Level.WARN
    _run(timing, 980)
    _run(timing, 20, age=3)  # 2 % not fresh: still WARN, deadlines missed, nothing lost
    window = timing.report()
    assert window.level == Level.WARN and "fresh commands 98.00 %" in window.message
    _run(timing, 10, lateness_ns=5_000_000)  # 5 ms late: stalls, counted as late too
    window = timing.report()
    assert window.stalls == 10 and window.late_steps == 10 and "stalls" in window.message
    total = timing.close()
    assert total.steps == 2010 and total.stalls == 10  # the windows add up to the run


def test_no_command_at_all_is_an_error() -> None:
    timing = StepTiming(1e-3)
    timing.start(0)
    for k in range(1, 101):
        timing.record_step(k * DT_NS, k * DT_NS, 99, None, True, False)
    report = timing.close()
    assert report.level == Level.ERROR and "no command received" in report.message
    assert report.failsafe_steps == 100


def _chunk(first: int, heights: list[float], spacing: float = 0.0167) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = len(heights)
    times = np.arange(first, first + n, dtype=np.int64) * DT_NS
    return times, np.arange(first, first + n) * spacing, np.array(heights, float)


def test_road_buffer_takes_ordered_chunks_and_ignores_a_replay() -> None:
    road = RoadBuffer(DT_NS)
    assert road.add(*_chunk(0, [0.0, 0.001, 0.002])) == 3
    assert road.add(*_chunk(2, [0.002, 0.003])) == 1  # overlap with the same heights: fine
    road.pop(0)
    road.pop(1)
    assert road.add(*_chunk(0, [0.0, 0.001, 0.002, 0.003])) == 0  # a latched replay of the past
    assert 0 not in road and road[3] == 0.003


@pytest.mark.parametrize(("chunk", "reason"), [
    ((np.zeros(0, np.int64), np.zeros(0), np.zeros(0)), "empty"),
    (_chunk(0, [0.0, float("nan")]), "non-finite"),
    ((np.array([0, 1_500_000]), np.array([0.0, 0.01]), np.zeros(2)), "grid"),
    ((np.array([2, 1]) * DT_NS, np.array([0.0, 0.01]), np.zeros(2)), "increasing order"),
    ((np.array([0, 2]) * DT_NS, np.array([0.0, 0.01]), np.zeros(2)), "increasing order"),
    (_chunk(0, [0.0, 1000.0]), "height"),
    (_chunk(0, [0.0, 0.5]), "slope"),
    ((np.array([0, 1]) * DT_NS, np.array([0.01, 0.0]), np.zeros(2)), "distances"),
])
def test_road_buffer_refuses_bad_chunks(chunk: tuple[np.ndarray, np.ndarray, np.ndarray], reason: str) -> None:
    with pytest.raises(RoadChunkError, match=reason):
        RoadBuffer(DT_NS).add(*chunk)


def test_road_buffer_refuses_a_second_profile_over_the_first() -> None:
    road = RoadBuffer(DT_NS)
    road.add(*_chunk(0, [0.0, 0.001, 0.002]))
    with pytest.raises(RoadChunkError, match="overlaps"):
        road.add(*_chunk(1, [0.005, 0.006]))
    assert road[1] == 0.001  # the buffered road is untouched


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=20),
       st.integers(min_value=-5, max_value=5))
def test_road_buffer_accepts_only_what_it_can_step_on(heights: list[float], first: int) -> None:
    road = RoadBuffer(DT_NS)
    road.consumed = 0
    try:
        road.add(*_chunk(max(first, 0), heights))
    except RoadChunkError:
        assert not road.heights  # refused whole
        return
    values = np.array(list(road.heights.values()))
    assert values.size == len(heights) and np.all(np.isfinite(values)) and np.all(np.abs(values) <= 10.0)


def test_the_bags_real_time_factor_counts_from_the_first_step_not_the_start_up_wait() -> None:
    from pathlib import Path

    from iwm_bag.decode import COMMAND_TOPIC, OUTPUTS_TOPIC, STATE_TOPIC, BagRun
    from iwm_bag.timing import timing_of

    dt, wait, steps = 1_000_000, 900_000_000, 2000  # ns: 1 ms steps, a 0.9 s wait for the first answer
    # state 0 offered at 0, 50 ms, ... until its answer; stepping starts then at exactly real time
    offers = np.arange(0, wait + 1, 50_000_000)
    states = [(0, int(t)) for t in offers] + [(k * dt, wait + k * dt) for k in range(1, steps)]
    answers = [(k * dt, wait + k * dt + 300_000) for k in range(steps)]
    run = BagRun(path=Path("x"), arrivals={STATE_TOPIC: np.array(states, np.int64),
                                           COMMAND_TOPIC: np.array(answers, np.int64),
                                           OUTPUTS_TOPIC: np.zeros((0, 2), np.int64)})
    timing = timing_of(run)
    assert timing.real_time_factor == pytest.approx(1.0, abs=1e-9)  # counted from state 0: 0.69
    assert timing.start_wait_s == pytest.approx(0.9, abs=1e-9)


def test_a_segment_of_a_cut_bag_ends_where_its_data_ends() -> None:
    from pathlib import Path

    from iwm_bag.decode import BagRun
    from iwm_bag.scoring import score_run

    t = np.arange(4400) * 1e-3  # 4.4 s of a 10 s run, 1 ms steps
    run = BagRun(path=Path("x"), t=t, outputs=np.ones((t.size, 4)))
    segments = score_run(run, segment_seconds=2.0).segments
    assert [(round(a, 6), round(b, 6)) for a, b, _ in segments] == [(0.0, 2.0), (2.0, 4.0), (4.0, 4.4)]


def test_missed_deadlines_are_a_warning_a_fault_is_an_error() -> None:
    """The plant's whole-run status: a run that kept everything but missed deadlines (2 %
    stale, the fail-safe covering some) is WARN, as score accepts its bag; a lost input or
    recording makes it ERROR whatever the timing."""
    from iwm_plant.plant_report import PlantCounts, report_entries

    timing = StepTiming(1e-3)
    timing.start(0)
    _run(timing, 980)
    _run(timing, 20, age=30)  # answers 30 steps old: the fail-safe covered them
    total = timing.close()
    assert total.failsafe_steps == 20 and total.level == Level.WARN, total.message
    entries = report_entries("/iwm_plant", total, total, PlantCounts(), 30.0, True, "")
    assert entries[1][0] == Level.WARN, entries[1][2]
    lost = report_entries("/iwm_plant", total, total, PlantCounts(), 30.0, False, "recording lost at t = 1.000 s")
    assert lost[1][0] == Level.ERROR and "recording lost" in lost[1][2]
