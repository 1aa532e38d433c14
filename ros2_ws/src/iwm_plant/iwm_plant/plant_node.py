"""Plant node: integrates the IWM-suspension and SRM air-gap dynamics at a fixed 1 ms step.

Owns sim time (/clock). Each step uses the road preview for t_k and t_k+1 and the latest
damper command, then publishes the state (for the controller) and the outputs.

Modes (parameter ``mode``):
- ``realtime``: a 1 kHz wall timer; the command in force is the latest received (normally
  the answer to the previous state: one step of delay); late ticks are counted, never
  integrated as wall-clock jitter.
- ``lockstep``: the next step is taken as soon as the command answering the current state
  arrives: deterministic, as fast as the graph allows, equal to the offline run.

Fail-safes: no command for ``command_timeout`` s of sim time, or a malformed one, gives the
dampers their passive coefficients; a missing road sample holds the step (lockstep) or the
last height (realtime, counted); a closed air gap stops the plant with an error, keeping
what was published.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from nav_msgs.msg import Path as PathMsg
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from iwm_core.errors import ConfigError, SimulationError
from iwm_core.metrics import RunningRms
from iwm_core.plant import Plant
from iwm_core.scenario import node_plant_config
from iwm_msgs_py.interfaces import (
    CONTROL_QOS,
    OUTPUTS_QOS,
    ROAD_QOS,
    TOPIC_CLOCK,
    TOPIC_COMMAND,
    TOPIC_OUTPUTS,
    TOPIC_ROAD,
    TOPIC_STATE,
    PlantState,
    command_from_msg,
    outputs_to_msg,
    road_from_msg,
    state_to_msg,
    to_time,
)
from iwm_msgs_py.params import ranged
from iwm_msgs_py.spin import run_node

__all__ = ["PlantNode", "PlantNodeConfig", "main"]


@dataclass(frozen=True)
class PlantNodeConfig:
    model: str
    params_file: str
    radial_force: bool
    speed_kmh: float
    dt: float
    mode: str
    duration: float  # s of sim time, 0 = run until stopped
    command_timeout: float  # s of sim time
    semi_active: bool  # damper ranges of dampers.yaml (else the passive model only)
    clock_every: int  # steps between /clock messages
    wait_subscribers: int  # outputs subscribers needed before the first step


def declare_parameters(node: Node) -> PlantNodeConfig:
    node.declare_parameter("model", "dva", ParameterDescriptor(description="traditional or dva", read_only=True))
    node.declare_parameter("params_file", "", ParameterDescriptor(description="flat YAML of overrides",
                                                                  read_only=True))
    node.declare_parameter("radial_force", True, ParameterDescriptor(read_only=True))
    node.declare_parameter("speed_kmh", 60.0, ranged(1.0, 250.0, "vehicle speed (km/h)"))
    node.declare_parameter("dt", 0.001, ranged(1e-4, 0.01, "integrator step (s)"))
    node.declare_parameter("mode", "realtime", ParameterDescriptor(description="realtime or lockstep",
                                                                  read_only=True))
    node.declare_parameter("duration", 0.0, ranged(0.0, 1e6, "sim seconds to run, 0 = until stopped"))
    node.declare_parameter("command_timeout", 0.02, ranged(0.001, 10.0, "fail-safe after this silence (s)"))
    node.declare_parameter("semi_active", True, ParameterDescriptor(read_only=True))
    node.declare_parameter("wait_subscribers", 0, ParameterDescriptor(
        description="start stepping only once /iwm/outputs has this many subscribers (a recorder)",
        read_only=True))
    node.declare_parameter("clock_every", 10, ParameterDescriptor(
        description="publish /clock every N steps (10: 100 Hz); the state carries every step's stamp",
        read_only=True))
    p = node.get_parameter
    cfg = PlantNodeConfig(p("model").value, p("params_file").value, p("radial_force").value,
                          p("speed_kmh").value, p("dt").value, p("mode").value, p("duration").value,
                          p("command_timeout").value, p("semi_active").value, p("clock_every").value,
                          p("wait_subscribers").value)
    if cfg.clock_every < 1:
        raise ConfigError(f"clock_every = {cfg.clock_every}: must be an integer >= 1")
    if cfg.mode not in ("realtime", "lockstep"):
        raise ConfigError(f"mode = {cfg.mode!r}: must be realtime or lockstep")
    return cfg


class PlantNode(Node):
    def __init__(self, **kwargs: object) -> None:
        super().__init__("iwm_plant", **kwargs)  # type: ignore[arg-type]
        self.cfg = declare_parameters(self)
        config = node_plant_config(self.cfg.model, self.cfg.params_file, self.cfg.speed_kmh,
                                   self.cfg.radial_force, self.cfg.dt, self.cfg.semi_active)
        self.plant = Plant(config)
        self.model = config.model
        self.passive = self.model.damper_coefficients
        self.dt_ns = int(round(self.cfg.dt * 1e9))
        self.road: dict[int, float] = {}
        self.command = self.passive.copy()
        self.command_stamp = -1
        self.last_command_step = 0
        self.rms = RunningRms()
        self.overruns = 0
        self.road_holds = 0
        self.last_road_height = 0.0  # m, the height the last step ended on
        self.failsafe_steps = 0
        self.finished = False
        self.failed: str | None = None
        self._initialised = False
        self.clock_pub = self.create_publisher(Clock, TOPIC_CLOCK, CONTROL_QOS)
        self.state_pub = self.create_publisher(JointState, TOPIC_STATE, CONTROL_QOS)
        self.outputs_pub = self.create_publisher(JointState, TOPIC_OUTPUTS, OUTPUTS_QOS)
        self.create_subscription(JointState, TOPIC_COMMAND, self._on_command, CONTROL_QOS)
        self.create_subscription(PathMsg, TOPIC_ROAD, self._on_road, ROAD_QOS)
        if self.cfg.mode == "realtime":
            self.timer = self.create_timer(self.cfg.dt, self._on_tick)
            self._last_tick_ns = 0
        self.get_logger().info(f"plant {self.model.name}, {self.cfg.speed_kmh:g} km/h, dt {self.cfg.dt:g} s, "
                               f"mode {self.cfg.mode}")

    # -- inputs -------------------------------------------------------------------------
    def _on_road(self, msg: PathMsg) -> None:
        chunk = road_from_msg(msg, self.dt_ns)
        for i, z in enumerate(chunk.heights):
            self.road[chunk.first_step + i] = z
        if not self._initialised and 0 in self.road:
            self.plant.reset(self.road[0])
            self.last_road_height = self.road[0]
            self._initialised = True
            self._publish_state()

    def _on_command(self, msg: JointState) -> None:
        try:
            command = command_from_msg(msg)
            if command.dampers != self.model.damper_names:
                raise ValueError(f"dampers {command.dampers}, expected {self.model.damper_names}")
            values = np.array(command.coefficients)
            if not np.all(np.isfinite(values)):
                raise ValueError("non-finite coefficient")
        except ValueError as exc:
            self.get_logger().warning(f"damper command refused, passive fail-safe: {exc}",
                                      throttle_duration_sec=1.0)
            self.command = self.passive.copy()
            return
        self.command = values  # the plant clips to [c_min, c_max]
        self.command_stamp = command.stamp_ns
        self.last_command_step = self.plant.steps
        if self.cfg.mode == "lockstep" and command.stamp_ns == self.plant.steps * self.dt_ns:
            self._advance()

    # -- stepping -----------------------------------------------------------------------
    def _on_tick(self) -> None:
        now = self.get_clock().now().nanoseconds
        if self._last_tick_ns and now - self._last_tick_ns > 1.5 * self.dt_ns:
            self.overruns += 1
        self._last_tick_ns = now
        if self._initialised and self._subscribers_ready():
            self._advance()

    def _subscribers_ready(self) -> bool:
        if self.plant.steps > 0 or self.cfg.wait_subscribers <= 0:
            return True
        return self.outputs_pub.get_subscription_count() >= self.cfg.wait_subscribers

    def _advance(self) -> None:
        if self.finished:
            return
        k = self.plant.steps
        if k not in self.road or k + 1 not in self.road:
            if self.cfg.mode == "lockstep":
                return  # wait for the road; the next chunk resumes the step
            self.road_holds += 1
            z0 = z1 = self.road.get(k, self.last_road_height)
        else:
            z0, z1 = self.road[k], self.road[k + 1]
        silent = (k - self.last_command_step) * self.cfg.dt > self.cfg.command_timeout
        coefficients = self.passive if silent else self.command
        if silent:
            self.failsafe_steps += 1
        try:
            out = self.plant.step(z0, z1, coefficients)
        except SimulationError as exc:
            self.failed = str(exc)
            self.finished = True
            self.get_logger().error(f"{exc}; plant stopped")
            return
        self.road.pop(k, None)
        self.last_road_height = z1
        stamp = k * self.dt_ns
        values = (out.sprung_mass_acceleration, out.tyre_deflection, out.suspension_deflection,
                  out.magnetic_gap_deformation)
        self.rms.add(*values)
        self.outputs_pub.publish(outputs_to_msg(stamp, values))
        if self.cfg.duration and self.plant.time >= self.cfg.duration - 1e-12:
            self.finished = True
            self.get_logger().info(f"done: {self.plant.steps} steps, RMS {self.rms.value()}, overruns "
                                   f"{self.overruns}, road holds {self.road_holds}, fail-safe steps "
                                   f"{self.failsafe_steps}")
            return
        self._publish_state()

    def _publish_state(self) -> None:
        stamp = self.plant.steps * self.dt_ns
        if self.plant.steps % self.cfg.clock_every == 0:
            clock = Clock()
            clock.clock = to_time(stamp)
            self.clock_pub.publish(clock)
        n = self.model.n_dof
        state = PlantState(stamp, self.model.bodies, tuple(self.plant.state[:n]), tuple(self.plant.state[n:]),
                           self.road.get(self.plant.steps, math.nan))
        self.state_pub.publish(state_to_msg(state))


def _exit_status(node: Node) -> int:
    assert isinstance(node, PlantNode)
    return 1 if node.failed else 0


def main(args: list[str] | None = None) -> None:
    run_node(PlantNode, "plant_node", args, done=lambda n: bool(n.finished),  # type: ignore[attr-defined]
             on_exit=_exit_status, config_errors=(ConfigError,))
