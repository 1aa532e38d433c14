"""Timing of a recorded run, from its bag alone (pure, no rclpy).

The recorder stamps every message with its arrival time (log time, wall clock, ns); the
state and command messages carry the sim time of the state (their header stamp). From these:

- real-time factor: sim time spanned by the states over the wall time they took to arrive,
  from state 1 on (the outputs when a bag has no states): state 0 is offered again until its
  first answer arrives, when the plant's clock starts (its t0), so counting from its first
  arrival would charge the start-up wait to the loop; that wait is ``start_wait_s``;
- state period: intervals between the arrivals of consecutive states (p50/p99/max, us);
- command latency: arrival of the command answering state k minus arrival of state k;
- answered before the next: states whose answer reached the recorder before the next state
  did (a bound on what the plant sees, through the recorder's own delivery delay).

The fresh-command fraction is the plant's definition, the same as in its summary and on
``/diagnostics`` (``iwm_core.loop.timing``): steps whose applied command answers the state
just before (age 1), from the plant's per-step record (``/iwm/applied``), with the age of the
command applied at each step, fail-safe steps, and each step's lateness against its deadline.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from iwm_bag.decode import COMMAND_TOPIC, OUTPUTS_TOPIC, STATE_TOPIC, BagRun, read_bag

__all__ = ["LATE_S", "BagTiming", "bag_timing", "timing_of"]

LATE_S = 500e-6  # a step that begins more than half a period after its deadline is late (the plant's rule)


@dataclass
class BagTiming:
    messages: dict[str, int] = field(default_factory=dict)
    real_time_factor: float = float("nan")
    start_wait_s: float = float("nan")  # first arrival of state 0 to that of state 1, less a step: the start-up wait
    period_us: tuple[float, float, float] = (float("nan"),) * 3  # p50, p99, max
    latency_us: tuple[float, float, float] = (float("nan"),) * 3
    fresh_fraction: float = float("nan")  # of steps, the applied command answered the state before (the plant's)
    answered_before_next: float = float("nan")  # of states, answered before the next arrived (recorder)
    diagnostics: dict[str, dict[str, str]] = field(default_factory=dict)  # last status per name
    complete: bool = True
    latencies_us: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0), repr=False)  # per answered state
    # from the plant's per-step record (/iwm/applied); empty for a bag without it
    steps: int = 0
    command_age_counts: dict[int, int] = field(default_factory=dict)  # age (steps) -> steps applied at that age
    fail_safe_steps: int = 0
    late_steps: int = 0
    lateness_us: tuple[float, float, float] = (float("nan"),) * 3


def _percentiles(values_us: NDArray[np.float64]) -> tuple[float, float, float]:
    if values_us.size == 0:
        return (float("nan"),) * 3
    return float(np.percentile(values_us, 50)), float(np.percentile(values_us, 99)), float(values_us.max())


def timing_of(run: BagRun) -> BagTiming:
    """The loop's timing figures from a read bag, with the plant's definitions.

    Parameters
    ----------
    run : BagRun
        ``read_bag``'s result.

    Returns
    -------
    BagTiming
        Real-time factor, period and latency percentiles (us), fresh fraction, command ages,
        fail-safe steps, lateness, from the recorder's arrival times and the applied record.
    """
    result = BagTiming(messages=run.messages, diagnostics=run.diagnostics, complete=run.file_complete)
    # by the states (one a step, sent as it is made); the outputs arrive in batches of
    # record_every steps, so their arrivals say when a batch was full, not when a step was taken
    outputs = run.arrivals[OUTPUTS_TOPIC]
    states = run.arrivals[STATE_TOPIC]
    if len(states) > 1:
        states = states[np.argsort(states[:, 0], kind="stable")]
        # a re-offered state (lockstep) counts once, at its first arrival
        _, first = np.unique(states[:, 0], return_index=True)
        states = states[first]
    paced = states if len(states) > 1 else outputs
    if len(states) > 2 and states[0, 0] < states[1, 0]:  # stepping began when state 0 was answered
        step_ns = states[1, 0] - states[0, 0]
        result.start_wait_s = max(float(states[1, 1] - states[0, 1] - step_ns) * 1e-9, 0.0)
        paced = states[1:]
    if len(paced) > 1:
        sim = paced[:, 0].max() - paced[:, 0].min()
        wall = paced[:, 1].max() - paced[:, 1].min()
        result.real_time_factor = float(sim / wall) if wall > 0 else float("nan")
    if len(states) > 1:
        result.period_us = _percentiles(np.diff(states[:, 1]) * 1e-3)
        answers: dict[int, int] = {}
        for stamp, arrived in run.arrivals[COMMAND_TOPIC]:
            answers.setdefault(int(stamp), int(arrived))  # the first answer to each state
        got = np.array([answers.get(int(s), -1) for s in states[:, 0]], dtype=np.int64)
        answered = got >= 0
        result.latencies_us = ((got - states[:, 1])[answered] * 1e-3).astype(np.float64)
        result.latency_us = _percentiles(result.latencies_us)
        # fresh: the answer to state k came before state k+1 (the last state has no successor)
        before_next = answered[:-1] & (got[:-1] < states[1:, 1])
        result.answered_before_next = float(before_next.mean())
    if run.command_age.size:
        result.steps = int(run.command_age.size)
        ages, counts = np.unique(run.command_age.astype(np.int64), return_counts=True)
        result.command_age_counts = {int(a): int(c) for a, c in zip(ages, counts)}
        result.fresh_fraction = result.command_age_counts.get(1, 0) / result.steps
        result.fail_safe_steps = int(run.fail_safe.sum())
        result.late_steps = int((run.lateness > LATE_S).sum())
        result.lateness_us = _percentiles(run.lateness * 1e6)
    return result


def bag_timing(path: str | Path, namespace: str | None = None) -> BagTiming:
    """The loop's timing figures of the run recorded in a bag.

    Parameters
    ----------
    path : str or Path
        A bag folder or an .mcap file.
    namespace : str, optional
        The graph; default the one graph the bag holds.

    Returns
    -------
    BagTiming
        As ``timing_of``.
    """
    return timing_of(read_bag(path, namespace))
