"""The body-modal skyhook's compiled step (``car_modal`` describes the law and designs its gains)."""

from __future__ import annotations

from numba import njit

from iwm_core.control.laws import equivalent_coefficient
from iwm_core.physics.indices import AXLE, BODY, SUSPENSION

__all__ = ["modal_suspension"]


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
