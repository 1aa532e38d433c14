"""Controller node: body, stator and axle velocities (and, for the LQR law, the full state)
in; clipped damper coefficients out, computed by the same law function as offline runs.

Each command carries the stamp of the state it answers. A malformed state is dropped with
a throttled warning (the plant's command watchdog then falls back to passive damping).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from iwm_core.control import DEFAULT_GAINS_FILE, load_gains, make_control
from iwm_core.errors import ConfigError
from iwm_core.laws import command_coefficients
from iwm_core.plant import KernelArrays
from iwm_core.scenario import node_plant_config
from iwm_msgs_py.interfaces import (
    CONTROL_QOS,
    TOPIC_COMMAND,
    TOPIC_STATE,
    DamperCommand,
    command_to_msg,
    state_from_msg,
)
from iwm_msgs_py.params import ranged
from iwm_msgs_py.spin import run_node

__all__ = ["ControllerNode", "ControllerNodeConfig", "main"]


@dataclass(frozen=True)
class ControllerNodeConfig:
    controller: str
    gains_file: str
    model: str
    params_file: str
    speed_kmh: float
    radial_force: bool


def declare_parameters(node: Node) -> ControllerNodeConfig:
    ro = ParameterDescriptor(read_only=True)
    node.declare_parameter("controller", "hybrid", ParameterDescriptor(
        description="passive, skyhook, groundhook, hybrid or clipped-optimal", read_only=True))
    node.declare_parameter("gains_file", str(DEFAULT_GAINS_FILE), ro)  # the tuned, shipped gains
    node.declare_parameter("model", "dva", ro)
    node.declare_parameter("params_file", "", ro)
    node.declare_parameter("speed_kmh", 60.0, ranged(1.0, 250.0, "vehicle speed (km/h), for the LQR design"))
    node.declare_parameter("radial_force", True, ro)
    p = node.get_parameter
    return ControllerNodeConfig(p("controller").value, p("gains_file").value, p("model").value,
                                p("params_file").value, p("speed_kmh").value, p("radial_force").value)


class ControllerNode(Node):
    def __init__(self, **kwargs: object) -> None:
        super().__init__("iwm_controller", **kwargs)  # type: ignore[arg-type]
        self.cfg = declare_parameters(self)
        config = node_plant_config(self.cfg.model, self.cfg.params_file, self.cfg.speed_kmh,
                                   self.cfg.radial_force)
        model = config.model
        self.control = make_control(self.cfg.controller, load_gains(Path(self.cfg.gains_file)), config)
        arrays = KernelArrays.from_config(config)
        self.bodies = model.bodies
        self.dampers = model.damper_names
        self.idx, self.passive = arrays.idx, arrays.passive
        self.c_min, self.c_max = arrays.c_min, arrays.c_max
        self.gains = np.array(self.control.gains if self.control.gains else (0.0,), dtype=float)
        self.out = np.zeros(len(self.dampers))
        self.commands = 0
        self.publisher = self.create_publisher(JointState, TOPIC_COMMAND, CONTROL_QOS)
        self.create_subscription(JointState, TOPIC_STATE, self._on_state, CONTROL_QOS)
        self.get_logger().info(f"controller {self.cfg.controller} for {model.name}, dampers {self.dampers}")

    def _on_state(self, msg: JointState) -> None:
        try:
            state = state_from_msg(msg)
            if state.bodies != self.bodies:
                raise ValueError(f"bodies {state.bodies}, expected {self.bodies}")
        except ValueError as exc:
            self.get_logger().warning(f"state dropped: {exc}", throttle_duration_sec=1.0)
            return
        z = state.road_height if np.isfinite(state.road_height) else 0.0
        command_coefficients(self.control.law, self.gains, np.asarray(state.positions),
                             np.asarray(state.velocities), z, self.idx, self.passive, self.c_min,
                             self.c_max, self.out)
        self.publisher.publish(command_to_msg(DamperCommand(state.stamp_ns, self.dampers, tuple(self.out))))
        self.commands += 1


def main(args: list[str] | None = None) -> None:
    run_node(ControllerNode, "controller_node", args, config_errors=(ConfigError,))
