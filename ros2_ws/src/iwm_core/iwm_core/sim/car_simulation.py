"""Whole runs of the full car (``car``) over its two tracks, built on ``car_batch_kernel.run_car``."""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from iwm_core.control.car_modal import CAR_LAWS, MODAL_SKYHOOK, modal_distribution, modal_gains
from iwm_core.control.law_ids import FORCE_LAWS, GAIN_NAMES, HYBRID, LAW_IDS, PASSIVE
from iwm_core.errors import ConfigError
from iwm_core.lazy import lazy_module
from iwm_core.physics.car import BODY_MODES, CORNERS, CarGeometry, Mechanism, full_car_mechanism
from iwm_core.physics.comfort import RideComfort, ride_comfort
from iwm_core.physics.indices import AXLE, BODY, ROTOR, STATOR, TYRE
from iwm_core.physics.models import OUTPUT_NAMES
from iwm_core.physics.plant import RK4_STABILITY_FRACTION, KernelArrays, PlantConfig
from iwm_core.physics.tracks import CarTracks
from iwm_core.sim.simulation import Segment

if TYPE_CHECKING:
    from iwm_core.control import car_laws
    from iwm_core.physics import car_kernel
    from iwm_core.sim import car_batch_kernel
else:  # numba loads on the first run, not on import
    car_kernel = lazy_module("iwm_core.physics.car_kernel")
    car_laws = lazy_module("iwm_core.control.car_laws")
    car_batch_kernel = lazy_module("iwm_core.sim.car_batch_kernel")

__all__ = ["CarConfig", "CarRun", "CarRunResult", "car_control", "car_output_names", "run_car", "run_car_inputs",
           "run_cars"]

Array = NDArray[np.float64]


def car_output_names() -> tuple[str, ...]:
    """Each corner's SMA, TD, SD, MGD (``fl.SMA`` ...), the body's heave, pitch and roll
    accelerations (m/s^2, rad/s^2) and the seat's vertical acceleration (m/s^2)."""
    return (*(f"{c}.{o}" for c in CORNERS for o in OUTPUT_NAMES), *(f"{m}_acc" for m in BODY_MODES), "seat_acc")


@dataclass(frozen=True)
class CarConfig:
    """The full car: its body and four corner plants (fl, fr, rl, rr) of one model, speed,
    step and motor; each corner's damper ranges are its plant's."""

    geometry: CarGeometry
    corners: tuple[PlantConfig, PlantConfig, PlantConfig, PlantConfig]

    def __post_init__(self) -> None:
        if len(self.corners) != len(CORNERS):
            raise ConfigError(f"a full car has {len(CORNERS)} corners, got {len(self.corners)}")
        first = self.corners[0]
        for c in self.corners[1:]:
            if (c.speed, c.dt, c.srm, c.actuation, type(c.params)) != (first.speed, first.dt, first.srm,
                                                                         first.actuation, type(first.params)):
                raise ConfigError("the four corners must share speed, dt, motor, actuation and model")
        if first.damper_lag_s:
            raise ConfigError("damper_lag_s: the full car models ideal dampers only (0)")

    @staticmethod
    def uniform(geometry: CarGeometry, corner: PlantConfig) -> CarConfig:
        """A car of four equal corners.

        Parameters
        ----------
        geometry : CarGeometry
            The body.
        corner : PlantConfig
            Every corner's plant.

        Returns
        -------
        CarConfig
            The car.
        """
        return CarConfig(geometry, (corner, corner, corner, corner))

    @property
    def dt(self) -> float:
        return self.corners[0].dt

    @property
    def speed(self) -> float:
        return self.corners[0].speed

    @cached_property
    def mechanism(self) -> Mechanism:
        return full_car_mechanism(self.geometry, [c.model for c in self.corners])

    @cached_property
    def corner_arrays(self) -> tuple[KernelArrays, ...]:
        return tuple(KernelArrays.from_config(c, check=False) for c in self.corners)

    def physics(self) -> car_kernel.CarPhysics:
        """The kernel's arrays: the mechanism, the corners' force limits and motor tables,
        and the output rows of ``car_output_names``."""
        mech, arrays = self.mechanism, self.corner_arrays
        first = arrays[0]
        out_acc, out_pos, out_road = _output_rows(mech, self.geometry)
        force_limit = np.zeros(len(mech.damper_names))
        for c, a in enumerate(arrays):
            force_limit[mech.corner_dampers[c]] = a.force_limit
        return car_kernel.CarPhysics(1.0 / mech.inertia, mech.spring_rows, mech.spring_road, mech.spring_k,
                                     mech.damper_rows, force_limit, mech.gap_rows, first.radial_weights,
                                     first.radial_c2, float(first.gap), float(first.tab_rate), out_acc, out_pos,
                                     out_road)

    def check_step(self) -> None:
        """Refuse a step too long for RK4 (the fastest mode at the largest coefficients and
        the motor's peak negative stiffness), as the quarter car's ``check_step_stability``."""
        mech, arrays = self.mechanism, self.corner_arrays
        c_hi = np.zeros(len(mech.damper_names))
        for c, a in enumerate(arrays):
            c_hi[mech.corner_dampers[c]] = np.where(np.isfinite(a.c_max), a.c_max, a.passive)
        peak = arrays[0].stiffness_summary.peak if arrays[0].stiffness_summary is not None else 0.0
        rate = float(np.abs(np.linalg.eigvals(_state_matrix(mech, c_hi, -peak))).max())
        if rate * self.dt > RK4_STABILITY_FRACTION:
            raise ConfigError(f"dt = {self.dt:g} s: the car's fastest mode ({rate:.0f} 1/s) needs dt <= "
                              f"{RK4_STABILITY_FRACTION / rate:.2e} s")


