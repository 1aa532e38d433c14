"""Whole runs and batches of the plant over a road, built on ``batch_kernel.run_batch``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from iwm_core.control.law_ids import LAW_IDS, PASSIVE, actuation_of
from iwm_core.control.spec import Control
from iwm_core.errors import ConfigError
from iwm_core.lazy import lazy_module
from iwm_core.physics.metrics import PerformanceRms
from iwm_core.physics.parameters import SuspensionParameters
from iwm_core.physics.plant import KernelArrays, PlantConfig, check_step_stability
from iwm_core.physics.preview_sensor import sensed_heights
from iwm_core.physics.roads import DriveSegment, RoadProfile

if TYPE_CHECKING:
    from iwm_core.physics import kernel
    from iwm_core.sim import batch_kernel
else:  # numba and the compiled kernel load on the first step, not on import (see iwm_core.lazy)
    kernel = lazy_module("iwm_core.physics.kernel")
    batch_kernel = lazy_module("iwm_core.sim.batch_kernel")

__all__ = ["BatchResult", "RunResult", "Segment", "check_actuation", "run", "run_batch", "run_mixed", "segments_for"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Segment:
    """A named stretch of a run: steps [start, end)."""

    name: str
    start: int
    end: int


def segments_for(drive: Sequence[DriveSegment], dt: float) -> tuple[Segment, ...]:
    """Step ranges of consecutive drive segments.

    Parameters
    ----------
    drive : sequence of DriveSegment
        Road class and duration (s) of each segment.
    dt : float
        Step (s).

    Returns
    -------
    tuple of Segment
        Each segment's name and [start, end) steps.
    """
    out: list[Segment] = []
    start = 0
    for seg in drive:
        end = start + int(round(seg.duration / dt))
        out.append(Segment(seg.road_class, start, end))
        start = end
    return tuple(out)


@dataclass(frozen=True)
class RunResult:
    """One run: RMS per segment and over the whole run, and the recorded signals."""

    dt: float
    segments: tuple[Segment, ...]
    segment_rms: tuple[PerformanceRms, ...]
    overall: PerformanceRms
    outputs: Array  # (n_steps, 4): SMA, TD, SD, MGD at t_k
    coefficients: Array  # (n_steps, n_dampers) commanded (N s/m)
    status: int  # kernel.OK, GAP_CLOSED or NOT_FINITE
    steps_done: int  # steps taken; the recorded signals stop there on a failure
    forces: Array | None = None  # (n_steps, n_dampers) each slot's force at t_k (N, limited to f_max)
    velocities: Array | None = None  # (n_steps, n_dampers) its relative velocity at t_k (m/s)

    @property
    def failure_time(self) -> float | None:
        """Time (s) of the step that failed, None when the run completed."""
        return None if self.status == kernel.OK else (self.steps_done - 1) * self.dt

    @property
    def times(self) -> Array:
        return np.arange(self.outputs.shape[0], dtype=np.float64) * self.dt


@dataclass(frozen=True)
class BatchResult:
    segment_rms: Array  # (B, n_segments, 4)
    overall: Array  # (B, 4)
    status: NDArray[np.int64]  # (B,)


def _preview_arrays(arrays: Sequence[KernelArrays], roads: Array, road_of: NDArray[np.int64], dt: float,
                    control: Sequence[Control]) -> tuple[Array, NDArray[np.uint8], Array]:
    """The kernel's optional preview (B, n_steps + 1, dampers + 1), late (B, n_steps) and lag
    (B,) arrays, each empty when no run needs it."""
    from iwm_core.control.preview import feedforward

    n_cand, n_steps = len(control), roads.shape[1] - 1
    n_damp = arrays[0].damper_ends.shape[0]
    previewed = [b for b, c in enumerate(control) if c.heights is not None]
    preview = np.zeros((n_cand if previewed else 0, n_steps + 1, n_damp + 1))
    for b in previewed:
        c, a = control[b], arrays[b]
        assert c.heights is not None
        sensed = sensed_heights(roads[road_of[b]], c.sensor, a.speed, dt, c.heights.shape[1], int(road_of[b]))
        preview[b] = feedforward(sensed, c.heights, n_steps)
    lates = [b for b, c in enumerate(control) if c.late_share > 0]
    late = np.zeros((n_cand if lates else 0, n_steps), np.uint8)
    for b in lates:
        rng = np.random.default_rng([control[b].late_seed, int(road_of[b])])
        late[b] = rng.random(n_steps) < control[b].late_share
    lag = np.array([a.damper_lag for a in arrays], float)
    return preview, late, lag


def _stack(arrays: Sequence[KernelArrays], name: str) -> Array:
    return np.ascontiguousarray(np.stack([getattr(a, name) for a in arrays]))


def _batch_physics(arrays: Sequence[KernelArrays]) -> kernel.BatchPhysics:
    shared = arrays[0].physics()
    first = arrays[0]
    if any(a.gap != first.gap or not np.array_equal(a.radial_weights, first.radial_weights) for a in arrays[1:]):
        raise ConfigError("batch: all candidates must share one motor (SRM parameters)")
    return kernel.BatchPhysics(**{**shared._asdict(), "inv_mass": _stack(arrays, "inv_mass"),
                                  "spring_k": _stack(arrays, "spring_k"),
                                  "force_limit": _stack(arrays, "force_limit"),
                                  "tab_rate": np.array([a.tab_rate for a in arrays], float)})


def _road_samples(road: RoadProfile | Array, speed: float, dt: float, n_steps: int) -> Array:
    if isinstance(road, RoadProfile):
        return road.sample(speed, dt, n_steps)
    samples: Array = np.ascontiguousarray(road, dtype=np.float64)
    if samples.shape != (n_steps + 1,):
        raise ConfigError(f"road samples: need {n_steps + 1} heights, got {samples.shape}")
    return samples


def check_actuation(configs: Sequence[PlantConfig], control: Sequence[Control]) -> None:
    """Refuse a law on damper slots of another kind: a force law needs ``actuation`` "force",
    a semi-active law a semi-active plant (passive runs on either).

    Parameters
    ----------
    configs, control : sequences of PlantConfig and Control
        One of each per run.
    """
    names = {v: k for k, v in LAW_IDS.items()}
    for config, c in zip(configs, control):
        if c.law != PASSIVE and actuation_of(c.law) != config.actuation:
            raise ConfigError(f"law {names.get(c.law, c.law)} commands {actuation_of(c.law)} slots; the plant's "
                              f"actuation is {config.actuation}")


_Executed = tuple[Array, Array, NDArray[np.int64], NDArray[np.int64], Array, Array, Array, Array]


def _execute(arrays: Sequence[KernelArrays], roads: Array, road_of: NDArray[np.int64], dt: float,
             segments: tuple[Segment, ...], control: Sequence[Control], record: bool, block: int | None = None
             ) -> _Executed:
    """The kernel batch: candidate b with ``arrays[b]`` and ``control[b]`` on ``roads[road_of[b]]``,
    in blocks of ``block`` lanes (default ``batch_kernel.block_size``'s; the results do not depend on it).
    The candidates run grouped by law, so that a block is mostly of one law (its commands one
    SIMD loop, not a law per lane: in a study alternating passive and hybrid the kernel took
    0.62 s instead of 0.83 s, benchmarks/sweep_speed.py);
    the results come back in the order given."""
    order = np.argsort(np.array([c.law for c in control], dtype=np.int64), kind="stable")
    if road_of.shape != (len(control),) or np.array_equal(order, np.arange(order.size)):
        return _execute_in_order(arrays, roads, road_of, dt, segments, control, record, block)
    grouped = _execute_in_order([arrays[i] for i in order], roads, road_of[order], dt, segments,
                                [control[i] for i in order], record, block)
    back = np.argsort(order)
    seg_rms, overall, status, done, rec_out, rec_c, rec_f, rec_v = grouped
    return (seg_rms[back], overall[back], status[back], done[back], rec_out[back], rec_c[back], rec_f[back],
            rec_v[back])


def _execute_in_order(arrays: Sequence[KernelArrays], roads: Array, road_of: NDArray[np.int64], dt: float,
                      segments: tuple[Segment, ...], control: Sequence[Control], record: bool,
                      block: int | None = None) -> _Executed:
    """``_execute`` with the candidates in the order given."""
    n_steps = roads.shape[1] - 1
    first = arrays[0]
    n_cand, n = len(arrays), first.inv_mass.size
    if any(a.inv_mass.size != n for a in arrays):
        raise ConfigError("batch: all parameter sets must be of one model")
    if segments[-1].end != n_steps:
        raise ConfigError(f"segments end at step {segments[-1].end}, the road has {n_steps}")
    if road_of.shape != (n_cand,) or (n_cand and not 0 <= road_of.min() <= road_of.max() < roads.shape[0]):
        raise ConfigError(f"batch: each of the {n_cand} candidates needs one of the {roads.shape[0]} roads")
    state0 = np.zeros((n_cand, 2 * n))
    state0[:, :n] = roads[road_of, 0][:, None]
    n_gains = max([len(c.gains) for c in control] + [1])
    gains = np.zeros((n_cand, n_gains))
    for b, c in enumerate(control):
        gains[b, :len(c.gains)] = c.gains
    delays = {c.delay_steps for c in control}
    if len(delays) != 1:
        raise ConfigError("batch: one delay of the state for all candidates")
    n_damp = first.damper_ends.shape[0]
    sums = np.zeros((n_cand, len(segments), kernel.N_OUTPUTS))
    rec_len = n_steps if record else 0
    rec_out = np.zeros((n_cand, rec_len, kernel.N_OUTPUTS))
    rec_c = np.zeros((n_cand, rec_len, n_damp))
    rec_f = np.zeros((n_cand, rec_len, n_damp))
    rec_v = np.zeros((n_cand, rec_len, n_damp))
    status = np.zeros(n_cand, dtype=np.int64)
    steps_done = np.zeros(n_cand, dtype=np.int64)
    ends = np.array([s.end for s in segments], dtype=np.int64)
    laws = np.array([c.law for c in control], dtype=np.int64)
    batch_control = batch_kernel.BatchControl(laws, gains, delays.pop(), _stack(arrays, "passive"),
                                        _stack(arrays, "c_min"), _stack(arrays, "c_max"),
                                        *_preview_arrays(arrays, roads, road_of, dt, control))
    written = batch_kernel.BatchRecord(ends, sums, rec_out, rec_c, rec_f, rec_v, status, steps_done)
    batch_kernel.run_batch(state0, roads, road_of, dt, _batch_physics(arrays), batch_control, written,
                     block or batch_kernel.block_size(n_cand))
    lengths = np.array([s.end - s.start for s in segments], float)
    seg_rms = np.sqrt(sums / lengths[None, :, None])
    overall = np.sqrt(sums.sum(axis=1) / n_steps)
    failed = status != kernel.OK
    seg_rms[failed] = np.inf
    overall[failed] = np.inf
    return seg_rms, overall, status, steps_done, rec_out, rec_c, rec_f, rec_v


def run(config: PlantConfig, road: RoadProfile | Array, *, duration: float,
        segments: tuple[Segment, ...] | None = None, control: Control = Control(),
        record: bool = True) -> RunResult:
    """Simulate a run from static equilibrium on the road.

    Parameters
    ----------
    config : PlantConfig
        Model, motor, speed, dt and damper limits.
    road : RoadProfile or ndarray
        A profile, or its heights (m) at the steps' ends (n_steps + 1 of them).
    duration : float
        Seconds of sim time.
    segments : tuple of Segment, optional
        Step ranges to score separately; default the whole run.
    control : Control, default passive
        The law, its gains and the delay of the state it sees.
    record : bool, default True
        Keep the per-step outputs and coefficients.

    Returns
    -------
    RunResult
        RMS per segment and overall, the recorded signals, the status.
    """
    if not np.isfinite(duration) or duration <= 0:
        raise ConfigError(f"duration = {duration!r} s: must be > 0")
    n_steps = int(round(duration / config.dt))
    samples = _road_samples(road, config.speed, config.dt, n_steps)
    segs = segments or (Segment("all", 0, n_steps),)
    check_actuation([config], [control])
    arrays = KernelArrays.from_config(config)
    seg_rms, overall, status, done, rec_out, rec_c, rec_f, rec_v = _execute(
        [arrays], samples[None, :], np.zeros(1, np.int64), config.dt, segs, [control], record)
    n = done[0]
    return RunResult(config.dt, segs, tuple(PerformanceRms.from_array(r) for r in seg_rms[0]),
                     PerformanceRms.from_array(overall[0]), rec_out[0, :n], rec_c[0, :n], int(status[0]), int(n),
                     rec_f[0, :n] if record else None, rec_v[0, :n] if record else None)


def run_batch(config: PlantConfig, candidates: Sequence[SuspensionParameters],
              road: RoadProfile | Array, *, duration: float,
              segments: tuple[Segment, ...] | None = None,
              controls: Sequence[Control] | None = None) -> BatchResult:
    """Advance many parameter sets (and/or control gains) over one road as one array.

    Parameters
    ----------
    config : PlantConfig
        The model type, motor, speed, dt and damper limits; each candidate replaces its
        suspension parameters.
    candidates : sequence of SuspensionParameters
        One parameter set per candidate, all of one model.
    road : RoadProfile or ndarray
        The road, shared by every candidate.
    duration : float
        Seconds of sim time.
    segments : tuple of Segment, optional
        Step ranges to score separately; default the whole run.
    controls : sequence of Control, optional
        One per candidate, all of one law and delay; default passive.

    Returns
    -------
    BatchResult
        RMS (B, segments, 4) and overall (B, 4); failed candidates get RMS = inf.
    """
    samples = _road_samples(road, config.speed, config.dt, int(round(duration / config.dt)))
    return run_mixed([replace(config, params=p) for p in candidates], samples[None, :], [0] * len(candidates),
                     duration=duration, segments=segments, controls=controls)


def run_mixed(configs: Sequence[PlantConfig], roads: Array, road_of: Sequence[int], *, duration: float,
              segments: tuple[Segment, ...] | None = None, controls: Sequence[Control] | None = None
              ) -> BatchResult:
    """Many runs of one model and motor as one batch, each with its own design, speed, road
    and law: what a study of seeds, road classes, speeds and laws runs.

    Parameters
    ----------
    configs : sequence of PlantConfig
        One per run: the design, speed and damper limits; one model, motor and dt for all.
    roads : (R, n_steps + 1) ndarray
        The distinct roads (m), sampled at each run's speed and dt.
    road_of : sequence of int
        The row of ``roads`` each run drives.
    duration : float
        Seconds of sim time, the same for every run.
    segments : tuple of Segment, optional
        Step ranges to score separately; default the whole run.
    controls : sequence of Control, optional
        One per run, any laws, one delay; default passive.

    Returns
    -------
    BatchResult
        As ``run_batch``: each run equal to ``run`` of its own config, road and control.
    """
    if not configs:
        raise ConfigError("batch: no runs")
    dt = configs[0].dt
    if any(c.dt != dt for c in configs):
        raise ConfigError("batch: one step dt for all runs")
    n_steps = int(round(duration / dt))
    samples = np.ascontiguousarray(roads, dtype=np.float64)
    if samples.ndim != 2 or samples.shape[1] != n_steps + 1:
        raise ConfigError(f"batch roads: need (roads, {n_steps + 1}) heights, got {samples.shape}")
    segs = segments or (Segment("all", 0, n_steps),)
    made: dict[int, KernelArrays] = {}  # a config given for many runs made into arrays once
    for c in configs:
        if id(c) not in made:
            made[id(c)] = KernelArrays.from_config(c, check=False)
    check_step_stability(list(made.values()), configs[0].model, dt)  # one call for the batch
    arrays = [made[id(c)] for c in configs]
    ctrl = list(controls) if controls is not None else [Control()] * len(arrays)
    if len(ctrl) != len(arrays) or len(road_of) != len(arrays):
        raise ConfigError(f"batch: {len(arrays)} runs, {len(ctrl)} controls and {len(road_of)} road indices")
    check_actuation(configs, ctrl)
    seg_rms, overall, status, *_ = _execute(arrays, samples, np.asarray(road_of, dtype=np.int64), dt, segs,
                                                 ctrl, False)
    return BatchResult(seg_rms, overall, status)
