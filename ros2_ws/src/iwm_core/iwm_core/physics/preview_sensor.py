"""What a look-ahead sensor (camera, lidar) tells a controller of the road ahead (beyond the paper).

The sensor measures the road on a grid of ``spacing_steps`` control steps of road distance
(speed * dt * spacing_steps; one step is 1.67 cm at 60 km/h), each point with its own height
error (``noise_m`` RMS, drawn once per point: a point seen in several frames keeps its error,
the conservative choice, since an error drawn afresh each frame would average out) and the
whole profile placed ``offset_m`` wrong along the road (the sensor's position error: the
height reported for a point is the road's ``offset_m`` further on). Between grid points the
controller interpolates linearly. Beyond the end of a run's road the last height is held.

Everything here is computed on the road's heights at the control steps, so the road node (which
publishes windows of these sensed heights) and an offline run see the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from iwm_core.errors import ConfigError

__all__ = ["PreviewSensor", "sensed_heights"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PreviewSensor:
    """A look-ahead sensor: preview length, grid, height noise and position error (SI)."""

    preview_m: float = 0.0  # m of road seen ahead of the wheel (0: none)
    spacing_steps: int = 1  # grid spacing in control steps of road distance (>= 1)
    noise_m: float = 0.0  # RMS height error of each grid point (m)
    offset_m: float = 0.0  # the profile's position error along the road (m)
    seed: int = 0  # the height errors' seed

    def __post_init__(self) -> None:
        for name, value, low, high in (("preview_m", self.preview_m, 0.0, 100.0),
                                       ("noise_m", self.noise_m, 0.0, 0.1),
                                       ("offset_m", self.offset_m, -10.0, 10.0)):
            if not np.isfinite(value) or not low <= value <= high:
                raise ConfigError(f"{name} = {value!r}: must be in [{low:g}, {high:g}] m")
        if not 1 <= self.spacing_steps <= 1000:
            raise ConfigError(f"spacing_steps = {self.spacing_steps!r}: must be in [1, 1000]")

    def horizon_steps(self, speed: float, dt: float) -> int:
        """Control steps of road the sensor sees ahead (whole steps).

        Parameters
        ----------
        speed, dt : float
            m/s, s.

        Returns
        -------
        int
            floor(preview_m / (speed dt)), to a nanometre's rounding.
        """
        return int(np.floor(self.preview_m / (speed * dt) + 1e-9))


def sensed_heights(heights: Array, sensor: PreviewSensor, speed: float, dt: float, extra_steps: int,
                   row: int = 0) -> Array:
    """The sensed road at every control step, as far as ``extra_steps`` past the road's end.

    Parameters
    ----------
    heights : (n + 1,) ndarray
        The road's heights (m) at the control steps.
    sensor : PreviewSensor
        The sensor.
    speed, dt : float
        m/s, s (one step of road is speed * dt metres).
    extra_steps : int
        Steps past the last height to cover (the last height held there).
    row : int, default 0
        Which road of a batch (seeds its errors apart: the noise of road ``row`` is drawn
        from ``default_rng([seed, row])``).

    Returns
    -------
    (n + 1 + extra_steps,) ndarray
        Sensed heights (m) at the steps.
    """
    n_total = heights.size + extra_steps
    shift = sensor.offset_m / (speed * dt)  # steps
    pad = int(np.ceil(abs(shift))) + sensor.spacing_steps + 1
    road = np.concatenate([heights, np.full(extra_steps + pad, heights[-1])])
    steps = np.arange(road.size, dtype=np.float64)
    grid = np.arange(0, n_total + sensor.spacing_steps, sensor.spacing_steps, dtype=np.float64)
    grid = grid[grid < road.size]
    measured = np.interp(grid + shift, steps, road)  # the road `offset_m` on, reported at the grid point
    if sensor.noise_m > 0:
        measured = measured + sensor.noise_m * np.random.default_rng([sensor.seed, row]).standard_normal(grid.size)
    if sensor.spacing_steps == 1 and shift == 0.0 and sensor.noise_m == 0.0:
        return np.ascontiguousarray(road[:n_total])  # the road itself: the same bits
    return np.ascontiguousarray(np.interp(steps[:n_total], grid, measured))
