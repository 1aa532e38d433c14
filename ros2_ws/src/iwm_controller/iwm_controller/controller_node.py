"""Controller node: body, stator and axle velocities (and, for the LQR law, the full state)
in; clipped damper coefficients out (hybrid-ideal: the passive dampers' coefficients and the
actuators' forces, for a plant of force actuation), computed by the same law function as
offline runs. A law's actuation is fixed for the node's life: a run-time change to a law of
the other kind is refused (its plant could not apply it; passive runs on either).

Each command carries the stamp of the state it answers and the controller's name. States
and commands travel as pre-serialised JointStates (``iwm_msgs_py.wire``): a state of the
expected layout is read by offsets; one from another sender than the plant named by
``plant_node`` is refused by that name before it is deserialised (a flood of them is
reported by sender); any other layout is deserialised and checked in full. A malformed or
non-finite state is refused with a throttled warning and counted (no command answers it:
the plant holds the last one, then its watchdog goes passive). Counters go to
/diagnostics at 1 Hz and once more when the node stops.

Beyond the paper: the full-state laws (clipped-optimal, preview) also send the next step's
coefficients, at the state they predict (entries ``<damper>@next``), which the plant applies
when the next answer is late; the preview law reads the look-ahead sensor's strips on
``iwm/road_ahead`` (the road node's ``preview_m``) and counts the states it answered with a
window shorter than its horizon (the last sensed height held past what was seen).

Run-time changes of the law and gains are taken together: the parameters of one request
(or of a burst of requests) are applied as one change, before the next state is answered,
and the configuration on ``iwm/config`` is published once it is in force.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from sensor_msgs.msg import JointState

from iwm_core.control.car_modal import CAR_LAWS, MODAL_GAIN_NAMES, modal_gains
from iwm_core.control.gains import GAIN_RANGE, ControllerGains, default_gains_file, load_gains, make_control
from iwm_core.control.law_ids import GAIN_NAMES, LAW_IDS, PREVIEW, SEMI_ACTIVE, SEQUENCE_LAWS, actuation_of
from iwm_core.errors import ConfigError
from iwm_core.lazy import lazy_module
from iwm_core.physics.car import CORNERS
from iwm_core.physics.plant import KernelArrays, PlantConfig
from iwm_core.sim.scenario import FULL_CAR, design_values, node_plant_config
from iwm_msgs_py.graph import (
    CONTROLLER_REPORT,
    FLOOD_PER_S,
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_STATE,
)
from iwm_msgs_py.interfaces import (
    CONTROL_QOS,
    DIAGNOSTICS_QOS,
    STREAM_QOS,
    command_wire,
)
from iwm_msgs_py.wire import encode_diagnostic_array
from iwm_runtime.configuration import ConfigurationPublisher
from iwm_runtime.node_names import qualified_name, unnamed_sender
from iwm_runtime.params import (
    Param,
    ParameterError,
    accept_integers,
    change_checker,
    declare_config,
    declare_one,
    help_text,
    param,
    parameter_types,
    shared,
    table,
)
from iwm_runtime.process import apply_process_settings, collect_young
from iwm_runtime.rclpy_private import InvalidHandle, TakenSubscription
from iwm_runtime.shared_params import (
    CPU,
    DESIGN,
    MODEL,
    PARAMS_FILE,
    RADIAL_FORCE,
    RT_PRIORITY,
    SPEED_KMH,
    with_model_design,
)
from iwm_runtime.spin import StopRequest, run_node, spin_events, spin_taken
from iwm_runtime.throttled import ThrottledWarning

from .road_ahead_input import RoadAheadInput
from .state_reader import StateReader

if TYPE_CHECKING:
    from iwm_core.control import laws
    from iwm_core.sim.car_commander import CarCommander
    from iwm_core.sim.car_simulation import CarConfig
else:  # numba and the compiled laws load when the node is made, not for --help
    laws = lazy_module("iwm_core.control.laws")

__all__ = ["PARAMETERS", "ControllerNode", "ControllerNodeConfig", "main"]

CHANGE_PERIOD = 0.1  # s of wall time: run-time changes at most this often (a burst coalesced, its last values win)


@dataclass(frozen=True)
class ControllerNodeConfig:
    """The controller's parameters (``--help`` lists them in this order; the gains follow, one
    run-time parameter each, from ``gain_parameters``)."""

    controller: str = param("hybrid", "control law (modal-skyhook: the full car's body-modal skyhook; the full car "
                                      f"runs {', '.join(CAR_LAWS)})", choices=(*LAW_IDS, "modal-skyhook"),
                            dynamic=True)
    gains_file: str = param("", "flat YAML of the law's gains (tune writes one; empty: the law's shipped tuned "
                                "gains, config/gains_hybrid_ideal.yaml for hybrid-ideal, config/gains.yaml for the "
                                "others); the c_* parameters start from it")
    # the design model (LQR, clipping): the plant's
    model: str = shared(MODEL)
    design: str = shared(DESIGN)
    params_file: str = shared(PARAMS_FILE)
    speed_kmh: float = shared(SPEED_KMH)
    radial_force: bool = shared(RADIAL_FORCE)
    rt_priority: int = shared(RT_PRIORITY)
    cpu: int = shared(CPU)
    plant_node: str = param("iwm_plant", "the node whose states are answered (its name, resolved in the "
                                         "controller's namespace); states from any other sender are refused and "
                                         "reported")
    road_node: str = param("iwm_road", "the node whose look-ahead sensor (iwm/road_ahead) the preview law reads "
                                       "(resolved in the controller's namespace); strips from any other sender are "
                                       "refused")


PARAMETERS = table(ControllerNodeConfig)


def gain_parameters(gains: ControllerGains) -> tuple[Param, ...]:
    """One run-time parameter per gain, starting from ``gains`` (the gains file's)."""
    return tuple(Param(name, float(getattr(gains, name)), f"gain {name} of the law (N s/m); default: gains_file's",
                       range=GAIN_RANGE, dynamic=True) for name in GAIN_NAMES)
SUMMARY = ("Controller node: body, stator and axle velocities in, clipped damper coefficients out, by the "
           "same law as offline runs; law and gains can be changed while it runs.")


def declare_parameters(node: Node) -> ControllerNodeConfig:
    return declare_config(node, ControllerNodeConfig, with_model_design(node, PARAMETERS), extra=GAIN_NAMES)


class ControllerNode(Node):
    """The controller: each state of the bound plant answered with the law's clipped coefficients,
    stamped with the state's time; law and gains changeable at run time, a request one change."""

    def __init__(self, *, states_taken: bool = False, **kwargs: object) -> None:
        super().__init__("iwm_controller", **kwargs)  # type: ignore[arg-type]
        self.cfg = declare_parameters(self)
        self.actuation = actuation_of(_quarter_law(self.cfg.controller))
        if problem := _law_problem(self.cfg.model, self.cfg.controller):
            raise ParameterError(problem)
        self.config, self.car_config, design = _design(self.cfg, self.actuation)
        self._declare_gains()
        self.car: CarCommander | None = None
        self._set_law(self.cfg.controller, self._gains_from_parameters())
        self._init_state_io()
        self.road_ahead = RoadAheadInput(self, qualified_name(self, self.cfg.road_node), self.dt_ns,
                                         lambda line: self._warn_state(line))
        self._load_law()
        self._init_counts()
        self._init_changes()
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, DIAGNOSTICS_QOS)
        # its own process takes the states itself, before any other event (``spin_taken``); in a
        # process of several nodes (the harness, a test) the executor delivers them
        self.states: TakenSubscription | None = None
        if states_taken:
            self.states = TakenSubscription(self, JointState, TOPIC_STATE, CONTROL_QOS)
        else:
            self.create_subscription(JointState, TOPIC_STATE, self._on_state, CONTROL_QOS, raw=True)
        self.create_timer(1.0, self._report, clock=Clock(clock_type=ClockType.STEADY_TIME))
        model_name = FULL_CAR if self.car is not None else self.config.model.name
        self.configuration = ConfigurationPublisher(self, lambda: {
            "model.name": model_name, "law.in_force": self.cfg.controller, "actuation": self.actuation,
            "gains.file": self.gains_path,
            **{f"gains.{n}": getattr(self.gain_values, n) for n in GAIN_NAMES}, **self._body_gains(),
            **design_values(self.config), **design})
        self.get_logger().info(f"controller {self.cfg.controller} for {model_name}, dampers {self.dampers}; "
                               f"waiting for states on {self.resolve_topic_name(TOPIC_STATE)} from {self.plant_name}")

    def _declare_gains(self) -> None:
        """One run-time parameter per gain, starting from the gains file's values; the file's
        gains (with its LQR and preview settings) are the form the gains are held in."""
        self.gains_path = str(Path(self.cfg.gains_file) if self.cfg.gains_file
                              else default_gains_file(self.cfg.controller))  # the file the gains started from
        self.gain_values = load_gains(Path(self.gains_path))
        self.gain_specs = gain_parameters(self.gain_values)
        for spec in self.gain_specs:
            declare_one(self, spec)
        accept_integers(self, lambda: (*PARAMETERS, *self.gain_specs))

    def _set_law(self, law: str, gains: ControllerGains) -> None:
        """The law in force and its gains: the compiled law's vector (``control``, ``law_gains``),
        or the full car's commander."""
        self.control = make_control(_quarter_law(law), gains, self.config)
        self.gain_values = gains
        self.law_gains = np.array(self.control.gains if self.control.gains else (0.0,), dtype=float)
        if self.car_config is not None:
            from iwm_core.sim.car_commander import CarCommander

            self.car = CarCommander(self.car_config, law, gains.vector() if law != "passive" else ())

    def _init_state_io(self) -> None:
        """The state read and the command written: the model's bodies and dampers, their
        buffers and pre-serialised layouts, the damper ranges."""
        arrays = KernelArrays.from_config(self.config)
        if self.car_config is not None:
            self.bodies, self.dampers = self.car_config.mechanism.coordinates, self.car_config.mechanism.damper_names
        else:
            self.bodies, self.dampers = self.config.model.bodies, self.config.model.damper_names
        self.wheels: tuple[str, ...] = CORNERS if self.car is not None else ()
        self.idx, self.passive = arrays.idx, arrays.passive
        self.c_min, self.c_max = arrays.c_min, arrays.c_max
        m = len(self.dampers)
        self.out, self.push, self.out_next = np.zeros(m), np.zeros(m), np.zeros(m)  # N s/m, N, a full-state law's next
        self.ff, self.ff_next = np.zeros(m), np.zeros(m)  # N, the road-ahead terms
        self.plant_name = qualified_name(self, self.cfg.plant_node)
        self.reader = StateReader(self.bodies, self.wheels, self.plant_name)
        self._x, self._v, self._z = self.reader.x, self.reader.v, self.reader.z  # filled in place by each read
        me = self.get_fully_qualified_name()
        self._command_wire = command_wire(self.dampers, source=me, actuation=self.actuation)
        self._sequence_wire = command_wire(self.dampers, source=me, sequence=True)
        self.dt_ns = int(round(self.config.dt * 1e9))
        self.publisher = self.create_publisher(JointState, TOPIC_COMMAND, STREAM_QOS)

    def _load_law(self) -> None:
        """The compiled law loaded now, not on the first state (hundreds of ms)."""
        if self.car is not None:
            self.car.command(self._x, self._v, self._z)
            return
        laws.command_dampers(self.control.law, self.law_gains, self._x, self._v, 0.0, self.idx, self.passive,
                             self.c_min, self.c_max, self.out, self.push, self.ff)
        if self.control.law in SEQUENCE_LAWS:
            laws.command_next(self.control.law, self.law_gains, self._x, self._v, 0.0, 0.0, self.idx, self.passive,
                              self.c_min, self.c_max, self.out, self.ff_next, self.out_next)

    def _init_counts(self) -> None:
        self.commands = self.refused = self._reports = 0  # answers, refused states, reports made
        self._flood_mark: dict[str, int] = {}
        self.flood, self.unnamed = "", "(unnamed)"  # a sender without a frame id: named by discovery
        self._warn_state = ThrottledWarning(self.get_logger())

    def _init_changes(self) -> None:
        """Run-time changes: checked all together, applied after the request that set them (a
        timer armed by the set-parameters callback runs after the service's callback; the
        EventsExecutor has no guard conditions), so the parameters of one request are one change."""
        self.changes = 0  # run-time parameter changes applied
        self._pending_change: set[str] = set()  # names set since the last change was applied
        self.add_on_set_parameters_callback(change_checker(lambda: (*PARAMETERS, *self.gain_specs)))
        self.add_on_set_parameters_callback(lambda params: _actuation_refusal(params, self.cfg.model, self.actuation))
        self.add_post_set_parameters_callback(self._note_change)
        self._change_timer = self.create_timer(0.001, self._apply_change, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._change_timer.cancel()
        self._change_due = 0.0  # steady clock (s): a burst's changes wait for it, the last values win

    def _body_gains(self) -> dict[str, float]:
        """The modal skyhook's body gains in force (derived from c_sky1 and the geometry)."""
        if self.car_config is None or self.cfg.controller != "modal-skyhook":
            return {}
        return dict(zip((f"gains.{n}" for n in MODAL_GAIN_NAMES),
                        modal_gains(self.gain_values.c_sky1, self.car_config.geometry.corner_positions())))

    def destroy_node(self) -> None:
        if self.states is not None:  # before the node it belongs to
            self.states.destroy()
            self.states = None
        super().destroy_node()

    def _on_state(self, data: bytes) -> None:
        if self._pending_change and time.monotonic() >= self._change_due:
            self._apply_change()  # a change set since the last state is in force from this one
        try:
            stamp_ns, z = self.reader.read(data)
        except ValueError as exc:
            self.refused += 1
            self._warn_state(f"state refused: {exc}")
            return
        z = z if np.isfinite(z) else 0.0  # the plant sends NaN when it has no road sample
        if self.car is not None:
            self._answer_car(stamp_ns)
            return
        law = self.control.law
        if law == PREVIEW and self.road_ahead.awaiting():
            return  # unanswered: the plant offers the state again (and starts its clock on the answer)
        z_next = self._preview_terms(stamp_ns // self.dt_ns, z) if law == PREVIEW else z
        laws.command_dampers(law, self.law_gains, self._x, self._v, z, self.idx, self.passive,
                             self.c_min, self.c_max, self.out, self.push, self.ff)
        try:
            if law in SEQUENCE_LAWS and self.actuation == SEMI_ACTIVE:
                laws.command_next(law, self.law_gains, self._x, self._v, z, z_next, self.idx, self.passive, self.c_min,
                                  self.c_max, self.out, self.ff_next, self.out_next)
                data = self._sequence_wire.encode(stamp_ns, effort=np.concatenate([self.out, self.out_next]))
            elif self.actuation == SEMI_ACTIVE:
                data = self._command_wire.encode(stamp_ns, effort=self.out)
            else:
                data = self._command_wire.encode(stamp_ns, position=self.out, effort=self.push)
            self.publisher.publish(data)
        except InvalidHandle:  # the EventsExecutor may still deliver a state to a node it destroyed
            return
        self.commands += 1

    def _answer_car(self, stamp_ns: int) -> None:
        """The full car's eight dampers, by its law, for the state just read."""
        assert self.car is not None
        np.nan_to_num(self._z, copy=False, nan=0.0)  # the plant sends NaN where it has no road sample
        out = self.car.command(self._x, self._v, self._z)
        try:
            if self.actuation == SEMI_ACTIVE:
                data = self._command_wire.encode(stamp_ns, effort=out)
            else:
                data = self._command_wire.encode(stamp_ns, position=out, effort=self.car.forces)
            self.publisher.publish(data)
        except InvalidHandle:
            return
        self.commands += 1

    def _preview_terms(self, step: int, z: float) -> float:
        """The preview law's road-ahead terms for this step and the next (``ff``, ``ff_next``)."""
        weights = self.control.heights
        assert weights is not None
        return self.road_ahead.terms(step, z, weights, self.ff, self.ff_next)

    # -- run-time parameters: checked all together, applied between two states ------------
    def _gains_from_parameters(self) -> ControllerGains:  # the file's LQR and preview settings kept
        values: dict[str, Any] = {n: float(self.get_parameter(n).value) for n in GAIN_NAMES}
        return replace(self.gain_values, **values)

    def _note_change(self, params: list[RosParameter]) -> None:
        names = {p.name for p in params} & {"controller", *GAIN_NAMES}
        if names:
            self._pending_change |= names
            self._change_timer.reset()

    def _apply_change(self) -> None:
        # Runs between two state callbacks: the next state is answered with the new law and
        # gains (a step boundary). /parameter_events records each parameter set.
        self._change_timer.cancel()
        names, wait = self._pending_change, self._change_due - time.monotonic()
        if names and wait > 0:  # a burst: its changes one, CHANGE_PERIOD after the last applied
            self._change_timer.timer_period_ns = int(wait * 1e9)
            self._change_timer.reset()
            return
        if not names:
            return  # taken with the state before
        self._change_timer.timer_period_ns, self._change_due = 1_000_000, time.monotonic() + CHANGE_PERIOD
        self._pending_change = set()
        law = self.get_parameter("controller").value
        gains = self._gains_from_parameters()
        old = (self.cfg.controller, self.gain_values.vector())
        if law == old[0] and gains == self.gain_values:
            return  # the values in force set again: no change (a burst of them costs its requests only)
        self._set_law(law, gains)
        self.cfg = replace(self.cfg, controller=law)
        self.push[:] = 0.0  # passive on force slots commands no force; hybrid-ideal sets its own
        self.changes += 1
        self.get_logger().info(f"from the next state: law {old[0]} -> {law}, gains {old[1]} -> {gains.vector()} "
                               f"({', '.join(sorted(names))} changed)")
        self.configuration.publish()

    def _report(self) -> None:
        self._reports, topic = self._reports + 1, self.resolve_topic_name(TOPIC_STATE)
        if self.commands == 0 and self._reports % 3 == 0:
            self.get_logger().info(f"waiting for states on {topic} from {self.plant_name}")
        if "" in self.reader.refused_by_source:
            self.unnamed = unnamed_sender(self, topic, self.plant_name)
        floods = _floods(self.reader.refused_by_source, self._flood_mark, self.unnamed)
        self._flood_mark = dict(self.reader.refused_by_source)
        if floods and not self.flood:
            self.get_logger().warning(f"flood on {topic}: " + ", ".join(floods))
        self.flood = ("flood: " + ", ".join(floods)) if floods else ""
        self.publish_report()
        collect_young()

    def publish_report(self) -> None:
        """The controller's counters on /diagnostics (each second, and when it stops)."""
        if not self.context.ok():
            return
        name = self.get_fully_qualified_name()
        message = "; ".join(m for m in (f"{self.refused} states refused" if self.refused else "", self.flood) if m)
        values = [("parameter changes", self.changes), ("bound plant", self.plant_name),
                  ("road ahead strips", self.road_ahead.strips),
                  ("states with a short preview", self.road_ahead.short_preview),
                  (f"published {self.publisher.topic_name}", self.commands), ("states refused", self.refused)]
        entry = (1 if self.refused else 0, f"{name}{CONTROLLER_REPORT}", message or "ok", name,
                 _report_values(self.cfg.controller, self.gain_values, values, self.reader.refused_by_source,
                                self.unnamed))
        self.diagnostics_pub.publish(encode_diagnostic_array(self.get_clock().now().nanoseconds, [entry]))


def _floods(refused_by_source: dict[str, int], mark: dict[str, int], unnamed: str) -> list[str]:
    """The senders refused more than FLOOD_PER_S times since ``mark`` (a report a second)."""
    return [f"{n - mark.get(s, 0)} refused states/s from {s or unnamed}"
            for s, n in refused_by_source.items() if n - mark.get(s, 0) > FLOOD_PER_S]


def _report_values(law: str, gains: ControllerGains, values: list[tuple[str, object]],
                   refused_by_source: dict[str, int], unnamed: str) -> list[tuple[str, str]]:
    """The controller report's entries: the law and its gains, ``values``, the refused senders."""
    by_sender = ", ".join(f"{s or unnamed} {n}" for s, n in sorted(refused_by_source.items()))
    return [("law", law), *((f"{n} (N s/m)", f"{getattr(gains, n):g}") for n in GAIN_NAMES),
            *((k, str(v)) for k, v in values), ("refused states by sender", by_sender)]


def _actuation_refusal(params: list[RosParameter], model: str, actuation: str) -> SetParametersResult:
    """A law the model cannot run, or of the other actuation than the plant's slots, refused."""
    for p in params:
        if p.name == "controller" and (problem := _law_problem(model, str(p.value))):
            return SetParametersResult(successful=False, reason=problem)
        if p.name == "controller" and p.value in LAW_IDS and p.value != "passive" \
                and actuation_of(p.value) != actuation:
            return SetParametersResult(successful=False, reason=(
                f"controller {p.value} commands {actuation_of(p.value)} slots, this controller's plant has "
                f"{actuation} ones: start a controller (and plant) of that actuation instead"))
    return SetParametersResult(successful=True)


def _design(c: ControllerNodeConfig, actuation: str) -> tuple[PlantConfig, CarConfig | None, dict[str, float]]:
    """The plant the law is designed on (a full car's corner), the full car's own config,
    and its geometry by name (what iwm/config says of it)."""
    if c.model != FULL_CAR:
        return node_plant_config(c.model, c.params_file, c.speed_kmh, c.radial_force, actuation=actuation,
                                 design=c.design), None, {}
    from iwm_core.sim.car_scenario import node_car_config  # the whole car: its eight dampers by its own laws

    car = node_car_config(c.params_file, c.speed_kmh, c.radial_force, actuation=actuation, design=c.design)
    return car.corners[0], car, {f"car.{k}": v for k, v in asdict(car.geometry).items()}


def _law_problem(model: str, law: str) -> str | None:
    """Why ``model`` cannot run ``law``: the full car runs its own (``CAR_LAWS``), the quarter car all but
    the modal skyhook."""
    if model == FULL_CAR and law not in CAR_LAWS:
        return f"controller = {law!r}: the full car runs {', '.join(CAR_LAWS)}"
    if model != FULL_CAR and law == "modal-skyhook":
        return "controller = 'modal-skyhook': a law of the full car (model full_car)"
    return None


def _quarter_law(law: str) -> str:
    """The quarter-car law whose gains a law takes: the modal skyhook the hybrid's (and its own from c_sky1)."""
    return "hybrid" if law == "modal-skyhook" else law


def _run(executor: Executor, node: Node, stop: StopRequest) -> None:
    assert isinstance(node, ControllerNode)
    for note in apply_process_settings(node.cfg.rt_priority, node.cfg.cpu):
        node.get_logger().info(f"process: {note}")
    if node.states is not None:
        spin_taken(executor, node, stop, node.states, node._on_state)
    else:
        spin_events(executor, node, stop)


def _exit(node: Node, _stop: StopRequest) -> int:
    assert isinstance(node, ControllerNode)
    node.publish_report()  # the final count, for the recorder's check
    return 0


def parameter_types_of_node() -> dict[str, type]:
    """The controller node's parameters (its gains included), by name: their types."""
    return parameter_types(PARAMETERS, gain_parameters(load_gains()))


def main(args: list[str] | None = None) -> None:
    """The controller node's process: ``ros2 run iwm_controller controller_node``.

    Parameters
    ----------
    args : list of str, optional
        The arguments (default: ``sys.argv``), ``--ros-args`` and what follows included.
    """
    run_node(lambda: ControllerNode(states_taken=True), "controller_node", args, loop=_run, on_exit=_exit,
             config_errors=(ConfigError,),
             help_text=lambda: help_text("controller_node", SUMMARY, (*PARAMETERS, *gain_parameters(load_gains()))),
             parameter_types=parameter_types_of_node, node_name="iwm_controller")
