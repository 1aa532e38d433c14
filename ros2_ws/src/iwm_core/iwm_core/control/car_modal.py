"""The full car's own law, its names and design: a body-modal skyhook, semi-active (beyond the paper).

No numba here: naming a law and designing its gains imports nothing compiled (the law
itself is ``car_laws.modal_suspension``).

Per-corner laws see one corner's velocities; the body-modal skyhook sees the body's modes.
Its virtual dampers hook heave, pitch and roll to the sky: the body should feel the
generalised force -(c_heave zdot, c_pitch thetadot, c_roll phidot). Suspension damper i
pushes the body with -f_i (1, x_i, y_i) (f_i > 0 resisting its compression), so the four
suspension forces that give it, with the least sum of squares (the minimum-norm solution of
3 equations in 4 unknowns), are ``f = P^T (P P^T)^-1 F``, P the 3 x 4 matrix of the corners'
(1, x_i, y_i): ``modal_distribution``. Each suspension damper then realises c_sp v_sp + f_i as
far as a damper can (``laws.equivalent_coefficient``: clipped to [c_min, c_max]); each absorber
runs the hybrid's absorber branch (eq. 35: c_dp v_dp + c_sky2 v_s + c_grd v_a), which keeps the
motor's air gap from the body's demands.

Default modal gains (``modal_gains``): those that decoupled per-corner skyhooks of c_sky1 at
each wheel add up to, c_heave = 4 c_sky1, c_pitch = c_sky1 sum x_i^2 = 2 c_sky1 (a^2 + b^2),
c_roll = c_sky1 sum y_i^2 = c_sky1 track^2 (N s/m, N m s/rad): the modal law then differs from
the per-corner skyhook only by the coupling it leaves out and the groundhook it drops.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["CAR_LAWS", "MODAL_GAIN_NAMES", "MODAL_SKYHOOK", "modal_distribution", "modal_gains"]

Array = NDArray[np.float64]
MODAL_SKYHOOK = 100  # a car law's id, apart from the quarter car's LAW_IDS
MODAL_GAIN_NAMES = ("c_heave", "c_pitch", "c_roll")  # N s/m, N m s/rad, N m s/rad
# the laws the full car runs: the quarter car's semi-active per-corner laws and its own
CAR_LAWS = ("passive", "skyhook", "groundhook", "hybrid", "hybrid-ideal", "modal-skyhook")


def modal_distribution(positions: Array) -> Array:
    """The minimum-norm suspension forces per unit body force and moments.

    Parameters
    ----------
    positions : (corners, 2) ndarray
        x forward and y left of each corner (m).

    Returns
    -------
    (corners, 3) ndarray
        f = D F: the suspension forces (N) giving the body's heave force F_z (N), pitch
        moment (N m) and roll moment (N m).
    """
    p = np.vstack([np.ones(len(positions)), positions[:, 0], positions[:, 1]])
    return np.asarray(p.T @ np.linalg.inv(p @ p.T))


def modal_gains(c_sky1: float, positions: Array) -> tuple[float, float, float]:
    """The default modal gains (module docstring).

    Parameters
    ----------
    c_sky1 : float
        The per-corner sky gain (N s/m).
    positions : (corners, 2) ndarray
        x forward and y left of each corner (m).

    Returns
    -------
    (float, float, float)
        c_heave (N s/m), c_pitch and c_roll (N m s/rad).
    """
    x, y = positions[:, 0], positions[:, 1]
    return (c_sky1 * len(positions), c_sky1 * float(np.sum(x * x)), c_sky1 * float(np.sum(y * y)))
