"""The whole vehicle: a rigid body (heave, pitch, roll) on four IWM-suspension corners.

Beyond the paper, which models a quarter car. Each corner is the paper's model of one wheel
(``models.build_model``: the DVA 5-DOF of eq. 20 or the traditional 3-DOF of eq. 19) whose
sprung "body" is the point of the car body above that wheel, at height
``z + x theta + y phi`` (small angles): x forward of the centre of gravity, y to the left,
theta the pitch (nose up positive), phi the roll (left side up positive). The corner's own
``m_b`` is not used: the body's mass and inertias are the car's (``CarGeometry``).

``Mechanism`` is the one generic description every consumer reads, the quarter car
included (``quarter_mechanism``): generalised coordinates with a diagonal inertia, springs,
dampers and SRM air gaps as rows of incidence on those coordinates, road inputs per spring,
and each corner's view (the corner's bodies as rows of the full coordinates) that the
per-corner damper laws and outputs take. ``car_kernel`` integrates it and
``car_spectral`` computes its exact stationary response.

Geometry and inertia (``CarGeometry`` defaults, assumed): 1,400 kg sprung, the paper's 350 kg
quarter four times; a = 1.2 m, b = 1.5 m (wheelbase 2.7 m), track 1.6 m, pitch inertia
2,000 kg m^2, roll inertia 500 kg m^2: a C-segment saloon as issue 36 sizes it. The pitch
inertia gives a dynamic index I_y / (m a b) = 0.79, inside the 0.8-1.2 that Gillespie
(Fundamentals of Vehicle Dynamics, SAE 1992, ch. 5) gives for cars, near its low end; the
roll radius of gyration 0.60 m is 0.37 of the track. The products of inertia are taken as 0
(principal axes through the centre of gravity).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from iwm_core.errors import ConfigError
from iwm_core.physics.models import ROAD, LumpedModel

__all__ = ["BODY_MODES", "CORNERS", "CarGeometry", "Mechanism", "full_car_mechanism", "quarter_mechanism"]

Array = NDArray[np.float64]
CORNERS = ("fl", "fr", "rl", "rr")  # front left, front right, rear left, rear right
BODY_MODES = ("heave", "pitch", "roll")  # m, rad, rad
TRACKS = ("left", "right")


@dataclass(frozen=True)
class CarGeometry:
    """The car body's mass (kg), inertias (kg m^2) and where its wheels and seat are (m).

    ``a``/``b``: the front/rear axle ahead of/behind the centre of gravity; ``track``: between
    the left and right wheels (front and rear alike); ``seat_x``/``seat_y``: the driver's seat,
    forward of and left of the centre of gravity, where the ride comfort is taken.
    Defaults assumed (module docstring)."""

    mass: float = 1400.0
    pitch_inertia: float = 2000.0
    roll_inertia: float = 500.0
    a: float = 1.2
    b: float = 1.5
    track: float = 1.6
    seat_x: float = 0.0
    seat_y: float = 0.35

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"car.{f.name} = {value!r}: must be a finite number")
        for name in ("mass", "pitch_inertia", "roll_inertia", "a", "b", "track"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"car.{name} = {getattr(self, name)!r}: must be > 0")
        if not -self.b <= self.seat_x <= self.a:
            raise ConfigError(f"car.seat_x = {self.seat_x!r} m: must lie between the axles, [{-self.b:g}, {self.a:g}]")
        if abs(self.seat_y) > self.track / 2:
            raise ConfigError(f"car.seat_y = {self.seat_y!r} m: must lie within the track, "
                              f"[{-self.track / 2:g}, {self.track / 2:g}]")

    @property
    def wheelbase(self) -> float:
        return self.a + self.b

    def corner_positions(self) -> Array:
        """(4, 2) x forward and y left of each corner (``CORNERS`` order), m."""
        half = self.track / 2
        return np.array([[self.a, half], [self.a, -half], [-self.b, half], [-self.b, -half]])

    @staticmethod
    def from_mapping(values: Mapping[str, object]) -> CarGeometry:
        """A geometry from ``car.<field>`` or ``<field>`` keys (a design file's), the rest defaults.

        Parameters
        ----------
        values : mapping of str to number
            Field values (SI); an unknown key is refused naming the known ones.

        Returns
        -------
        CarGeometry
            Validated.
        """
        known = {f.name for f in fields(CarGeometry)}
        picked: dict[str, float] = {}
        for key, value in values.items():
            name = key.removeprefix("car.")
            if name not in known:
                raise ConfigError(f"unknown car parameter {key!r}: allowed are {', '.join(sorted(known))}")
            picked[name] = value  # type: ignore[assignment]  # checked by __post_init__
        return CarGeometry(**picked)


@dataclass(frozen=True, eq=False)
class Mechanism:
    """A linear multibody model as rows of incidence on its generalised coordinates (SI).

    Springs: stretch ``spring_rows @ x - spring_road @ z`` (z the road inputs' heights), force
    ``spring_k`` times it. Dampers: rate ``damper_rows @ v``. Gaps: ``gap_rows @ x``, the
    rotor's displacement from its stator where each SRM pulls. Corner c's bodies, in its
    quarter model's order, are ``corner_views[c] @ x``; its dampers are ``corner_dampers[c]``
    (suspension, absorber) and it stands on road input ``corner_road[c]``. ``corner_model``
    is the corner's quarter model (all corners share its structure)."""

    name: str
    coordinates: tuple[str, ...]
    inertia: Array  # (n,) kg or kg m^2
    spring_rows: Array  # (springs, n)
    spring_road: Array  # (springs, roads)
    spring_k: Array  # (springs,) N/m
    damper_rows: Array  # (dampers, n)
    damper_c: Array  # (dampers,) N s/m, passive
    damper_names: tuple[str, ...]
    gap_rows: Array  # (corners, n)
    corner_names: tuple[str, ...]
    corner_views: Array  # (corners, m, n)
    corner_dampers: NDArray[np.int64]  # (corners, dampers per corner)
    corner_road: NDArray[np.int64]  # (corners,)
    corner_model: LumpedModel
    body_rows: Array  # (modes, n): heave, pitch, roll of the car body (empty for a quarter car)

    @property
    def n_dof(self) -> int:
        return len(self.coordinates)

    @property
    def n_roads(self) -> int:
        return int(self.spring_road.shape[1])

    def stiffness_matrix(self, gap_stiffness: float = 0.0) -> Array:
        """The stiffness matrix.

        Parameters
        ----------
        gap_stiffness : float, default 0.0
            A spring across every air gap (N/m; negative: the SRM's linearised pull).

        Returns
        -------
        (n, n) ndarray
            K (N/m, N/rad, N m/rad by coordinate).
        """
        k = (self.spring_rows.T * self.spring_k) @ self.spring_rows
        return np.asarray(k + gap_stiffness * self.gap_rows.T @ self.gap_rows)

    def damping_matrix(self, coefficients: Array | None = None) -> Array:
        """The damping matrix.

        Parameters
        ----------
        coefficients : (dampers,) array_like, optional
            Each damper's coefficient (N s/m); default the passive ones.

        Returns
        -------
        (n, n) ndarray
            C.
        """
        c = self.damper_c if coefficients is None else np.asarray(coefficients, float)
        return np.asarray((self.damper_rows.T * c) @ self.damper_rows)

    def road_matrix(self) -> Array:
        """(n, roads): generalised force per metre of each road input (N/m)."""
        return np.asarray((self.spring_rows.T * self.spring_k) @ self.spring_road)

    def static_equilibrium(self, road: Array) -> Array:
        """The positions at rest on road inputs ``road`` (m): K x = R z (the SRM's pull, zero at
        a centred gap, left out). A quarter car on a road at height h: every body at h.

        Parameters
        ----------
        road : (roads,) array_like
            Each road input's height (m).

        Returns
        -------
        (n,) ndarray
            Generalised positions (m, rad).
        """
        return np.asarray(np.linalg.solve(self.stiffness_matrix(), self.road_matrix() @ np.asarray(road, float)))

    def corner_tyre_rows(self) -> Array:
        """(corners, n): the tyre body's height of each corner (TD = that - its road)."""
        tyre = self.corner_model.index(self.corner_model.tyre)
        return np.asarray(self.corner_views[:, tyre, :])


def _corner_view(model: LumpedModel, n: int, body_row: Array, first: int) -> tuple[Array, dict[str, int]]:
    """Corner rows: its body as ``body_row``, its other bodies at ``first``, ``first + 1`` ..."""
    view = np.zeros((model.n_dof, n))
    slots: dict[str, int] = {}
    j = first
    for i, body in enumerate(model.bodies):
        if body == model.body:
            view[i] = body_row
        else:
            view[i, j] = 1.0
            slots[body] = j
            j += 1
    return view, slots


def _assemble(name: str, coordinates: list[str], inertia: list[float], corners: Sequence[LumpedModel],
              views: list[Array], corner_names: Sequence[str], body_rows: Array) -> Mechanism:
    springs: list[Array] = []
    roads: list[Array] = []
    dampers: list[Array] = []
    gaps: list[Array] = []
    rates: list[float] = []
    coeffs: list[float] = []
    damper_names: list[str] = []
    corner_dampers: list[list[int]] = []
    for c, (model, view) in enumerate(zip(corners, views)):
        for s, row in zip(model.springs, model.spring_incidence):
            springs.append(row @ view)
            road = np.zeros(len(corners))
            road[c] = 1.0 if s.lower == ROAD else 0.0
            roads.append(road)
            rates.append(s.stiffness)
        mine: list[int] = []
        for d, row in zip(model.dampers, model.damper_incidence):
            mine.append(len(dampers))
            dampers.append(row @ view)
            coeffs.append(d.coefficient)
            damper_names.append(d.name if len(corners) == 1 else f"{corner_names[c]}.{d.name}")
        corner_dampers.append(mine)
        gaps.append(model.gap_incidence @ view)
    return Mechanism(name, tuple(coordinates), np.array(inertia, float), np.array(springs), np.array(roads),
                     np.array(rates, float), np.array(dampers), np.array(coeffs, float), tuple(damper_names),
                     np.array(gaps), tuple(corner_names), np.stack(views), np.array(corner_dampers, np.int64),
                     np.arange(len(corners), dtype=np.int64), corners[0], body_rows)


def quarter_mechanism(model: LumpedModel) -> Mechanism:
    """The quarter car as a ``Mechanism``: its bodies the coordinates, one corner, one road.

    Parameters
    ----------
    model : LumpedModel
        Eq. 19 or eq. 20 (``build_model``).

    Returns
    -------
    Mechanism
        The same model: its matrices equal the ``LumpedModel``'s.
    """
    n = model.n_dof
    return _assemble(model.name, list(model.bodies), list(model.masses), [model], [np.eye(n)], ("quarter",),
                     np.zeros((0, n)))


def full_car_mechanism(geometry: CarGeometry, corners: Sequence[LumpedModel]) -> Mechanism:
    """The full car: heave, pitch and roll of the body, then each corner's own bodies.

    Parameters
    ----------
    geometry : CarGeometry
        The body and where its wheels are.
    corners : sequence of 4 LumpedModel
        The corners in ``CORNERS`` order (fl, fr, rl, rr), all of one structure (DVA or
        traditional); each one's ``m_b`` is not used.

    Returns
    -------
    Mechanism
        3 + 4 (m - 1) coordinates (m the corner model's bodies): 19 for DVA corners.
    """
    if len(corners) != len(CORNERS):
        raise ConfigError(f"a full car has {len(CORNERS)} corners, got {len(corners)}")
    if len({c.bodies for c in corners}) != 1:
        raise ConfigError("the four corners must be of one model (all dva or all traditional)")
    per_corner = corners[0].n_dof - 1
    n = len(BODY_MODES) + len(CORNERS) * per_corner
    coordinates = list(BODY_MODES)
    inertia = [geometry.mass, geometry.pitch_inertia, geometry.roll_inertia]
    views = []
    for c, (name, model, (x, y)) in enumerate(zip(CORNERS, corners, geometry.corner_positions())):
        body_row = np.zeros(n)
        body_row[:3] = (1.0, x, y)
        view, slots = _corner_view(model, n, body_row, 3 + c * per_corner)
        views.append(view)
        for body, _slot in sorted(slots.items(), key=lambda item: item[1]):
            coordinates.append(f"{name}.{body}")
            inertia.append(model.masses[model.index(body)])
    return _assemble("full_car", coordinates, inertia, corners, views, CORNERS, np.eye(3, n))
