"""The plant's step policy without the middleware: acceptance, age, hold, fail-safe, road hold,
and the losses that stop a run, each naming when its condition began."""

from __future__ import annotations

import numpy as np
import pytest

from iwm_core.loop.policy import NO_COMMAND, CommandRefusedError, PolicyConfig, StepPolicy

DT_NS = 1_000_000
PASSIVE = np.array([1680.0, 1440.0])


def policy(lockstep: bool = False, timeout_steps: int = 20, road_steps: int = 500,
           stall_ns: int = 10_000_000_000) -> StepPolicy:
    p = StepPolicy(PolicyConfig(DT_NS, timeout_steps, road_steps, stall_ns, lockstep), PASSIVE)
    n = 2000
    p.road.add(np.arange(n, dtype=np.int64) * DT_NS, np.arange(n) * 0.0167, np.zeros(n))
    return p


def command(values: tuple[float, float] = (3000.0, 500.0)) -> np.ndarray:
    return np.array(values)


@pytest.mark.parametrize(("stamp", "newest", "values", "reason"), [
    (5 * DT_NS + 1, 5, (1.0, 1.0), "step grid"),
    (6 * DT_NS, 5, (1.0, 1.0), "no state published yet"),
    (0, 100, (1.0, 1.0), "stale"),
    (5 * DT_NS, 5, (np.nan, 1.0), "non-finite"),
    (5 * DT_NS, 5, (np.inf, 1.0), "non-finite"),
    (0, -1, (1.0, 1.0), "no state published yet"),
])
def test_a_command_that_answers_no_recent_state_is_refused_with_its_reason(stamp: int, newest: int,
                                                                           values: tuple[float, float],
                                                                           reason: str) -> None:
    p = policy()
    with pytest.raises(CommandRefusedError, match=reason):
        p.accept(stamp, command(values), newest)
    assert p.command_step is None and np.array_equal(p.command, PASSIVE)  # nothing in force changed


def test_the_newest_answer_is_in_force_and_older_ones_are_ignored() -> None:
    p = policy()
    assert p.accept(5 * DT_NS, command((3000.0, 500.0)), 5)
    assert not p.accept(4 * DT_NS, command((9.0, 9.0)), 5)  # older than the one in force
    assert not p.accept(5 * DT_NS, command((9.0, 9.0)), 5)  # a repeat
    assert p.command_step == 5 and np.array_equal(p.command, [3000.0, 500.0])


def test_age_hold_and_fail_safe_follow_the_command_timeout() -> None:
    p = policy(timeout_steps=3)
    step = p.next_step(0, 0)
    assert step is not None and step.age == NO_COMMAND and step.fail_safe  # no command yet: passive
    p.accept(0, command(), 0)
    for k, (age, fail_safe) in enumerate([(1, False), (2, False), (3, False), (4, False), (5, True)]):
        step = p.next_step(k, 0)
        assert step is not None and (step.age, step.fail_safe) == (age, fail_safe), k
        assert np.array_equal(step.coefficients, PASSIVE if fail_safe else [3000.0, 500.0])
        p.taken(k, step.z1)


def test_realtime_holds_the_last_height_then_loses_the_road_naming_when_it_began() -> None:
    p = StepPolicy(PolicyConfig(DT_NS, 20, 5, 10**10, False), PASSIVE)
    p.road.add(np.arange(3, dtype=np.int64) * DT_NS, np.arange(3) * 0.0167, np.full(3, 0.02))
    for k in range(2):
        step = p.next_step(k, 0)
        assert step is not None and not step.road_hold
        p.taken(k, step.z1)
    for k in range(2, 7):  # road up to step 2 only: k = 2 lacks k + 1
        step = p.next_step(k, 0)
        assert step is not None and step.road_hold and step.z0 == step.z1 == 0.02
        p.taken(k, step.z1)
    assert p.next_step(7, 0) is None
    assert p.lost is not None and "since t = 0.002 s" in p.lost  # the first hold, not the step it stopped at


def test_lockstep_waits_for_the_road_and_never_holds() -> None:
    p = StepPolicy(PolicyConfig(DT_NS, 20, 5, 10**10, True), PASSIVE)
    p.road.add(np.arange(2, dtype=np.int64) * DT_NS, np.arange(2) * 0.0167, np.zeros(2))
    assert p.next_step(0, 0) is not None
    p.taken(0, 0.0)
    for _ in range(100):
        assert p.next_step(1, 0) is None and p.lost is None


def test_controller_lost_names_the_sim_time_the_fail_safe_began() -> None:
    p = policy(timeout_steps=2, stall_ns=1_000_000_000)
    p.accept(0, command(), 0)
    now = 0
    for k in range(2000):
        now = k * DT_NS  # wall time runs with sim time
        step = p.next_step(k, now)
        if step is None:
            break
        p.taken(k, step.z1)
    assert p.lost is not None and "since t = 0.003 s" in p.lost  # age 4 > 1 + 2 from step 3
    assert k == 1004  # 1 s of wall time on the fail-safe, then stopped


def test_a_steps_timing_entries_follow_the_graph_contracts_names() -> None:
    from iwm_core.loop.policy import Step
    from iwm_msgs_py.graph import APPLIED_TIMING_ENTRIES

    step = Step(0.0, 0.0, command(), age=3, fail_safe=True, road_hold=False)
    values = dict(zip(APPLIED_TIMING_ENTRIES, step.timing(lateness_ns=250_000)))
    assert values == {"command_age": 3.0, "fail_safe": 1.0, "lateness": pytest.approx(250e-6)}
    assert step.timing(lateness_ns=-5)[APPLIED_TIMING_ENTRIES.index("lateness")] == 0.0  # early is on time


def test_a_late_answer_is_covered_by_the_older_answers_prediction_of_its_step() -> None:
    p = policy()
    assert p.accept(5 * DT_NS, command((3000.0, 500.0)), 5, following=command((2500.0, 600.0)))
    fresh = p.next_step(5, 0)
    assert fresh is not None and list(fresh.coefficients) == [3000.0, 500.0] and not fresh.predicted
    late = p.next_step(6, 0)  # the answer to state 6 is not in: the answer to 5's prediction of step 6
    assert late is not None and late.age == 2 and late.predicted and list(late.coefficients) == [2500.0, 600.0]
    older = p.next_step(7, 0)  # two steps late: the command itself is held, as for any law
    assert older is not None and older.age == 3 and not older.predicted and list(older.coefficients) == [3000.0, 500.0]
    assert p.accept(7 * DT_NS, command((1.0, 2.0)), 7)  # a plain command drops the prediction
    assert p.following is None
    with pytest.raises(CommandRefusedError, match="non-finite"):
        p.accept(8 * DT_NS, command(), 8, following=command((np.nan, 1.0)))
