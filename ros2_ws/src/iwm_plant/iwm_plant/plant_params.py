"""The plant node's parameters: one declaration table, the frozen config built from it."""

from __future__ import annotations

from dataclasses import dataclass

from rclpy.node import Node

from iwm_core.control.law_ids import ACTUATIONS, SEMI_ACTIVE
from iwm_core.loop.policy import PolicyConfig
from iwm_runtime.params import Param, declare, parameter_types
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

__all__ = ["PARAMETERS", "SUMMARY", "PlantNodeConfig", "declare_parameters"]


@dataclass(frozen=True)
class PlantNodeConfig:
    model: str
    design: str
    params_file: str
    radial_force: bool
    speed_kmh: float
    dt: float
    mode: str
    duration: float  # s of sim time, 0 = run until stopped
    command_timeout: float  # s of sim time
    semi_active: bool  # damper ranges of dampers.yaml (else the passive model only)
    actuation: str  # semi-active dampers, or force: passive dampers beside ideal actuators
    damper_lag_s: float  # s, the dampers' first-order response time (0: ideal)
    clock_every: int  # steps between /clock messages
    record_every: int  # steps per message of the recorded streams (iwm/outputs, iwm/applied)
    wait_subscribers: int  # outputs subscribers needed before the first step
    wait_controller: bool  # start only once a controller is matched
    diagnostics_period: float  # s of wall time between /diagnostics reports
    timer_probe: float  # share of the wall time a thread probes the machine's timer (realtime; 0: none)
    stall_timeout: float  # s of wall time
    road_timeout: float  # s of sim time
    rt_priority: int  # SCHED_FIFO priority, 0 = normal scheduling
    cpu: int  # CPU to pin to, -1 = any
    controller_node: str  # the node commands are taken from (resolved in the plant's namespace)
    road_node: str  # the node the road is taken from


PARAMETERS = (
    MODEL, DESIGN, PARAMS_FILE, RADIAL_FORCE, SPEED_KMH, DT,
    Param("mode", "realtime", "realtime (steady-clock deadlines) or lockstep (deterministic)",
          choices=("realtime", "lockstep")),
    Param("duration", 0.0, "sim seconds to run, 0 = until stopped (s)", range=(0.0, 1e6)),
    Param("command_timeout", 0.02, "fail-safe to passive after this long without a fresh command (s of sim time)",
          range=(0.001, 10.0), dynamic=True),
    Param("semi_active", True, "damper ranges of dampers.yaml (false: the passive model only)"),
    Param("actuation", SEMI_ACTIVE, "what a damper slot is: semi-active (commanded a coefficient) or force (a passive "
                                    "damper beside an ideal actuator, commanded a coefficient and a force: the "
                                    "hybrid-ideal law's plant)", choices=ACTUATIONS),
    Param("damper_lag_s", 0.0, "the dampers' first-order response time: the coefficient applied follows the command "
                               "with this time constant (s; 0: ideal; an MR damper settles in about 5-15 ms)",
          range=(0.0, 1.0)),
    Param("wait_subscribers", 0, "start only once the outputs have this many subscribers (1: a recorder)",
          range=(0, 100)),
    Param("wait_controller", True, "start only once a controller (publishing commands, subscribed to states) "
                                   "is matched"),
    Param("clock_every", 10, "publish /clock every N steps (10: 100 Hz)", range=(1, 1000)),
    Param("record_every", 10, "steps per message of iwm/outputs and iwm/applied (JointTrajectory batches, one point "
                              "a step; 10: 100 messages a second)", range=(1, 1000)),
    Param("diagnostics_period", 1.0, "wall seconds between /diagnostics reports (s)", range=(0.05, 60.0)),
    Param("timer_probe", 0.2, "realtime: the share of the run's wall time a thread of the plant spends as a bare 1 kHz "
                              "sleep loop, in 0.25 s bursts, so the report says how many stale steps the machine's own "
                              "timer would have caused (about 11 us of CPU a wake-up; 0: none)", range=(0.0, 1.0)),
    Param("stall_timeout", 10.0, "a run without progress (lockstep) or on the fail-safe (realtime) this long "
                                 "stops with status 4 (s of wall time)", range=(0.1, 3600.0), dynamic=True),
    Param("road_timeout", 0.5, "realtime: holding the last road height this long stops the run with status 4 "
                               "(s of sim time)", range=(0.01, 3600.0), dynamic=True),
    RT_PRIORITY, CPU,
    Param("controller_node", "iwm_controller", "the node whose damper commands are applied (its name, resolved in "
                                               "the plant's namespace); any other sender is refused and reported"),
    Param("road_node", "iwm_road", "the node whose road preview is stepped on (resolved in the plant's namespace)"),
)
SUMMARY = ("Plant node: integrates the IWM-suspension and SRM air-gap dynamics at a fixed step, publishes "
           "state, outputs, /clock and /diagnostics, applies the damper commands.")


def parameter_types_of_node() -> dict[str, type]:
    """The plant node's parameters, by name: their types (for ``--params-file`` checks)."""
    return parameter_types(PARAMETERS)


def declare_parameters(node: Node) -> PlantNodeConfig:
    return PlantNodeConfig(**declare(node, with_model_design(node, PARAMETERS)))  # type: ignore[arg-type]


def policy_config(cfg: PlantNodeConfig) -> PolicyConfig:
    """The step policy's settings from the node's: timeouts in steps, the stall bound in ns."""
    return PolicyConfig(int(round(cfg.dt * 1e9)), int(round(cfg.command_timeout / cfg.dt)),
                        int(round(cfg.road_timeout / cfg.dt)), int(cfg.stall_timeout * 1e9), cfg.mode == "lockstep")
