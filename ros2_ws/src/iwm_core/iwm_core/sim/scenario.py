"""A run as a user names it (model, road, speed, seed, overrides) turned into plant inputs."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path

from iwm_core.control.law_ids import FORCE, SEMI_ACTIVE, actuation_of
from iwm_core.errors import ConfigError
from iwm_core.physics.limits import Limits, load_damper_limits, load_limits
from iwm_core.physics.parameters import SuspensionParameters, apply_overrides, default_parameters, read_flat_overrides
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import PAPER_DRIVE, ROAD_CLASSES, DriveSegment, RoadProfile, drive_profile
from iwm_core.physics.srm import SRM_OVERRIDE_KEYS, SrmParameters, load_srm_parameters
from iwm_core.sim.simulation import Segment, segments_for

__all__ = [
    "DEFAULT_DESIGN",
    "DESIGNS",
    "FULL_CAR",
    "MODELS",
    "NODE_MODELS",
    "ROADS",
    "BuiltScenario",
    "Scenario",
    "build_scenario",
    "default_design_values",
    "design_values",
    "for_law",
    "plant_and_limits",
    "split_overrides",
]

MODELS = ("traditional", "dva")
FULL_CAR = "full_car"  # the whole vehicle on four dva corners (physics.car), beyond the paper
NODE_MODELS = (*MODELS, FULL_CAR)  # what the nodes' model parameter takes
DESIGNS = ("table1", "table3")  # the passive designs by name: the paper's Table 1, its Table 3 optimum
# the design a model runs unless told: the main job's Table 3 (the dva model's optimum, the full
# car's corners); the traditional model has the paper's Table 1 only
DEFAULT_DESIGN = {"dva": "table3", FULL_CAR: "table3", "traditional": "table1"}
ROADS = (*ROAD_CLASSES, "drive")
LIMIT_KEYS = ("stroke_limit", "gap_limit")


@dataclass(frozen=True)
class Scenario:
    model: str = "dva"
    road: str = "drive"  # a class A-H, or "drive": the paper's B, C, D sequence
    speed_kmh: float = 60.0
    duration: float = 10.0  # s; for "drive", of each segment
    seed: int = 1
    dt: float = 1e-3
    radial_force: bool = True

    def drive(self) -> tuple[DriveSegment, ...]:
        """The segments, each a whole number of steps long (6.66667 s at 1 ms is 6.667 s):
        three segments rounded one by one would end a step after the whole rounded once."""
        duration = round(self.duration / self.dt) * self.dt
        if self.road == "drive":
            return tuple(DriveSegment(s.road_class, duration) for s in PAPER_DRIVE)
        if self.road not in ROAD_CLASSES:
            raise ConfigError(f"road = {self.road!r}: must be one of {', '.join(ROADS)}")
        return (DriveSegment(self.road, duration),)

    @property
    def speed(self) -> float:
        return self.speed_kmh / 3.6

    @property
    def total_duration(self) -> float:
        return sum(s.duration for s in self.drive())


@dataclass(frozen=True)
class BuiltScenario:
    scenario: Scenario
    config: PlantConfig
    road: RoadProfile
    segments: tuple[Segment, ...]
    limits: Limits


def split_overrides(model: str, overrides: dict[str, float]
                    ) -> tuple[dict[str, float], dict[str, float], dict[str, float]]:
    """Split flat overrides into suspension, motor and limit keys.

    Parameters
    ----------
    model : str
        The model the suspension keys must belong to.
    overrides : dict of str to float
        Values by symbol (SI); an unknown key is refused, naming the known ones.

    Returns
    -------
    suspension, motor, limits : dict of str to float
        The three groups.
    """
    suspension_keys = {f.name for f in fields(default_parameters(model))}  # type: ignore[arg-type]
    susp, srm, lim = {}, {}, {}
    for key, value in overrides.items():
        if key in suspension_keys:
            susp[key] = value
        elif key in SRM_OVERRIDE_KEYS:
            srm[key] = value
        elif key in LIMIT_KEYS:
            lim[key] = value
        else:
            allowed = sorted(suspension_keys) + list(SRM_OVERRIDE_KEYS) + list(LIMIT_KEYS)
            raise ConfigError(f"unknown parameter {key!r} for the {model} model: allowed are "
                              f"{', '.join(allowed)}")
    return susp, srm, lim


def with_damper_limits(config: PlantConfig) -> PlantConfig:
    """The same plant with the semi-active dampers' ranges of dampers.yaml."""
    return replace(config, limits=load_damper_limits(config.model.damper_names))


def for_law(config: PlantConfig, law: str) -> PlantConfig:
    """The plant a named law runs on.

    Parameters
    ----------
    config : PlantConfig
        The plant, dampers unlimited or not.
    law : str
        A name of ``LAW_IDS``.

    Returns
    -------
    PlantConfig
        Passive: ``config`` as it is; a semi-active law: with the dampers' ranges of
        dampers.yaml; a force law: on force-actuated slots, limited to the same f_max.
    """
    if law == "passive":
        return config
    return replace(with_damper_limits(config), actuation=actuation_of(law))


def default_design_values(model: str) -> dict[str, float]:
    """The overrides of a model's default design on Table 1's values (``DEFAULT_DESIGN``).

    Parameters
    ----------
    model : str
        One of ``MODELS``.

    Returns
    -------
    dict of str to float
        The paper's Table 3 symbols for dva, nothing for the traditional model (N/m, N s/m).
    """
    from iwm_core import paper

    return dict(paper.TABLE3) if DEFAULT_DESIGN.get(model) == "table3" else {}


