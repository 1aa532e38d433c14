"""The full car a node runs, from the same parameters as the quarter car's (beyond the paper).

A design file (``params_file``) may hold, beside the corners' symbols (``k_s: 23192.0``), the
body's ``car.<field>`` keys (``car.pitch_inertia: 2200``, ``CarGeometry``): the plant, the
controller and the road node read the same file, the road node for the car's track and
wheelbase. Every corner is the dva model of that design.
"""

from __future__ import annotations

from pathlib import Path

from iwm_core.control.law_ids import SEMI_ACTIVE
from iwm_core.physics.car import CarGeometry
from iwm_core.physics.parameters import read_flat_overrides
from iwm_core.sim.car_simulation import CarConfig
from iwm_core.sim.scenario import Scenario, for_law, node_plant_config, plant_and_limits

__all__ = ["CAR_KEY_PREFIX", "car_for_law", "node_car_config", "node_car_geometry", "split_car_keys"]

CAR_KEY_PREFIX = "car."


def split_car_keys(overrides: dict[str, float]) -> tuple[dict[str, float], dict[str, float]]:
    """A design file's values split into the corners' and the body's.

    Parameters
    ----------
    overrides : dict of str to float
        The file's values by key.

    Returns
    -------
    (dict, dict)
        The corner symbols' values, and the ``car.*`` keys' (SI).
    """
    car = {k: v for k, v in overrides.items() if k.startswith(CAR_KEY_PREFIX)}
    return {k: v for k, v in overrides.items() if k not in car}, car


def node_car_geometry(params_file: str) -> CarGeometry:
    """The car body a design file sets.

    Parameters
    ----------
    params_file : str
        The file ("" none).

    Returns
    -------
    CarGeometry
        Its ``car.*`` keys on the defaults.
    """
    values = read_flat_overrides(Path(params_file)) if params_file else {}
    return CarGeometry.from_mapping(split_car_keys(values)[1])


def node_car_config(params_file: str, speed_kmh: float, radial_force: bool, dt: float = 1e-3,
                    semi_active: bool = True, actuation: str = SEMI_ACTIVE, design: str = "table3") -> CarConfig:
    """The car of a node's parameters: four equal dva corners (``scenario.node_plant_config`` of
    the design and the file's corner symbols), the body of its ``car.*`` keys.

    Parameters
    ----------
    params_file : str
        A design file ("" none).
    speed_kmh, radial_force, dt, semi_active, actuation, design
        As ``node_plant_config``'s.

    Returns
    -------
    CarConfig
        Validated (ConfigError names a bad key or value).
    """
    values = read_flat_overrides(Path(params_file)) if params_file else {}
    corner_values, car_values = split_car_keys(values)
    corner = node_plant_config("dva", "", speed_kmh, radial_force, dt, semi_active, actuation, design,
                               overrides=corner_values)
    return CarConfig.uniform(CarGeometry.from_mapping(car_values), corner)


def car_for_law(scenario: Scenario, overrides: dict[str, float], law: str) -> CarConfig:
    """The car ``simulate --model full_car`` runs (and ``sweep`` with ``model: full_car``): four
    equal corners of ``scenario.model`` with ``overrides``, the body of their ``car.*`` keys,
    on the plant ``law`` runs on (passive: no damper ranges).

    Parameters
    ----------
    scenario : Scenario
        The corners' model, speed, dt and radial force.
    overrides : dict of str to float
        The design on Table 1's values: corner symbols, and ``car.*`` keys for the body (SI).
    law : str
        A car law (``CAR_LAWS``); the modal skyhook runs on the hybrid's dampers.

    Returns
    -------
    CarConfig
        Validated (ConfigError names a bad key or value).
    """
    corner_values, car_values = split_car_keys(overrides)
    corner, _ = plant_and_limits(scenario, corner_values)
    corner = for_law(corner, "hybrid" if law == "modal-skyhook" else law)
    return CarConfig.uniform(CarGeometry.from_mapping(car_values), corner)
