"""A decoded run scored: the RMS of SMA, TD, SD and MGD over the run and per segment of the
road (the segments the road node published, or fixed lengths). No rclpy."""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from iwm_bag.decode import BagRun, read_bag
from iwm_core.errors import ConfigError
from iwm_core.physics.metrics import PerformanceRms

__all__ = ["BagScore", "score_bag", "score_run"]

Array = NDArray[np.float64]


MAX_SEGMENTS = 100_000

@dataclass
class BagScore:
    path: Path
    messages: dict[str, int] = field(default_factory=dict)
    overall: PerformanceRms | None = None  # a full car's: its corners pooled (``_rms``)
    outputs: dict[str, float] = field(default_factory=dict)  # RMS of every output by name (a full car's 20)
    segments: list[tuple[float, float, PerformanceRms]] = field(default_factory=list)  # (t0, t1, rms) s
    sim_duration: float = 0.0  # s, from the outputs' stamps
    mean_coefficients: dict[str, float] = field(default_factory=dict)  # N s/m
    complete: bool = True  # the file is whole and the plant's final report says it finished as planned
    file_complete: bool = True  # False when the file ended early (recorder killed) or is damaged
    run_finished: bool | None = None  # the plant's last /diagnostics report: finished, not failed
    # (None: the bag holds no report of the plant)
    damage: str = ""  # why the file could not be read to its end
    unreadable: dict[str, int] = field(default_factory=dict)  # per topic: messages not of its type
    namespace: str = ""  # of the graph scored ("" for the root namespace)
    missing: dict[str, str] = field(default_factory=dict)  # per topic: what the bag lacks, in words
    run: BagRun | None = field(default=None, repr=False)


def _rms(values: Array) -> PerformanceRms:
    """SMA, TD, SD, MGD of the quarter car's columns; a full car's (4 corners x 4 first) pooled
    over its corners: each output's mean square over the four, its root."""
    if not len(values):
        return PerformanceRms.from_array([np.nan] * 4)
    squares = np.mean(values ** 2, axis=0)
    if values.shape[1] > 4:
        squares = squares[:16].reshape(4, 4).mean(axis=0)
    return PerformanceRms.from_array(np.sqrt(squares))


def score_run(run: BagRun, segment_seconds: float | None = None) -> BagScore:
    """RMS of SMA, TD, SD, MGD of a read bag, overall and per segment.

    Parameters
    ----------
    run : BagRun
        ``read_bag``'s result.
    segment_seconds : float, optional
        Also score segments of this many seconds of sim time; default none, the whole run only.

    Returns
    -------
    BagScore
        The RMS (m/s^2, m), messages per topic, completeness and what is missing.
    """
    if segment_seconds is not None and not segment_seconds > 0:
        raise ConfigError(f"segment = {segment_seconds!r} s: must be > 0")
    result = BagScore(run.path, messages=run.messages, file_complete=run.file_complete, damage=run.damage,
                      unreadable=run.unreadable, namespace=run.namespace, run_finished=run.run_finished,
                      complete=run.complete, sim_duration=run.sim_duration, missing=run.missing, run=run)
    # the mean coefficients the plant applied; from the commands of the controller it was
    # bound to (others were refused) when the bag has no /iwm/applied
    if run.coefficients.size:
        result.mean_coefficients = dict(zip(run.dampers, map(float, run.coefficients.mean(axis=0))))
    else:
        bound = (run.plant_report or {}).get("bound controller", "")
        totals: dict[str, float] = {}
        n_commands = 0
        for source, (count, sums) in run.commands_by_source.items():
            if not bound or source == bound:
                for name, value in sums.items():
                    totals[name] = totals.get(name, 0.0) + value
                n_commands += count
        result.mean_coefficients = {k: v / n_commands for k, v in totals.items()} if n_commands else {}
    t, v = run.t, run.outputs
    result.overall = _rms(v)
    if len(v):
        result.outputs = dict(zip(run.output_names, np.sqrt(np.mean(v ** 2, axis=0)).tolist()))
    if segment_seconds:
        if (t[-1] - t[0]) / segment_seconds > MAX_SEGMENTS:
            raise ConfigError(f"segment = {segment_seconds:g} s: more than {MAX_SEGMENTS} segments in "
                              f"{t[-1] - t[0]:g} s of sim time")
        edges = np.arange(t[0], t[-1] + segment_seconds, segment_seconds)
        step = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        for a, b in pairwise(edges):
            inside = (t >= a - 1e-12) & (t < b - 1e-12)
            if inside.any():  # a segment a cut bag holds only part of ends where its data ends
                end = min(float(b), float(t[inside][-1]) + step)
                result.segments.append((float(a), end, _rms(v[inside])))
    return result


def score_bag(path: str | Path, segment_seconds: float | None = None, namespace: str | None = None) -> BagScore:
    """Read a bag and score the graph's outputs in it.

    Parameters
    ----------
    path : str or Path
        A bag folder or an .mcap file.
    segment_seconds : float, optional
        Also score segments of this many seconds of sim time (default none).
    namespace : str, optional
        The graph to score; default the one graph the bag holds.

    Returns
    -------
    BagScore
        As ``score_run``; ConfigError when the bag holds no outputs to score.
    """
    if segment_seconds is not None and not segment_seconds > 0:
        raise ConfigError(f"segment = {segment_seconds!r} s: must be > 0")
    return score_run(read_bag(path, namespace), segment_seconds)