def _state_matrix(mech: Mechanism, coefficients: Array, gap_stiffness: float) -> Array:
    n = mech.n_dof
    inv = 1.0 / mech.inertia
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -inv[:, None] * mech.stiffness_matrix(gap_stiffness)
    a[n:, n:] = -inv[:, None] * mech.damping_matrix(coefficients)
    return a


def _output_rows(mech: Mechanism, geometry: CarGeometry) -> tuple[Array, Array, Array]:
    """(out_acc, out_pos, out_road) with outputs = out_acc a + out_pos x + out_road z."""
    names = car_output_names()
    n, o = mech.n_dof, len(names)
    acc, pos, road = np.zeros((o, n)), np.zeros((o, n)), np.zeros((o, mech.n_roads))
    idx = mech.corner_model.output_indices()
    for c in range(len(CORNERS)):
        view = mech.corner_views[c]
        row = 4 * c
        acc[row] = view[idx[BODY]]  # SMA: the body point above the corner
        pos[row + 1] = view[idx[TYRE]]  # TD = tyre body - road
        road[row + 1, mech.corner_road[c]] = -1.0
        pos[row + 2] = view[idx[BODY]] - view[idx[AXLE]]  # SD
        pos[row + 3] = view[idx[ROTOR]] - view[idx[STATOR]]  # MGD
    base = 4 * len(CORNERS)
    acc[base:base + 3] = mech.body_rows
    acc[base + 3] = mech.body_rows[0] + geometry.seat_x * mech.body_rows[1] + geometry.seat_y * mech.body_rows[2]
    return acc, pos, road


def car_control(config: CarConfig, law: str, gains: Sequence[float] = (),
                body_gains: Sequence[float] | None = None) -> car_laws.CarControl:
    """The kernel's law arrays for a named car law (``CAR_LAWS``).

    Parameters
    ----------
    config : CarConfig
        The car.
    law : str
        A name of ``CAR_LAWS``.
    gains : sequence of float
        ``GAIN_NAMES`` (N s/m), the same at every corner; passive: none.
    body_gains : (c_heave, c_pitch, c_roll), optional
        The modal skyhook's gains (N s/m, N m s/rad); default ``modal_gains`` of c_sky1.

    Returns
    -------
    CarControl
        Every corner's gains, passive coefficients and ranges, views and roads.
    """
    if law not in CAR_LAWS:
        raise ConfigError(f"car law {law!r}: must be one of {', '.join(CAR_LAWS)} (the full-state laws need a "
                          "design for the car, not made yet)")
    mech, arrays = config.mechanism, config.corner_arrays
    law_id = MODAL_SKYHOOK if law == "modal-skyhook" else LAW_IDS[law]
    vector = np.zeros(len(GAIN_NAMES) + 3)
    if law_id != PASSIVE:
        if len(gains) != len(GAIN_NAMES):
            raise ConfigError(f"car law {law}: gains must be {', '.join(GAIN_NAMES)}, got {len(gains)} values")
        vector[:len(GAIN_NAMES)] = gains
        positions = config.geometry.corner_positions()
        vector[len(GAIN_NAMES):] = body_gains if body_gains is not None else modal_gains(gains[2], positions)
    corners = len(CORNERS)
    lanes = np.full(corners, HYBRID if law_id == MODAL_SKYHOOK else law_id, np.int64)
    return car_laws.CarControl(
        law_id, lanes, np.tile(vector, (corners, 1)), np.stack([a.passive for a in arrays]),
        np.stack([a.c_min for a in arrays]), np.stack([a.c_max for a in arrays]), mech.corner_views,
        mech.corner_dampers, mech.corner_road, arrays[0].idx,
        modal_distribution(config.geometry.corner_positions()))


@dataclass(frozen=True)
class CarRunResult:
    """One car run: RMS of every output (``names``) per segment and over the run, and the
    recorded outputs and applied coefficients."""

    dt: float
    names: tuple[str, ...]
    segments: tuple[Segment, ...]
    segment_rms: Array  # (segments, outputs)
    overall: Array  # (outputs,)
    outputs: Array  # (steps, outputs)
    coefficients: Array  # (steps, dampers)
    status: int
    steps_done: int

    def rms(self, name: str) -> float:
        """The whole run's RMS of an output.

        Parameters
        ----------
        name : str
            One of ``names`` (``fl.SMA``, ``seat_acc`` ...).

        Returns
        -------
        float
            SI.
        """
        return float(self.overall[self.names.index(name)])

    def signal(self, name: str) -> Array:
        """An output at every step.

        Parameters
        ----------
        name : str
            One of ``names``.

        Returns
        -------
        (steps,) ndarray
            SI.
        """
        return np.asarray(self.outputs[:, self.names.index(name)])

    def comfort(self) -> RideComfort:
        """ISO 2631-1 comfort of the driver's seat over the whole run."""
        return ride_comfort(self.signal("seat_acc"), self.signal("roll_acc"), self.signal("pitch_acc"), self.dt)


