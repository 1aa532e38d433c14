"""The full car as the plant node steps it: ``Plant``'s interface over ``car_kernel.car_step``.

One step a call, the four wheels' road heights at its ends, the eight dampers' commands held
over it; the outputs at its start in ``car_output_names`` order. The same kernel as the
offline run (``car_simulation``), so a lockstep graph equals ``run_car`` to the bit's noise.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from iwm_core.control.law_ids import FORCE
from iwm_core.errors import ConfigError, SimulationError
from iwm_core.lazy import lazy_module
from iwm_core.physics.plant import DamperStep
from iwm_core.sim.car_simulation import CarConfig, car_output_names

if TYPE_CHECKING:
    from iwm_core.physics import car_kernel
else:
    car_kernel = lazy_module("iwm_core.physics.car_kernel")

__all__ = ["CarModelView", "CarOutputs", "CarPlant"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CarModelView:
    """What the graph names of the car: its coordinates (the state's entries), dampers
    (``fl.suspension`` ...) with their passive coefficients, outputs."""

    name: str
    bodies: tuple[str, ...]
    damper_names: tuple[str, ...]
    damper_coefficients: Array
    output_names: tuple[str, ...]

    @property
    def n_dof(self) -> int:
        return len(self.bodies)


@dataclass(frozen=True)
class CarOutputs:
    time: float  # s
    values: tuple[float, ...]  # car_output_names order (SI)


class CarPlant:
    """Stateful wrapper around ``car_kernel.car_step`` for a node ticking at ``config.dt``."""

    def __init__(self, config: CarConfig) -> None:
        config.check_step()
        self.config = config
        mech = config.mechanism
        self.mechanism = mech
        arrays = config.corner_arrays
        n_damp = len(mech.damper_names)
        self.passive, self.c_min, self.c_max = (np.zeros(n_damp) for _ in range(3))
        for c, a in enumerate(arrays):
            at = mech.corner_dampers[c]
            self.passive[at], self.c_min[at], self.c_max[at] = a.passive, a.c_min, a.c_max
        self.model = CarModelView("full_car", mech.coordinates, mech.damper_names, self.passive.copy(),
                                  car_output_names())
        self.forced = config.corners[0].actuation == FORCE
        self._work = np.zeros((9, mech.n_dof))
        self._out = np.zeros(len(self.model.output_names))
        self._status = np.zeros(1, np.int64)
        self._no_push = np.zeros(0)
        self.reset()

    @cached_property
    def _physics(self) -> car_kernel.CarPhysics:
        return self.config.physics()

    def reset(self, road_heights: ArrayLike = 0.0) -> None:
        """At rest on the wheels' road heights.

        Parameters
        ----------
        road_heights : float or (4,) array_like, default 0.0
            One height for all wheels, or one per wheel in fl, fr, rl, rr order (m).
        """
        n = self.mechanism.n_dof
        z = np.broadcast_to(np.asarray(road_heights, float), (self.mechanism.n_roads,))
        self.state = np.zeros(2 * n)
        self.state[:n] = self.mechanism.static_equilibrium(z)
        self.steps = 0
        self.applied = self.passive.copy()
        self.pushed = np.zeros_like(self.applied)
        self._before = self.state.copy()

    @property
    def time(self) -> float:
        return self.steps * self.config.dt

    def warm_up(self) -> None:
        """One step thrown away: the compiled kernel loads before the loop starts."""
        state, steps = self.state.copy(), self.steps
        z = np.zeros(self.mechanism.n_roads)
        self.step(z, z, self.passive, np.zeros_like(self.passive) if self.forced else None)
        self.state[:] = state
        self.steps = steps

    def damper_step(self) -> DamperStep:
        """Each damper's coefficient, relative velocity and force of the step just taken, at its start."""
        v = self._before[self.mechanism.n_dof:]
        rel = self.mechanism.damper_rows @ v
        limit = self._physics.force_limit
        force = np.minimum(np.maximum(self.applied * rel + self.pushed, -limit), limit)
        return DamperStep(self.applied, rel, force, self.pushed)

    def step(self, road_now: ArrayLike, road_next: ArrayLike, coefficients: ArrayLike,
             forces: ArrayLike | None = None) -> CarOutputs:
        """Advance one ``dt`` (as ``Plant.step``, the road heights one per wheel).

        Parameters
        ----------
        road_now, road_next : (4,) array_like
            Each wheel's road height (m) at the step's start and end.
        coefficients : (8,) array_like
            Damper coefficients (N s/m): clipped to [c_min, c_max] (semi-active) or >= 0 (force).
        forces : (8,) array_like, optional
            Actuator forces (N), force actuation only.

        Returns
        -------
        CarOutputs
            The outputs at the step's start. SimulationError when the gap closes or the state
            stops being finite (the state left as it was).
        """
        n = self.mechanism.n_dof
        if self.forced:
            coeff = np.maximum(np.asarray(coefficients, float), 0.0)
            push = np.zeros_like(coeff) if forces is None else np.asarray(forces, float)
            if push.shape != coeff.shape:
                raise ConfigError(f"forces: one per damper slot ({coeff.size}), got shape {push.shape}")
        elif forces is not None:
            raise ConfigError("forces commanded to semi-active dampers: the plant's actuation is semi-active")
        else:
            coeff = np.minimum(np.maximum(np.asarray(coefficients, float), self.c_min), self.c_max)
            push = self._no_push
        z0, z1 = np.asarray(road_now, float), np.asarray(road_next, float)
        before = self.state.copy()
        x, v = self.state[:n], self.state[n:]
        t = self.time
        status = self._status
        status[0] = 0
        car_kernel.car_step(self._physics, x, v, z0, z1, t, self.config.dt, coeff, push, self._work, status)
        if status[0] != 0:
            self.state[:] = before
            reason = "air gap closed" if status[0] == 1 else "state not finite"
            raise SimulationError(f"plant step at t = {t:.3f} s failed: {reason}")
        car_kernel.car_outputs(self._physics, self._work, z0, self._out)
        self.applied, self._before = coeff, before
        if push.size:
            self.pushed = push
        self.steps += 1
        return CarOutputs(t, tuple(self._out.tolist()))
