"""The full car's law as the controller node runs it: a state in, eight dampers' commands out.

The same compiled function as the offline run's (``car_laws.car_commands``), so a graph's
answers equal the offline law's.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from iwm_core.control.law_ids import FORCE_LAWS
from iwm_core.lazy import lazy_module
from iwm_core.sim.car_simulation import CarConfig, car_control

if TYPE_CHECKING:
    from iwm_core.control import car_laws
else:
    car_laws = lazy_module("iwm_core.control.car_laws")

__all__ = ["CarCommander"]

Array = NDArray[np.float64]


class CarCommander:
    """One car law (``car_simulation.car_control``) with its scratch arrays, made once."""

    def __init__(self, config: CarConfig, law: str, gains: Sequence[float] = (),
                 body_gains: Sequence[float] | None = None) -> None:
        self.config = config
        self.control = car_control(config, law, gains, body_gains)
        mech = config.mechanism
        corners, m, dpc = self.control.views.shape[0], self.control.views.shape[1], self.control.dampers.shape[1]
        self.forced = self.control.law in FORCE_LAWS
        self.coefficients = np.zeros(len(mech.damper_names))
        self.forces = np.zeros(len(mech.damper_names) if self.forced else 0)
        self._sx, self._sv, self._sz = np.zeros((m, corners)), np.zeros((m, corners)), np.zeros(corners)
        self._cc, self._cu = np.zeros((dpc, corners)), np.zeros((dpc if self.forced else 0, corners))
        self._ff = np.zeros((dpc, corners))

    def command(self, x: Array, v: Array, z: Array) -> Array:
        """The coefficients (N s/m; and ``forces``, N, for a force law) for state (x, v) on road heights z.

        Parameters
        ----------
        x, v : (n,) ndarray
            Generalised positions and velocities.
        z : (4,) ndarray
            Each wheel's road height (m).

        Returns
        -------
        (8,) ndarray
            ``coefficients``, written in place.
        """
        car_laws.car_commands(self.control, x, v, z, self.coefficients, self.forces, self._sx, self._sv,
                                self._sz, self._cc, self._cu, self._ff)
        return self.coefficients