def run_car(config: CarConfig, tracks: CarTracks, duration: float, segments: Sequence[Segment] | None = None,
            law: str = "passive", gains: Sequence[float] = (), body_gains: Sequence[float] | None = None
            ) -> CarRunResult:
    """Run the car from rest (its static equilibrium on the wheels' first heights) over its tracks.

    Parameters
    ----------
    config : CarConfig
        The car.
    tracks : CarTracks
        Its road (the front wheels a wheelbase along it).
    duration : float
        Seconds.
    segments : sequence of Segment, optional
        Step ranges to report apart (default one, the whole run).
    law, gains, body_gains
        As ``car_control``.

    Returns
    -------
    CarRunResult
        RMS and signals; ``status`` not OK when the run stopped early (gap closed, not finite).
    """
    n_steps = int(round(duration / config.dt))
    if n_steps < 1:
        raise ConfigError(f"duration = {duration!r} s: must be at least one step of {config.dt:g} s")
    return run_car_inputs(config, tracks.wheel_inputs(config.speed, config.dt, n_steps), segments, law, gains,
                          body_gains)


def run_car_inputs(config: CarConfig, roads: Array, segments: Sequence[Segment] | None = None, law: str = "passive",
                   gains: Sequence[float] = (), body_gains: Sequence[float] | None = None) -> CarRunResult:
    """``run_car`` on given wheel inputs.

    Parameters
    ----------
    config : CarConfig
        The car.
    roads : (4, n_steps + 1) array_like
        Heights (m) under fl, fr, rl, rr at the steps' ends.
    segments, law, gains, body_gains
        As ``run_car``'s.

    Returns
    -------
    CarRunResult
        As ``run_car``'s.
    """
    dt = config.dt
    roads = np.ascontiguousarray(roads, dtype=float)
    if roads.ndim != 2 or roads.shape[0] != len(CORNERS) or roads.shape[1] < 2:
        raise ConfigError(f"wheel inputs of shape {roads.shape}: must be (4, steps + 1), steps >= 1")
    n_steps = roads.shape[1] - 1
    config.check_step()
    segs = tuple(segments) if segments else (Segment("all", 0, n_steps),)
    if segs[-1].end != n_steps:
        raise ConfigError(f"segments end at step {segs[-1].end}, the run at {n_steps}")
    names = car_output_names()
    control = car_control(config, law, gains, body_gains)
    mech = config.mechanism
    x, v = mech.static_equilibrium(roads[:, 0]), np.zeros(mech.n_dof)  # at rest where the wheels start
    sums = np.zeros((len(segs), len(names)))
    outputs = np.zeros((n_steps, len(names)))
    coeffs = np.zeros((n_steps, len(mech.damper_names)))
    forced = control.law in FORCE_LAWS
    if forced != (config.corners[0].actuation == "force"):
        raise ConfigError(f"car law {law}: its dampers must be {'force' if forced else 'semi-active'} slots")
    status, done = car_batch_kernel.run_car(x, v, roads, dt, config.physics(), control, forced,
                                      np.array([s.end for s in segs], np.int64), sums, outputs, coeffs)
    lengths = np.array([max(min(s.end, done) - s.start, 1) for s in segs], float)
    segment_rms = np.sqrt(sums / lengths[:, None])
    overall = np.sqrt(sums.sum(axis=0) / done)
    return CarRunResult(dt, names, segs, segment_rms, overall, outputs[:done], coeffs[:done], int(status), int(done))


@dataclass(frozen=True)
class CarRun:
    """One car run of a batch: ``run_car``'s arguments."""

    config: CarConfig
    tracks: CarTracks
    duration: float  # s
    segments: tuple[Segment, ...] | None = None
    law: str = "passive"
    gains: tuple[float, ...] = ()


def run_cars(runs: Sequence[CarRun], threads: int | None = None) -> list[CarRunResult]:
    """A batch of car runs, each exactly ``run_car``'s, on ``threads`` threads (the kernel
    holds no GIL while it steps).

    Parameters
    ----------
    runs : sequence of CarRun
        The runs (any mix of designs, roads, speeds and laws).
    threads : int, optional
        Threads; default numba's thread count (1 on a study's Dask worker: its parallelism is
        the workers').

    Returns
    -------
    list of CarRunResult
        In the order of ``runs``.
    """
    import numba

    def one(r: CarRun) -> CarRunResult:
        return run_car(r.config, r.tracks, r.duration, r.segments, r.law, r.gains)

    workers = max(1, min(len(runs), threads or numba.get_num_threads()))
    if workers == 1:
        return [one(r) for r in runs]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(one, runs))
