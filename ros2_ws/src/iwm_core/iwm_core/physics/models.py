"""Lumped-mass IWM-suspension models: the traditional 3 DOF (eq. 19) and the DVA 5 DOF (eq. 20).

A model is masses, springs and dampers between named bodies (or the road), assembled
into mass and stiffness matrices and damper incidence vectors. The integrator and the
spectral oracle both consume this one description.

Radial-force sign: the paper writes +F_d on the stator+axle mass in eq. 19 but on the
rotor in eq. 20. Physics decides: the magnetic pull always draws the rotor towards the
side where the gap is smaller, so in both models it acts as a negative stiffness between
rotor and stator (``epsilon = x_rotor - x_stator``), as in eq. 20.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from iwm_core.errors import ConfigError
from iwm_core.physics.parameters import DvaParameters, SuspensionParameters, TraditionalParameters

__all__ = [
    "OUTPUT_DISPLAY",
    "OUTPUT_NAMES",
    "ROAD",
    "Damper",
    "LumpedModel",
    "Spring",
    "bearing_stiffness",
    "build_model",
]

Array = NDArray[np.float64]
ROAD = "road"
OUTPUT_NAMES = ("SMA", "TD", "SD", "MGD")
# how each output is shown to people (the plots, the live view): long name, scale from SI and
# the unit shown, the SI prefix of its size (mm of tyre and suspension travel, µm of air gap)
OUTPUT_DISPLAY = {"SMA": ("sprung-mass acceleration", 1.0, "m/s²"), "TD": ("tyre deflection", 1e3, "mm"),
                  "SD": ("suspension deflection", 1e3, "mm"), "MGD": ("magnetic gap deformation", 1e6, "µm")}


@dataclass(frozen=True)
class Spring:
    """A linear spring (N/m) between two bodies, or a body and the road."""

    name: str
    upper: str
    lower: str
    stiffness: float


@dataclass(frozen=True)
class Damper:
    """A viscous damper (N s/m) between two bodies; the semi-active ones are commanded."""

    name: str
    upper: str
    lower: str
    coefficient: float


@dataclass(frozen=True)
class LumpedModel:
    """A vertical lumped-mass model with named bodies and the four performance outputs.

    Outputs: SMA = acceleration of ``body``; TD = x(``tyre``) - x_road;
    SD = x(``body``) - x(``axle``); MGD = x(``rotor``) - x(``stator``).
    """

    name: str
    bodies: tuple[str, ...]
    masses: tuple[float, ...]
    springs: tuple[Spring, ...]
    dampers: tuple[Damper, ...]
    body: str
    axle: str
    tyre: str
    rotor: str
    stator: str

    @property
    def n_dof(self) -> int:
        return len(self.bodies)

    def index(self, body: str) -> int:
        """The position of a body in the state vector.

        Parameters
        ----------
        body : str
            A body's name (``bodies``).

        Returns
        -------
        int
            Its index in x (and in v); ValueError for a body the model does not have.
        """
        return self.bodies.index(body)

    def _incidence(self, upper: str, lower: str) -> Array:
        e = np.zeros(self.n_dof)
        e[self.index(upper)] += 1.0
        if lower != ROAD:
            e[self.index(lower)] -= 1.0
        return e

    @property
    def mass_vector(self) -> Array:
        return np.array(self.masses, dtype=float)

    def stiffness_matrix(self, extra_rotor_stator: float = 0.0) -> Array:
        """The stiffness matrix, road springs grounded.

        Parameters
        ----------
        extra_rotor_stator : float, default 0.0
            A spring (N/m) added between rotor and stator (negative: the SRM's linearised pull).

        Returns
        -------
        (n, n) ndarray
            K (N/m).
        """
        k = np.zeros((self.n_dof, self.n_dof))
        for s in self.springs:
            e = self._incidence(s.upper, s.lower)
            k += s.stiffness * np.outer(e, e)
        e = self._incidence(self.rotor, self.stator)
        return k + extra_rotor_stator * np.outer(e, e)

    def road_force_vector(self) -> Array:
        """Force on each body per metre of road displacement (N/m)."""
        f = np.zeros(self.n_dof)
        for s in self.springs:
            if s.lower == ROAD:
                f[self.index(s.upper)] += s.stiffness
        return f

    @property
    def spring_rates(self) -> Array:
        return np.array([s.stiffness for s in self.springs], dtype=float)

    @property
    def spring_ends(self) -> NDArray[np.int64]:
        """(upper, lower) body index per spring; lower = -1 for the road."""
        return np.array([(self.index(s.upper), -1 if s.lower == ROAD else self.index(s.lower))
                         for s in self.springs], dtype=np.int64)

    def spring_tree(self) -> tuple[Array, Array, Array]:
        """(E, r, k) of springs forming a spanning tree (one per body): the stretches are
        q = E x - r z (z the road height), k their rates (N/m). ConfigError otherwise."""
        n = self.n_dof
        if len(self.springs) != n:
            raise ConfigError(f"the springs must form a tree: {len(self.springs)} springs, {n} bodies")
        e = np.zeros((n, n))
        r_road = np.zeros(n)
        for i, s in enumerate(self.springs):
            e[i, self.index(s.upper)] = 1.0
            if s.lower == ROAD:
                r_road[i] = 1.0
            else:
                e[i, self.index(s.lower)] = -1.0
        return e, r_road, np.array([s.stiffness for s in self.springs], float)

    @property
    def damper_ends(self) -> NDArray[np.int64]:
        """(upper, lower) body index per damper."""
        return np.array([(self.index(d.upper), self.index(d.lower)) for d in self.dampers],
                        dtype=np.int64)

    @property
    def spring_incidence(self) -> Array:
        """Rows e_s with e_s . x the stretch of spring s (m), the road's height apart."""
        return np.array([self._incidence(s.upper, s.lower) for s in self.springs])

    @property
    def gap_incidence(self) -> Array:
        """e with e . x the rotor's displacement from the stator (m): where the SRM's pull acts."""
        return self._incidence(self.rotor, self.stator)

    @property
    def damper_incidence(self) -> Array:
        """Rows e_j with e_j . v the relative velocity across damper j (m/s)."""
        return np.array([self._incidence(d.upper, d.lower) for d in self.dampers])

    @property
    def damper_coefficients(self) -> Array:
        return np.array([d.coefficient for d in self.dampers], dtype=float)

    @property
    def damper_names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dampers)

    def output_indices(self) -> tuple[int, int, int, int, int]:
        """(body, axle, tyre, rotor, stator) positions in the displacement vector."""
        return (self.index(self.body), self.index(self.axle), self.index(self.tyre),
                self.index(self.rotor), self.index(self.stator))