def node_plant_config(model: str, params_file: str, speed_kmh: float, radial_force: bool, dt: float = 1e-3,
                      semi_active: bool = True, actuation: str = SEMI_ACTIVE, design: str | None = None,
                      overrides: dict[str, float] | None = None) -> PlantConfig:
    """The plant a node runs or controls, from its parameters (``design`` by name, default the
    model's ``DEFAULT_DESIGN``, then
    ``params_file``'s overrides on it; "" none; or ``overrides`` already read): semi-active
    dampers, force-actuated slots (``actuation`` "force", the same f_max), or the passive model
    only (``semi_active`` False, no damper ranges)."""
    from iwm_core import paper

    design = DEFAULT_DESIGN.get(model, "table1") if design is None else design
    if design not in DESIGNS:
        raise ConfigError(f"design = {design!r}: must be one of {', '.join(DESIGNS)}")
    if design == "table3" and model != "dva":
        raise ConfigError("design = 'table3': the paper's Table 3 optimum is of the dva model")
    if overrides is None:
        overrides = read_flat_overrides(Path(params_file)) if params_file else {}
    overrides = {**(paper.TABLE3 if design == "table3" else {}), **overrides}
    config, _ = plant_and_limits(Scenario(model=model, speed_kmh=speed_kmh, dt=dt, radial_force=radial_force),
                                  overrides)
    if actuation == FORCE:
        return replace(with_damper_limits(config), actuation=FORCE)
    return with_damper_limits(config) if semi_active else config


def design_values(config: PlantConfig) -> dict[str, float]:
    """The resolved design a run uses: what a bag records of it.

    Parameters
    ----------
    config : PlantConfig
        The run's plant.

    Returns
    -------
    dict of str to float
        By the paper's symbols (``design.k_s``, N/m ...) and the dampers' ranges
        (``dampers.c_s.c_min``, N s/m ...).
    """
    values = {f"design.{f.name}": float(getattr(config.params, f.name)) for f in fields(config.params)}  # type: ignore[arg-type]
    limits = config.damper_limits
    for i, name in enumerate(config.model.damper_names):
        values |= {f"dampers.{name}.c_min": limits.c_min[i], f"dampers.{name}.c_max": limits.c_max[i],
                   f"dampers.{name}.f_max": limits.f_max[i]}
    if config.damper_lag_s:
        values["dampers.lag_s"] = config.damper_lag_s
    if config.srm is not None:
        values |= {f"motor.{key}": float(getattr(config.srm, key)) for key in SRM_OVERRIDE_KEYS
                   if hasattr(config.srm, key)}
    return values


MAX_SPEED_KMH = 250.0  # the nodes' range too
MAX_STEPS = 5_000_000  # a recorded run keeps about 50 bytes per step: 250 MB at this bound
MIN_DT = 1e-5  # s


def check_size(scenario: Scenario) -> None:
    """Refuse, before any allocation, a scenario whose arrays would not fit (every value in
    range on its own, but together asking for gigabytes)."""
    if not 0 < scenario.speed_kmh <= MAX_SPEED_KMH:
        raise ConfigError(f"speed = {scenario.speed_kmh:g} km/h: must be in (0, {MAX_SPEED_KMH:g}]")
    if not MIN_DT <= scenario.dt <= 0.01:
        raise ConfigError(f"dt = {scenario.dt:g} s: must be in [{MIN_DT:g}, 0.01]")
    steps = scenario.total_duration / scenario.dt
    if steps > MAX_STEPS:
        drive = f" (the drive's {len(scenario.drive())} segments)" if scenario.road == "drive" else ""
        raise ConfigError(f"duration {scenario.duration:g} s{drive} at dt = {scenario.dt:g} s is {steps:.3g} steps: "
                          f"must be at most {MAX_STEPS:.0e}; shorten the run or lengthen dt")
    if steps < 1:
        raise ConfigError(f"duration {scenario.total_duration:g} s is shorter than one step of {scenario.dt:g} s")


def build_scenario(scenario: Scenario, overrides: dict[str, float] | None = None
                   ) -> BuiltScenario:
    """Parameters, motor, road and segments for a scenario; every input validated.

    Parameters
    ----------
    scenario : Scenario
        Model, road, speed, duration, seed and step.
    overrides : dict of str to float, optional
        Design values replacing Table 1's, by symbol (SI).

    Returns
    -------
    BuiltScenario
        The plant configuration, the road profile and the segments.
    """
    config, limits = plant_and_limits(scenario, overrides)
    drive = scenario.drive()
    road = drive_profile(drive, scenario.speed, seed=scenario.seed)
    return BuiltScenario(scenario, config, road, segments_for(drive, scenario.dt), limits)


def plant_and_limits(scenario: Scenario, overrides: dict[str, float] | None) -> tuple[PlantConfig, Limits]:
    """The scenario's plant and output limits, validated, without its road (what a node or a
    batch of many roads needs).

    Parameters
    ----------
    scenario : Scenario
        Model, speed, dt and whether the radial force is on (its road is not made).
    overrides : dict of str to float, optional
        Design, motor and limit values replacing the shipped ones, by symbol (SI).

    Returns
    -------
    (PlantConfig, Limits)
        The plant (no damper ranges: see ``with_damper_limits``) and the 3-sigma limits (m).
    """
    if scenario.model not in MODELS:
        raise ConfigError(f"model = {scenario.model!r}: must be one of {', '.join(MODELS)}")
    check_size(scenario)
    susp, srm_over, lim_over = split_overrides(scenario.model, overrides or {})
    params: SuspensionParameters = apply_overrides(default_parameters(scenario.model), susp)
    srm: SrmParameters | None = load_srm_parameters(overrides=srm_over) if scenario.radial_force else None
    return PlantConfig(params, srm, scenario.speed, scenario.dt), load_limits(overrides=lim_over)
