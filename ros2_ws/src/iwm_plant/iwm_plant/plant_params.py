"""The plant node's parameters: its frozen config, each field declared once as the parameter."""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from rclpy.node import Node

from iwm_core.control.law_ids import ACTUATIONS, SEMI_ACTIVE
from iwm_core.loop.policy import PolicyConfig
from iwm_core.physics.plant import Plant
from iwm_core.sim.car_plant import CarPlant
from iwm_core.sim.scenario import design_values, node_plant_config
from iwm_runtime.params import ParameterError, declare_config, param, parameter_types, shared, table
from iwm_runtime.shared_params import (
    CPU,
    DESIGN,
    DT,
    MODEL,
    PARAMS_FILE,
    RADIAL_FORCE,
    RT_PRIORITY,
    SPEED_KMH,
    with_model_design,
)

__all__ = [
    "PARAMETERS",
    "SUMMARY",
    "PlantNodeConfig",
    "declare_parameters",
    "make_plant",
    "parameter_types_of_node",
    "policy_config",
]


@dataclass(frozen=True)
class PlantNodeConfig:
    """The plant node's parameters (``--help`` lists them in this order)."""

    model: str = shared(MODEL)
    design: str = shared(DESIGN)
    params_file: str = shared(PARAMS_FILE)
    radial_force: bool = shared(RADIAL_FORCE)
    speed_kmh: float = shared(SPEED_KMH)
    dt: float = shared(DT)
    mode: str = param("realtime", "realtime (steady-clock deadlines) or lockstep (deterministic)",
                      choices=("realtime", "lockstep"))
    duration: float = param(0.0, "sim seconds to run, 0 = until stopped (s)", range=(0.0, 1e6))
    command_timeout: float = param(0.02, "fail-safe to passive after this long without a fresh command (s of sim "
                                         "time)", range=(0.001, 10.0), dynamic=True)
    semi_active: bool = param(True, "damper ranges of dampers.yaml (false: the passive model only)")
    actuation: str = param(SEMI_ACTIVE, "what a damper slot is: semi-active (commanded a coefficient) or force (a "
                                        "passive damper beside an ideal actuator, commanded a coefficient and a "
                                        "force: the hybrid-ideal law's plant)", choices=ACTUATIONS)
    damper_lag_s: float = param(0.0, "the dampers' first-order response time: the coefficient applied follows the "
                                     "command with this time constant (s; 0: ideal; an MR damper settles in about "
                                     "5-15 ms)", range=(0.0, 1.0))
    wait_subscribers: int = param(0, "start only once the outputs have this many subscribers (1: a recorder)",
                                  range=(0, 100))
    wait_controller: bool = param(True, "start only once a controller (publishing commands, subscribed to states) "
                                        "is matched")
    clock_every: int = param(10, "publish /clock every N steps (10: 100 Hz)", range=(1, 1000))
    record_every: int = param(10, "steps per message of iwm/outputs and iwm/applied (JointTrajectory batches, one "
                                  "point a step; 10: 100 messages a second)", range=(1, 1000))
    diagnostics_period: float = param(1.0, "wall seconds between /diagnostics reports (s)", range=(0.05, 60.0))
    timer_probe: float = param(0.2, "realtime: the share of the run's wall time a thread of the plant spends as a "
                                    "bare 1 kHz sleep loop, in 0.25 s bursts, so the report says how many stale "
                                    "steps the machine's own timer would have caused (about 11 us of CPU a "
                                    "wake-up; 0: none)", range=(0.0, 1.0))
    confirm_recording: float = param(10.0, "with wait_subscribers: s of wall time the plant waits at the end of its "
                                           "run for the recorder of its namespace to report the last step written "
                                           "to its bag; none in time: the recording is lost, exit status 4 (0: not "
                                           "waited for, e.g. under ros2 bag record, which reports nothing)",
                                     range=(0.0, 3600.0))
    stall_timeout: float = param(10.0, "a run without progress (lockstep) or on the fail-safe (realtime) this long "
                                       "stops with status 4 (s of wall time)", range=(0.1, 3600.0), dynamic=True)
    road_timeout: float = param(0.5, "realtime: holding the last road height this long stops the run with status 4 "
                                     "(s of sim time)", range=(0.01, 3600.0), dynamic=True)
    rt_priority: int = shared(RT_PRIORITY)
    cpu: int = shared(CPU)
    controller_node: str = param("iwm_controller", "the node whose damper commands are applied (its name, "
                                                   "resolved in the plant's namespace); any other sender is "
                                                   "refused and reported")
    road_node: str = param("iwm_road", "the node whose road preview is stepped on (resolved in the plant's "
                                       "namespace)")


PARAMETERS = table(PlantNodeConfig)
SUMMARY = ("Plant node: integrates the IWM-suspension and SRM air-gap dynamics at a fixed step, publishes "
           "state, outputs, /clock and /diagnostics, applies the damper commands.")


def parameter_types_of_node() -> dict[str, type]:
    """The plant node's parameters, by name: their types (for ``--params-file`` checks).

    Returns
    -------
    dict of str to type
        Every parameter's type, the automatic ones included.
    """
    return parameter_types(PARAMETERS)


def declare_parameters(node: Node) -> PlantNodeConfig:
    """Declare the plant's parameters on ``node``; its config from their values.

    Parameters
    ----------
    node : Node
        The plant node (its ``model`` override picks the default design).

    Returns
    -------
    PlantNodeConfig
        The frozen config.
    """
    return declare_config(node, PlantNodeConfig, with_model_design(node, PARAMETERS))


def policy_config(cfg: PlantNodeConfig) -> PolicyConfig:
    """The step policy's settings from the node's: timeouts in steps, the stall bound in ns.

    Parameters
    ----------
    cfg : PlantNodeConfig
        The plant's config.

    Returns
    -------
    PolicyConfig
        The policy's.
    """
    return PolicyConfig(int(round(cfg.dt * 1e9)), int(round(cfg.command_timeout / cfg.dt)),
                        int(round(cfg.road_timeout / cfg.dt)), int(cfg.stall_timeout * 1e9), cfg.mode == "lockstep")


def make_plant(cfg: PlantNodeConfig, full_car: bool) -> tuple[Plant | CarPlant, dict[str, float]]:
    """The quarter car's plant, or the full car's (``model`` full_car), and the design it runs
    by name (what iwm/config says of it).

    Parameters
    ----------
    cfg : PlantNodeConfig
        The plant's config.
    full_car : bool
        The full car (its ``car.*`` geometry from the design file).

    Returns
    -------
    (Plant or CarPlant, dict of str to float)
        The plant, and its design's values by name.
    """
    c = cfg
    if full_car:
        from iwm_core.sim.car_scenario import node_car_config

        if c.damper_lag_s:
            raise ParameterError(f"damper_lag_s = {c.damper_lag_s:g} s: the full car models ideal dampers (0)")
        car = node_car_config(c.params_file, c.speed_kmh, c.radial_force, c.dt, c.semi_active, c.actuation,
                              c.design)
        values = {**design_values(car.corners[0]), **{f"car.{k}": v for k, v in asdict(car.geometry).items()}}
        return CarPlant(car), values
    config = replace(node_plant_config(c.model, c.params_file, c.speed_kmh, c.radial_force, c.dt, c.semi_active,
                                       c.actuation, c.design), damper_lag_s=c.damper_lag_s)
    return Plant(config), design_values(config)
