"""The plant: a frozen configuration, its kernel arrays, and the per-millisecond ``step``.

``PlantConfig`` is what the plant node builds from its parameters and what offline runs
use; ``Plant.step`` is the call the node makes every tick. Whole runs and batches live
in ``simulation`` and use the same kernel step.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from iwm_core.errors import ConfigError, SimulationError
from iwm_core.lazy import lazy_module
from iwm_core.physics.actuation import ACTUATIONS, FORCE, SEMI_ACTIVE
from iwm_core.physics.models import OUTPUT_NAMES, LumpedModel, bearing_stiffness, build_model
from iwm_core.physics.parameters import SuspensionParameters
from iwm_core.physics.srm import SrmParameters, StiffnessSummary, check_bearing_margin, radial_force_tables

if TYPE_CHECKING:
    from iwm_core.physics import kernel
else:  # numba and the compiled kernel load on the first step, not on import (see iwm_core.lazy)
    kernel = lazy_module("iwm_core.physics.kernel")

__all__ = ["DamperLimits", "DamperStep", "KernelArrays", "Plant", "PlantConfig", "PlantOutputs"]

Array = NDArray[np.float64]
RK4_STABILITY_FRACTION = 2.5  # |lambda| dt must stay below this (RK4's boundary is ~2.8)


# Motor tables depend only on the (hashable, frozen) motor data: compute once per motor.
_radial_tables = lru_cache(maxsize=16)(radial_force_tables)


@dataclass(frozen=True)
class DamperLimits:
    """Per-damper coefficient range (N s/m) and force limit (N)."""

    c_min: tuple[float, ...]
    c_max: tuple[float, ...]
    f_max: tuple[float, ...]

    @staticmethod
    def unlimited(n_dampers: int) -> DamperLimits:
        return DamperLimits((0.0,) * n_dampers, (np.inf,) * n_dampers, (np.inf,) * n_dampers)


@dataclass(frozen=True)
class PlantConfig:
    """Everything that defines a plant run except the road and the damper commands.

    ``actuation`` is what a damper slot is: ``"semi-active"``, a damper commanded a
    coefficient (clipped to [c_min, c_max]); ``"force"``, a passive damper commanded its
    coefficient (>= 0) beside an ideal actuator commanded a force. Either way the slot's force
    c v + u is limited to f_max. ``damper_lag_s`` is the dampers' first-order response time
    (beyond the paper; 0: ideal, the coefficient applied as commanded; an MR damper settles in
    about 5-15 ms)."""

    params: SuspensionParameters
    srm: SrmParameters | None  # None: radial force off
    speed: float  # m/s
    dt: float = 1e-3  # s
    limits: DamperLimits | None = None
    actuation: str = SEMI_ACTIVE
    damper_lag_s: float = 0.0  # s

    def __post_init__(self) -> None:
        if self.actuation not in ACTUATIONS:
            raise ConfigError(f"actuation = {self.actuation!r}: must be one of {', '.join(ACTUATIONS)}")
        if not np.isfinite(self.speed) or self.speed <= 0:
            raise ConfigError(f"speed = {self.speed!r} m/s: must be > 0")
        if not np.isfinite(self.dt) or not 0 < self.dt <= 0.01:
            raise ConfigError(f"dt = {self.dt!r} s: must be in (0, 0.01] s")
        if not np.isfinite(self.damper_lag_s) or not 0 <= self.damper_lag_s <= 1.0:
            raise ConfigError(f"damper_lag_s = {self.damper_lag_s!r} s: must be in [0, 1] s")

    @cached_property
    def model(self) -> LumpedModel:
        return build_model(self.params)

    @property
    def damper_limits(self) -> DamperLimits:
        return self.limits or DamperLimits.unlimited(len(self.model.dampers))


@dataclass(frozen=True)
class KernelArrays:
    """The arrays ``kernel.rk4_step`` needs for one parameter set."""

    inv_mass: Array
    spring_k: Array
    spring_ends: NDArray[np.int64]
    damper_ends: NDArray[np.int64]
    passive: Array
    c_min: Array
    c_max: Array
    force_limit: Array
    idx: NDArray[np.int64]
    radial_weights: Array  # (groups, samples), see srm.radial_force_tables
    radial_c2: Array
    gap: float  # l_g (m)
    tab_rate: float  # table samples per second (rotor speed)
    stiffness_summary: StiffnessSummary | None = field(default=None, compare=False)
    speed: float = 0.0  # m/s (the preview sensor's step of road)
    damper_lag: float = 0.0  # s, the dampers' first-order time constant (0: ideal)

    @staticmethod
    def from_config(config: PlantConfig, check: bool = True) -> KernelArrays:
        """The arrays the kernel steps a plant with.

        Parameters
        ----------
        config : PlantConfig
            The plant.
        check : bool, default True
            Refuse a step too long for it (``check_step_stability``); a batch checks its runs
            in one call instead.

        Returns
        -------
        KernelArrays
            Its masses, springs, dampers, ranges, outputs and SRM tables (SI).
        """
        model = config.model
        limits = config.damper_limits
        summary = None
        if config.srm is not None:
            summary = check_bearing_margin(config.srm, bearing_stiffness(config.params))
            weights, c2 = _radial_tables(config.srm)
            electrical_rate = config.srm.N_r * config.speed / config.srm.r_w  # rad/s
            rate = electrical_rate * weights.shape[1] / (2 * np.pi)
            gap = config.srm.l_g
        else:
            weights, c2, rate, gap = np.zeros((0, 0)), np.zeros(0), 0.0, 1.0
        arrays = KernelArrays(
            inv_mass=1.0 / model.mass_vector,
            spring_k=model.spring_rates,
            spring_ends=model.spring_ends,
            damper_ends=model.damper_ends,
            passive=model.damper_coefficients,
            c_min=np.array(limits.c_min, float),
            c_max=np.array(limits.c_max, float),
            force_limit=np.array(limits.f_max, float),
            idx=np.array(model.output_indices(), dtype=np.int64),
            radial_weights=weights, radial_c2=c2, gap=gap, tab_rate=rate,
            stiffness_summary=summary, speed=config.speed, damper_lag=config.damper_lag_s,
        )
        if check:
            check_step_stability([arrays], model, config.dt)
        return arrays

    def physics(self) -> kernel.Physics:
        """The arrays as ``kernel.rk4_step`` takes them: a block of one lane."""
        return kernel.Physics(self.inv_mass[:, None].copy(), self.spring_k[:, None].copy(), self.spring_ends,
                              self.damper_ends, self.force_limit[:, None].copy(), self.idx, self.radial_weights,
                              self.radial_c2, float(self.gap), np.array([self.tab_rate], float))


def fastest_rates(arrays: Sequence[KernelArrays], model: LumpedModel) -> Array:
    """The fastest mode of each plant's linearised model: what bounds the explicit step.

    At the largest coefficients a step can see and the peak negative stiffness; every plant
    in one array, one eigenvalue call (a study's thousands of runs: 0.1 ms each in a loop).

    Parameters
    ----------
    arrays : sequence of KernelArrays
        The plants, all of ``model``'s structure (bodies, springs, dampers).
    model : LumpedModel
        Their structure (any of them: only which bodies each element joins is read).

    Returns
    -------
    (len(arrays),) ndarray
        Largest |eigenvalue| of each (1/s).
    """
    n = model.n_dof
    springs, dampers, gap = model.spring_incidence, model.damper_incidence, model.gap_incidence  # (S, n), (D, n), (n,)
    inv_mass = np.stack([a.inv_mass for a in arrays])
    # the largest coefficient a step can see: c_max, or the passive one when unlimited
    c_hi = np.stack([np.where(np.isfinite(a.c_max), a.c_max, a.passive) for a in arrays])
    peak = np.array([a.stiffness_summary.peak if a.stiffness_summary is not None else 0.0 for a in arrays])
    stiffness = (np.einsum("bs,si,sj->bij", np.stack([a.spring_k for a in arrays]), springs, springs)
                 - peak[:, None, None] * np.outer(gap, gap))
    damping = np.einsum("bd,di,dj->bij", c_hi, dampers, dampers)
    a = np.zeros((len(arrays), 2 * n, 2 * n))
    a[:, :n, n:] = np.eye(n)
    a[:, n:, :n] = -inv_mass[:, :, None] * stiffness
    a[:, n:, n:] = -inv_mass[:, :, None] * damping
    rates: Array = np.abs(np.linalg.eigvals(a)).max(axis=1)
    return rates


def check_step_stability(arrays: Sequence[KernelArrays], model: LumpedModel, dt: float) -> None:
    """Refuse a step too long for RK4 on any of these plants.

    Parameters
    ----------
    arrays : sequence of KernelArrays
        The plants, as ``fastest_rates`` takes them.
    model : LumpedModel
        Their structure.
    dt : float
        The step (s); ConfigError, with the longest stable step, when |lambda| dt > 2.5.
    """
    rates = fastest_rates(arrays, model)
    worst = int(np.argmax(rates))
    rate = float(rates[worst])
    if rate * dt > RK4_STABILITY_FRACTION:
        which = f" (run {worst + 1} of {len(arrays)})" if len(arrays) > 1 else ""
        raise ConfigError(
            f"dt = {dt:g} s is too long for the fastest mode of this parameter set{which} "
            f"(|lambda| = {rate:.4g} 1/s): the RK4 step needs dt < {RK4_STABILITY_FRACTION / rate:.3g} s")


@dataclass(frozen=True)
class PlantOutputs:
    """Performance outputs at one time (SI): the signals the recorder and scorer share."""

    time: float  # s
    sprung_mass_acceleration: float  # m/s^2
    tyre_deflection: float  # m
    suspension_deflection: float  # m
    magnetic_gap_deformation: float  # m

    @property
    def values(self) -> tuple[float, float, float, float]:
        """SMA, TD, SD, MGD (``OUTPUT_NAMES`` order)."""
        return (self.sprung_mass_acceleration, self.tyre_deflection, self.suspension_deflection,
                self.magnetic_gap_deformation)


@dataclass(frozen=True)
class DamperStep:
    """What the dampers did over one step (one entry per damper): the coefficient applied
    after clipping (N s/m), the relative velocity at the step's start (m/s, upper end minus
    lower end), the slot's force there, c v + u limited to f_max (N), and the actuator force
    u commanded (N, zero for semi-active dampers)."""

    coefficients: Array
    velocities: Array
    forces: Array
    pushes: Array


class Plant:
    """Stateful wrapper around ``kernel.plant_step`` for a node ticking at ``config.dt``."""

    def __init__(self, config: PlantConfig, initial_road_height: float = 0.0) -> None:
        self.config = config
        self.arrays = KernelArrays.from_config(config)
        n = self.arrays.inv_mass.size
        self._work = np.zeros((10, n, 1))  # kernel.WORK_ROWS, one lane (without importing numba here)
        self._outs = np.zeros((len(OUTPUT_NAMES), 1))  # SMA, TD, SD, MGD (kernel.N_OUTPUTS)
        self._z0, self._z1 = np.zeros(1), np.zeros(1)  # the step's road heights at its ends, one lane
        self._status = np.zeros(1, np.int64)
        # each damper's upper and lower body, as index arrays made once (slicing damper_ends each step cost 2 us)
        self._upper, self._lower = self.arrays.damper_ends[:, 0].copy(), self.arrays.damper_ends[:, 1].copy()
        self.reset(initial_road_height)

    def reset(self, road_height: float = 0.0) -> None:
        """Static equilibrium on a road at a height: every body displaced with it.

        Parameters
        ----------
        road_height : float, default 0.0
            Road height (m).
        """
        n = self.arrays.inv_mass.size
        self.state = np.zeros(2 * n)
        self.state[:n] = road_height
        # views, one lane each (n, 1): the kernel updates state
        self._x, self._v = self.state[:n].reshape(n, 1), self.state[n:].reshape(n, 1)
        self.steps = 0
        self.applied = self.arrays.passive.copy()  # N s/m, the coefficients of the last step
        self.pushed = np.zeros_like(self.applied)  # N, its actuator forces (zero: semi-active)
        self._no_push = np.zeros(0)  # what the kernel takes for semi-active dampers
        self._before = self.state.copy()
        self._lagged = self.arrays.passive.copy()  # N s/m, a lagged damper's coefficient now (its response's state)
        # the kernel's first-order response (kernel._lag_factors, the same arithmetic), once, not every step
        lag, dt = self.config.damper_lag_s, self.config.dt
        self._lag_end = float(np.exp(-dt / lag)) if lag > 0 else 0.0
        self._lag_mean = lag / dt * (1.0 - self._lag_end) if lag > 0 else 0.0

    @property
    def time(self) -> float:
        return self.steps * self.config.dt

    @property
    def model(self) -> LumpedModel:
        return self.config.model

    @cached_property
    def _physics(self) -> kernel.Physics:
        """The kernel's arrays, made at the first step (``warm_up``): it imports numba and the
        compiled kernel, about 1.5 s that a node spends while it waits for its peers, not
        before it is discoverable."""
        return self.arrays.physics()

    def damper_step(self) -> DamperStep:
        """The dampers' coefficient, relative velocity and force of the step just taken, at
        its start (where the outputs are too)."""
        a = self.arrays
        v = self._before[a.inv_mass.size:]
        rel = v[self._upper] - v[self._lower]
        # minimum/maximum, not np.clip: the same values at half the cost (6 us against 3 here, twice a step)
        force = np.minimum(np.maximum(self.applied * rel + self.pushed, -a.force_limit), a.force_limit)
        return DamperStep(self.applied, rel, force, self.pushed)

    def warm_up(self) -> None:
        """One step thrown away, so that loading the compiled kernel (hundreds of ms) happens
        before a real-time loop starts, not in its first step."""
        state, steps = self.state.copy(), self.steps
        self.step(state[0], state[0], self.arrays.passive,
                  np.zeros_like(self.arrays.passive) if self.config.actuation == FORCE else None)
        self.state[:] = state
        self.steps = steps

    def step(self, road_now: float, road_next: float, coefficients: Array,
             forces: Array | None = None) -> PlantOutputs:
        """Advance one ``dt``.

        Parameters
        ----------
        road_now, road_next : float
            Road height (m) at the step's start and end; linear in between.
        coefficients : (dampers,) array_like
            Damper coefficients (N s/m), held over the step: clipped to [c_min, c_max]
            (semi-active) or to >= 0 (force actuation, the passive dampers beside the actuators).
        forces : (dampers,) array_like, optional
            Actuator forces (N), held over the step; only with ``actuation`` "force" (a
            semi-active plant refuses them with ConfigError), default none.

        Returns
        -------
        PlantOutputs
            The outputs at the start of the step. SimulationError if the air gap closes or the
            state stops being finite; the state is then left as it was.
        """
        a = self.arrays
        if self.config.actuation == FORCE:
            coeff = np.maximum(np.asarray(coefficients, float), 0.0)
            push = np.zeros_like(coeff) if forces is None else np.asarray(forces, float)
            if push.shape != coeff.shape:
                raise ConfigError(f"forces: one per damper slot ({coeff.size}), got shape {push.shape}")
        elif forces is not None:
            raise ConfigError("forces commanded to semi-active dampers: a force command needs the plant's "
                              "actuation to be 'force'")
        else:
            coeff = np.minimum(np.maximum(np.asarray(coefficients, float), a.c_min), a.c_max)
            push = self._no_push
        if self.config.damper_lag_s > 0:
            coeff, self._lagged = (coeff + (self._lagged - coeff) * self._lag_mean,
                                   coeff + (self._lagged - coeff) * self._lag_end)
        before = self.state.copy()
        t = self.time
        self._z0[0], self._z1[0] = road_now, road_next
        status = self._status
        kernel.plant_step(self._x, self._v, self._z0, self._z1, t, self.config.dt, coeff.reshape(-1, 1),
                          push.reshape(-1, 1), self._physics, self._work, status, self._outs)
        if status[0] != kernel.OK:
            self.state[:] = before
            reason = "air gap closed" if status[0] == kernel.GAP_CLOSED else "state not finite"
            raise SimulationError(f"plant step at t = {t:.3f} s failed: {reason}")
        self.applied, self._before = coeff, before
        if push.size:
            self.pushed = push
        self.steps += 1
        sma, td, sd, mgd = self._outs[:, 0].tolist()
        return PlantOutputs(t, sma, td, sd, mgd)