def build_model(params: SuspensionParameters) -> LumpedModel:
    """The lumped model of a parameter set: eq. 19 (traditional, 3-DOF) or eq. 20 (DVA, 5-DOF).

    Parameters
    ----------
    params : SuspensionParameters
        Masses (kg), spring rates (N/m) and damper coefficients (N s/m).

    Returns
    -------
    LumpedModel
        Bodies, springs and dampers as element lists, with their matrices.
    """
    if isinstance(params, TraditionalParameters):
        return LumpedModel(
            name="traditional",
            bodies=("body", "stator_axle", "rotor_wheel"),
            masses=(params.m_b, params.m_sa, params.m_wa),
            springs=(
                Spring("suspension", "body", "stator_axle", params.k_s),
                Spring("bearing", "rotor_wheel", "stator_axle", params.k_sa),
                Spring("tyre", "rotor_wheel", ROAD, params.k_t),
            ),
            dampers=(Damper("suspension", "body", "stator_axle", params.c_s),),
            body="body", axle="stator_axle", tyre="rotor_wheel",
            rotor="rotor_wheel", stator="stator_axle",
        )
    if isinstance(params, DvaParameters):
        return LumpedModel(
            name="dva",
            bodies=("body", "rotor", "stator", "axle", "wheel"),
            masses=(params.m_b, params.m_r, params.m_s, params.m_k1, params.m_w1),
            springs=(
                Spring("suspension", "body", "axle", params.k_s),
                Spring("bearing", "rotor", "stator", params.k_b),
                Spring("absorber", "stator", "axle", params.k_d),
                Spring("axle_wheel", "axle", "wheel", params.k_sa),
                Spring("tyre", "wheel", ROAD, params.k_t),
            ),
            dampers=(
                Damper("suspension", "body", "axle", params.c_s),
                Damper("absorber", "stator", "axle", params.c_d),
            ),
            body="body", axle="axle", tyre="wheel", rotor="rotor", stator="stator",
        )
    raise TypeError(f"unsupported parameter set {type(params).__name__}")


def bearing_stiffness(params: SuspensionParameters) -> float:
    """The stiffness between rotor and stator.

    Parameters
    ----------
    params : SuspensionParameters
        A DVA or traditional parameter set.

    Returns
    -------
    float
        k_b (DVA) or k_sa (traditional), N/m.
    """
    return params.k_b if isinstance(params, DvaParameters) else params.k_sa
