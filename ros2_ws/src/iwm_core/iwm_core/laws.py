"""Damper control laws: measured velocities to clipped damper coefficients.

Each law is a scalar numba function, callable from Python (the controller node) and
from the integrator's run loop (offline runs, tuning), so both use the same code.
"""

from __future__ import annotations

from numba import njit

__all__ = ["LAW_IDS", "PASSIVE", "command_coefficients"]

PASSIVE = 0
LAW_IDS = {"passive": PASSIVE}


@njit(cache=True, error_model="numpy")
def command_coefficients(law, gains, v_body, v_stator, v_axle, passive, c_min, c_max, out):
    """Write the commanded coefficient of each damper (N s/m) into ``out``.

    Velocities in m/s; ``passive``, ``c_min``, ``c_max`` per damper.
    """
    for d in range(out.shape[0]):
        c = passive[d]
        if c < c_min[d]:
            c = c_min[d]
        elif c > c_max[d]:
            c = c_max[d]
        out[d] = c
