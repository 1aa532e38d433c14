"""The car's compiled laws: every corner's command a step (``car_commands``: the quarter car's laws
corner by corner, with the corners as ``laws.command_block``'s lanes), and the body-modal
skyhook's suspension forces (``car_modal`` describes that law and designs its gains)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from iwm_core.control.car_modal import MODAL_SKYHOOK
from iwm_core.control.laws import command_block, equivalent_coefficient
from iwm_core.physics.indices import AXLE, BODY, SUSPENSION

__all__ = ["CarControl", "car_commands", "modal_suspension"]


class CarControl(NamedTuple):
    """The law of every corner: one law id, the quarter law each corner runs (``lanes``: the
    law's, the hybrid's for the modal skyhook, made once, not each step), each corner's gains
    (corners, g) (``GAIN_NAMES``, then for the modal skyhook its heave, pitch and roll gains), the corners' passive
    coefficients and ranges (corners, dampers per corner), their views (corners, m, n),
    dampers (corners, dampers per corner) and roads (corners,), the corner model's ``idx``
    and the modal law's distribution (corners, 3) from body forces to suspension forces."""

    law: int
    lanes: np.ndarray  # (corners,) int64
    gains: np.ndarray
    passive: np.ndarray
    c_min: np.ndarray
    c_max: np.ndarray
    views: np.ndarray
    dampers: np.ndarray
    roads: np.ndarray
    idx: np.ndarray
    distribution: np.ndarray


@njit(cache=True, error_model="numpy")
def modal_suspension(gains, distribution, v, corner_v, idx, c_min, c_max, coeff):
    """The modal skyhook's suspension coefficients into ``coeff[SUSPENSION, corner]``.

    Parameters
    ----------
    gains : (corners, 8) float64
        ``GAIN_NAMES`` then ``MODAL_GAIN_NAMES`` per corner (the modal ones read from corner 0).
    distribution : (corners, 3) float64
        ``modal_distribution``.
    v : (n,) float64
        Generalised velocities: heave (m/s), pitch and roll rates (rad/s) first.
    corner_v : (m, corners) float64
        Each corner's body velocities in its quarter model's order.
    idx : (5,) int64
        The corner model's body positions.
    c_min, c_max : (corners, dampers) float64
        Coefficient ranges (N s/m).
    coeff : (dampers, corners) float64
        Its suspension row is overwritten (N s/m); the absorber row is left as it is.
    """
    body, axle = idx[BODY], idx[AXLE]
    f_heave = gains[0, 5] * v[0]
    f_pitch = gains[0, 6] * v[1]
    f_roll = gains[0, 7] * v[2]
    for k in range(corner_v.shape[1]):
        rel = corner_v[body, k] - corner_v[axle, k]
        sky = distribution[k, 0] * f_heave + distribution[k, 1] * f_pitch + distribution[k, 2] * f_roll
        coeff[SUSPENSION, k] = equivalent_coefficient(gains[k, 0] * rel + sky, rel, c_min[k, SUSPENSION],
                                                      c_max[k, SUSPENSION])


@njit(cache=True, error_model="numpy")
def car_commands(c, x, v, z0, coeff, push, scratch_x, scratch_v, scratch_z, corner_c, corner_u, ff):
    """Every damper's command for this step into ``coeff`` (and ``push``): the quarter law at
    each corner's own bodies, the modal skyhook's suspension forces from the body's modes.

    Parameters
    ----------
    c : CarControl
        The law.
    x, v : (n,) float64
        Generalised positions (m, rad) and velocities (m/s, rad/s).
    z0 : (roads,) float64
        Road heights under the wheels now (m).
    coeff, push : (dampers,) float64
        Receive each damper's coefficient (N s/m) and, when ``push`` is not empty, its force (N).
    scratch_x, scratch_v : (m, corners) float64
        Scratch: each corner's view of the positions and velocities.
    scratch_z : (corners,) float64
        Scratch: each corner's road height.
    corner_c, corner_u : (dampers per corner, corners) float64
        Scratch: the quarter law's coefficients and forces by corner.
    ff : (dampers per corner, corners) float64
        The laws' feedforward (zero without preview).
    """
    corners, m = c.views.shape[0], c.views.shape[1]
    n = x.shape[0]
    for k in range(corners):
        for i in range(m):
            px = 0.0
            pv = 0.0
            for j in range(n):
                px += c.views[k, i, j] * x[j]
                pv += c.views[k, i, j] * v[j]
            scratch_x[i, k] = px
            scratch_v[i, k] = pv
        scratch_z[k] = z0[c.roads[k]]
    command_block(c.lanes, c.gains, 0, scratch_x, scratch_v, scratch_z, c.idx, c.passive, c.c_min, c.c_max, ff,
                  corner_c, corner_u, corners)
    if c.law == MODAL_SKYHOOK:
        modal_suspension(c.gains, c.distribution, v, scratch_v, c.idx, c.c_min, c.c_max, corner_c)
    for k in range(corners):
        for d in range(c.dampers.shape[1]):
            coeff[c.dampers[k, d]] = corner_c[d, k]
            if push.shape[0] > 0:
                push[c.dampers[k, d]] = corner_u[d, k]
