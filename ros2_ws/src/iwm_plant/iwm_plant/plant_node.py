"""Plant node: integrates the IWM-suspension and SRM air-gap dynamics at a fixed 1 ms step.

Owns sim time (/clock). Each step uses the road preview for t_k and t_k+1 and the damper
command in force, then publishes the state (for the controller) and the outputs.

Modes (parameter ``mode``), both driven by ``iwm_plant.loop``:
- ``realtime``: step k is due at t0 + k dt on the steady clock (never the ROS clock, so
  ``use_sim_time`` cannot stall it). A late step is still taken and counted. The command
  applied is the newest accepted one: normally the answer to the state published one step
  before (age 1, "fresh"); when that answer has not arrived the last command is held, up
  to ``command_timeout`` of sim time, then the dampers go passive (the fail-safe, counted).
- ``lockstep``: a step is taken as soon as the command answering the current state
  arrives: deterministic, as fast as the graph allows, equal to the offline run.

Commands are accepted only when they answer a recent state: a stamp from the future, one
older than the watchdog allows, one not on the step grid, a non-finite coefficient or the
wrong damper names are refused, counted and never override the stream in force.

A missing road sample holds the step (lockstep) or the last height (realtime, counted); a
closed air gap stops the plant with an error, keeping what was published.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from rclpy.serialization import deserialize_message
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from iwm_core.errors import SimulationError
from iwm_core.metrics import RunningRms
from iwm_core.plant import Plant
from iwm_core.scenario import design_values, node_plant_config
from iwm_msgs_py.configuration import ConfigurationPublisher
from iwm_msgs_py.interfaces import (
    CONTROL_QOS,
    DIAGNOSTICS_QOS,
    ROAD_QOS,
    STREAM_QOS,
    TOPIC_APPLIED,
    TOPIC_CLOCK,
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_OUTPUTS,
    TOPIC_ROAD,
    TOPIC_STATE,
    applied_wire,
    command_from_msg,
    command_wire,
    outputs_wire,
    road_from_msg,
    road_wire,
    state_wire,
)
from iwm_msgs_py.params import change_checker
from iwm_msgs_py.throttled import ThrottledWarning
from iwm_msgs_py.wire import DecodedPath, JointStateWire, encode_diagnostic_array

from .plant_params import PARAMETERS, declare_parameters
from .road_buffer import RoadBuffer, RoadChunkError
from .timing import StepTiming, TimingReport, summary_text

__all__ = ["PlantNode"]

_SENT_RING = 1024  # states whose publish time is kept, for the latency of their answers
NO_COMMAND_AGE = 99  # steps: the age recorded before any command arrived
DiagnosticEntry = tuple[int, str, str, str, list[tuple[str, str]]]  # level, name, message, hardware id, values


def _named(endpoints: list[TopicEndpointInfo]) -> set[str]:
    """Fully qualified node names of ``endpoints``; an endpoint discovered before its node's
    name ("_NODE_NAME_UNKNOWN_") is left out until the name is known."""
    return {f"{e.node_namespace.rstrip('/')}/{e.node_name}" for e in endpoints
            if "_UNKNOWN_" not in e.node_name and "_UNKNOWN_" not in e.node_namespace}


class PlantNode(Node):
    def __init__(self, **kwargs: object) -> None:
        super().__init__("iwm_plant", **kwargs)  # type: ignore[arg-type]
        self.cfg = declare_parameters(self)
        config = node_plant_config(self.cfg.model, self.cfg.params_file, self.cfg.speed_kmh,
                                   self.cfg.radial_force, self.cfg.dt, self.cfg.semi_active)
        self.plant = Plant(config)
        self.plant.warm_up()
        self.model = config.model
        self.passive = self.model.damper_coefficients
        self.dt_ns = int(round(self.cfg.dt * 1e9))
        self.timeout_steps = int(round(self.cfg.command_timeout / self.cfg.dt))
        self.add_on_set_parameters_callback(change_checker(lambda: PARAMETERS))
        self.add_post_set_parameters_callback(self._apply_change)
        self.road = RoadBuffer(self.dt_ns)
        self.road_refused = 0
        self.states_published = self.outputs_published = self.clocks_published = self.applied_published = 0
        self.command = self.passive.copy()
        self.command_step: int | None = None  # the state the command in force answers
        self.command_latency_ns: int | None = None
        self._sent_ns = [0] * _SENT_RING
        self.rms = RunningRms()
        self.timing = StepTiming(self.cfg.dt)
        self.last_road_height = 0.0  # m, the height the last step ended on
        self.finished = False
        self.started = False
        self.failed: str | None = None
        self._road_ready = False
        self.bound_controller: str | None = None  # the controller commands are accepted from
        self.foreign_publishers: set[str] = set()  # other nodes seen publishing commands
        self.lost: str | None = None  # an input (road, controller, recording) lost: exit status 4
        self.reoffers = 0  # lockstep: states published again because no answer came
        self.reoffers_this_step = 0
        self._progress_ns = 0  # steady-clock time of the last step taken
        self._road_hold_steps = 0  # consecutive road holds
        self._failsafe_since_ns = 0  # steady-clock time the current fail-safe stretch began
        self._last_state = b""
        self._warn_command = ThrottledWarning(self.get_logger())
        self._warn_road = ThrottledWarning(self.get_logger())
        self._next_report_ns = 0
        self._cpu_start = (0.0, 0)
        self._pending_window: TimingReport | None = None
        self._pending_report: list[DiagnosticEntry] | None = None
        n = self.model.n_dof
        self._state_wire = state_wire(self.model.bodies)
        self._outputs_wire = outputs_wire()
        self._command_wire = command_wire(self.model.damper_names)
        self._road_wire = road_wire()
        self._applied_wire = applied_wire(self.model.damper_names)
        n_applied = len(self._applied_wire.names)
        self._applied = {f: np.zeros(n_applied) for f in ("position", "velocity", "effort")}
        self._position = np.zeros(n + 1)
        self._velocity = np.zeros(n + 1)
        self._clock_msg = Clock()
        self.clock_pub = self.create_publisher(Clock, TOPIC_CLOCK, STREAM_QOS)
        self.state_pub = self.create_publisher(JointState, TOPIC_STATE, STREAM_QOS)
        self.outputs_pub = self.create_publisher(JointState, TOPIC_OUTPUTS, STREAM_QOS)
        self.applied_pub = self.create_publisher(JointState, TOPIC_APPLIED, STREAM_QOS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, DIAGNOSTICS_QOS)
        self.command_sub = self.create_subscription(JointState, TOPIC_COMMAND, self._on_command, CONTROL_QOS,
                                                    raw=True)
        self.create_subscription(PathMsg, TOPIC_ROAD, self._on_road, ROAD_QOS, raw=True)
        self.configuration = ConfigurationPublisher(self, lambda: {"model.name": self.model.name,
                                                                   **design_values(config)})
        self.get_logger().info(f"plant {self.model.name}, {self.cfg.speed_kmh:g} km/h, dt {self.cfg.dt:g} s, "
                               f"mode {self.cfg.mode}")

    # -- run-time parameters -------------------------------------------------------------
    def _apply_change(self, params: list[RosParameter]) -> None:
        # callbacks run between steps on the executor's thread: the change takes effect at
        # the next step boundary
        for param in params:
            if param.name in ("stall_timeout", "road_timeout"):
                self.cfg = replace(self.cfg, **{param.name: param.value})
                self.get_logger().info(f"{param.name} now {param.value:g} s")
            if param.name == "command_timeout":
                old = self.timeout_steps
                self.timeout_steps = int(round(param.value / self.cfg.dt))
                self.cfg = replace(self.cfg, command_timeout=param.value)
                self.get_logger().info(f"command_timeout {old * self.cfg.dt:g} s -> {param.value:g} s "
                                       f"from step {self.plant.steps}")

    # -- start-up -----------------------------------------------------------------------
    def waiting_for(self) -> list[str]:
        """What the plant still waits for before its first step (empty: ready)."""
        missing = []
        if not self._road_ready:
            missing.append(f"the road's first chunk on {self.resolve_topic_name(TOPIC_ROAD)}")
        if self.cfg.wait_controller and not self._controller_matched():
            missing.append(f"a controller (publishing {self.command_sub.topic_name}, subscribed to "
                           f"{self.state_pub.topic_name})")
        have = self.outputs_pub.get_subscription_count()
        if have < self.cfg.wait_subscribers:
            missing.append(f"{self.cfg.wait_subscribers} subscriber(s) of {self.outputs_pub.topic_name} "
                           f"(a recorder; {have} so far)")
        return missing

    def _command_publishers(self) -> set[str]:
        """Fully qualified names of the nodes publishing on the command topic."""
        return _named(self.get_publishers_info_by_topic(self.command_sub.topic_name))

    def _controller_matched(self) -> bool:
        """A controller is a node that publishes commands and subscribes to states; the
        plant binds to it (the first by name if several) and accepts commands from it only."""
        if self.command_sub.get_publisher_count() < 1 or self.state_pub.get_subscription_count() < 1:
            return False
        listeners = _named(self.get_subscriptions_info_by_topic(self.state_pub.topic_name))
        controllers = sorted(self._command_publishers() & listeners)
        if not controllers:
            return False
        if self.bound_controller != controllers[0]:
            self.bound_controller = controllers[0]
            self._command_wire = command_wire(self.model.damper_names, source=self.bound_controller)
            if len(controllers) > 1:
                self.get_logger().warning(f"several controllers {controllers}: bound to {controllers[0]}")
        return True

    def begin(self, now_ns: int) -> None:
        """Time origin of the run (steady clock, ns): state 0 goes out; step k is due at
        now + k dt."""
        self.started = True
        self._progress_ns = now_ns
        self._cpu_start = (time.process_time(), now_ns)
        self.timing.start(now_ns)
        self._next_report_ns = now_ns + int(self.cfg.diagnostics_period * 1e9)
        self._publish_state()

    def resume(self, now_ns: int) -> int:
        """After the loop was left: the time origin that makes the next step due one period
        from ``now_ns``."""
        self.timing.resume(now_ns)
        return now_ns - self.plant.steps * self.dt_ns

    # -- inputs -------------------------------------------------------------------------
    def _on_road(self, data: bytes) -> None:
        try:
            decoded = self._road_wire.decode(data)
            if decoded is None:  # another layout: the full message
                try:
                    chunk = road_from_msg(deserialize_message(data, PathMsg), self.dt_ns)
                except (ValueError, RuntimeError) as exc:
                    raise RoadChunkError(str(exc)) from None
                decoded = DecodedPath(np.array(chunk.times_ns, np.int64), np.array(chunk.distances, float),
                                      np.array(chunk.heights, float))
            self.road.add(decoded.times_ns, decoded.distances, decoded.heights)
        except RoadChunkError as exc:
            self.road_refused += 1
            self._warn_road(f"road chunk refused: {exc}")
            return
        if not self._road_ready and 0 in self.road:
            self.plant.reset(self.road[0])
            self.last_road_height = self.road[0]
            self._road_ready = True

    def _decode_command(self, data: bytes) -> tuple[int, np.ndarray]:
        decoded = self._command_wire.decode(data)
        if decoded is not None:
            return decoded.stamp_ns, decoded.arrays["effort"]
        try:  # another layout: the full message, checked field by field
            command = command_from_msg(JointStateWire.to_message(data))
        except (ValueError, RuntimeError) as exc:
            raise ValueError(str(exc)) from None
        if command.dampers != self.model.damper_names:
            raise ValueError(f"dampers {command.dampers}, expected {self.model.damper_names}")
        if self.bound_controller is not None and command.source != self.bound_controller:
            raise ValueError(f"from {command.source or 'an unnamed source'!r}, not the bound controller "
                             f"{self.bound_controller}")
        return command.stamp_ns, np.array(command.coefficients)

    def _on_command(self, data: bytes) -> None:
        received_ns = time.monotonic_ns()
        try:
            stamp_ns, values = self._decode_command(data)
            step, off_grid = divmod(stamp_ns, self.dt_ns)
            latest = self.plant.steps  # the newest state published
            if off_grid:
                raise ValueError(f"stamp {stamp_ns} ns is not on the {self.dt_ns} ns step grid")
            if step > latest or not self.started:
                raise ValueError(f"stamp of step {step} answers no state published yet (newest {latest})")
            if step < latest - self.timeout_steps:
                raise ValueError(f"stale: answers step {step}, newest state {latest}")
            if not np.all(np.isfinite(values)):
                raise ValueError("non-finite coefficient")
        except ValueError as exc:
            self.timing.record_refused()
            self._warn_command(f"damper command refused: {exc}")
            return
        if self.command_step is not None and step <= self.command_step:
            return  # a repeat or an older answer than the one in force
        self.command[:] = values  # the plant clips to [c_min, c_max]
        self.command_step = step
        # an answer older than the ring (a long command_timeout) has no publish time left
        self.command_latency_ns = received_ns - self._sent_ns[step % _SENT_RING] if latest - step < _SENT_RING \
            else None
        if self.cfg.mode == "lockstep" and step == latest:
            self.take_step(received_ns, received_ns)

    # -- stepping -----------------------------------------------------------------------
    def step_if_answered(self, now_ns: int) -> None:
        """Lockstep: take the step whose answer is in but which waited (for the road)."""
        if self.started and self.answered():
            self.take_step(now_ns, now_ns)

    def answered(self) -> bool:
        """The newest state's answer is in."""
        return self.command_step == self.plant.steps

    def take_step(self, start_ns: int, deadline_ns: int) -> None:
        """Step k -> k+1 (``deadline_ns``: when it was due; lockstep: now)."""
        if self.finished:
            return
        k = self.plant.steps
        road_hold = False
        if k not in self.road or k + 1 not in self.road:
            if self.cfg.mode == "lockstep":
                return  # wait for the road; the next chunk resumes the step
            road_hold = True
            z0 = z1 = self.road.get(k, self.last_road_height)
            self._road_hold_steps += 1
            if self._road_hold_steps * self.cfg.dt > self.cfg.road_timeout:
                self._lose(f"road lost: no road sample for {self._road_hold_steps * self.cfg.dt:.3f} s of sim time "
                           f"up to t = {k * self.cfg.dt:.3f} s")
                return
        else:
            z0, z1 = self.road[k], self.road[k + 1]
            self._road_hold_steps = 0
        age = k + 1 - self.command_step if self.command_step is not None else NO_COMMAND_AGE
        failsafe = age - 1 > self.timeout_steps
        if not failsafe:
            self._failsafe_since_ns = 0
        elif not self._failsafe_since_ns:
            self._failsafe_since_ns = start_ns
        elif start_ns - self._failsafe_since_ns > self.cfg.stall_timeout * 1e9:
            self._lose(f"controller lost: no fresh command for {self.cfg.stall_timeout:g} s (passive since "
                       f"t = {k * self.cfg.dt:.3f} s)")
            return
        coefficients = self.passive if failsafe else self.command
        try:
            out = self.plant.step(z0, z1, coefficients)
        except SimulationError as exc:
            self.failed = str(exc)
            self.finished = True
            self.get_logger().error(f"{exc}; plant stopped")
            return
        self.road.pop(k)
        self.last_road_height = z1
        self._progress_ns = start_ns
        self.reoffers_this_step = 0
        done = bool(self.cfg.duration) and self.plant.time >= self.cfg.duration - 1e-12
        if not done:
            self._publish_state()  # first: the controller is waiting for it
        values = (out.sprung_mass_acceleration, out.tyre_deflection, out.suspension_deflection,
                  out.magnetic_gap_deformation)
        self.outputs_pub.publish(self._outputs_wire.encode(k * self.dt_ns, position=values))
        self.outputs_published += 1
        self._publish_applied(k, age, failsafe, start_ns - deadline_ns)
        self.rms.add(*values)
        self.timing.record_step(start_ns, deadline_ns, age, None if failsafe else self.command_latency_ns,
                                failsafe, road_hold)
        if done:
            self.finished = True
            self.get_logger().info(f"done: {self.plant.steps} steps, RMS {self.rms.value()}")

    def _publish_applied(self, k: int, age: int, failsafe: bool, lateness_ns: int) -> None:
        """The dampers' step (coefficient applied, relative velocity, force) and the step's
        timing (command age, fail-safe, lateness), on /iwm/applied."""
        dampers = self.plant.damper_step()
        n = dampers.coefficients.size
        position, velocity, effort = self._applied["position"], self._applied["velocity"], self._applied["effort"]
        position[:n] = dampers.coefficients
        position[n:] = (age, 1.0 if failsafe else 0.0, max(lateness_ns, 0) * 1e-9)
        velocity[:n] = dampers.velocities
        effort[:n] = dampers.forces
        self.applied_pub.publish(self._applied_wire.encode(k * self.dt_ns, position=position, velocity=velocity,
                                                           effort=effort))
        self.applied_published += 1

    def _publish_state(self) -> None:
        k = self.plant.steps
        stamp = k * self.dt_ns
        n = self.model.n_dof
        self._position[:n] = self.plant.state[:n]
        self._position[n] = self.road.get(k, math.nan)
        self._velocity[:n] = self.plant.state[n:]
        data = self._last_state = self._state_wire.encode(stamp, position=self._position, velocity=self._velocity)
        self._sent_ns[k % _SENT_RING] = time.monotonic_ns()
        self.state_pub.publish(data)
        self.states_published += 1
        if k % self.cfg.clock_every == 0:
            self._publish_clock(k)

    def _publish_clock(self, k: int) -> None:
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(k * self.dt_ns, 1_000_000_000)
        self.clock_pub.publish(self._clock_msg)
        self.clocks_published += 1

    # -- faults -------------------------------------------------------------------------
    def _lose(self, why: str) -> None:
        """An input is gone for good: stop, say why, exit with status 4."""
        self.lost = self.lost or why
        self.finished = True
        self.get_logger().error(f"{why}; plant stopped")

    def check_lockstep_progress(self, now_ns: int, reoffer_ns: int) -> None:
        """Lockstep: publish the pending state again when its answer is overdue (a lost
        message, a controller restarted), or /clock when the road is what is missing (a
        restarted road node serves from the clock); stop after ``stall_timeout`` without a step."""
        if not self.started or self.finished:
            return
        idle = now_ns - self._progress_ns
        if idle > self.cfg.stall_timeout * 1e9:
            k = self.plant.steps
            waiting = (f"the road at step {k}" if self.answered() else
                       f"the answer to state {k} from {self.bound_controller or 'a controller'}")
            self._lose(f"stalled at step {k} for {idle * 1e-9:.1f} s waiting for {waiting}")
        elif idle > reoffer_ns * (self.reoffers_this_step + 1):
            if self.answered():  # waiting for the road: tell a (restarted) road node where we are
                self._publish_clock(self.plant.steps)
            else:
                self.state_pub.publish(self._last_state)
                self.reoffers += 1
            self.reoffers_this_step += 1

    def check_inputs(self) -> None:
        """At each report: other command publishers (refused, reported) and a lost recorder."""
        if self.bound_controller is not None:
            others = self._command_publishers() - {self.bound_controller}
            if others - self.foreign_publishers:
                self.get_logger().warning(f"other publishers on {self.command_sub.topic_name}: {sorted(others)}; "
                                          f"only {self.bound_controller} commands the dampers")
            self.foreign_publishers |= others
        if self.cfg.wait_subscribers and self.outputs_pub.get_subscription_count() < self.cfg.wait_subscribers \
                and not self.lost:
            self.lost = f"recording lost at t = {self.plant.time:.3f} s (outputs subscribers below wait_subscribers)"
            self.get_logger().error(f"{self.lost}; the run goes on, its exit status will be 4")

    # -- reporting ----------------------------------------------------------------------
    def report_due(self, now_ns: int) -> bool:
        return self.started and now_ns >= self._next_report_ns

    def report_work(self, now_ns: int) -> bool:
        """One piece of a due /diagnostics report, each about 0.1 ms: the last window's
        figures, the whole run's, then the message. True once it is out."""
        if self._pending_window is None:
            self._next_report_ns = now_ns + int(self.cfg.diagnostics_period * 1e9)
            self._pending_window = self.timing.report(now_ns)
            self.check_inputs()
            return False
        if self._pending_report is None:
            self._pending_report = self._report_entries(self._pending_window, self.timing.total())
            return False
        self._publish_report(self._pending_report)
        self._pending_window = self._pending_report = None
        return True

    def publish_final_diagnostics(self) -> None:
        total = self.timing.close()
        self._publish_report(self._report_entries(total, total))

    def _report_entries(self, window: TimingReport, total: TimingReport) -> list[DiagnosticEntry]:
        name = self.get_fully_qualified_name()
        return [(int(window.level), f"{name}: timing (last report period)", window.message, name,
                 window.key_values()),
                (int(total.level), f"{name}: timing (whole run)", total.message, name,
                 [*total.key_values(), ("road chunks refused", str(self.road_refused)),
                  (f"published {self.state_pub.topic_name}", str(self.states_published)),
                  (f"published {self.outputs_pub.topic_name}", str(self.outputs_published)),
                  (f"published {self.clock_pub.topic_name}", str(self.clocks_published)),
                  (f"published {self.applied_pub.topic_name}", str(self.applied_published)),
                  ("cpu (% of a core)", f"{self.cpu_percent():.0f}"), ("finished", str(self.finished)),
                  ("failed", self.failed or self.lost or ""),
                  ("bound controller", self.bound_controller or ""),
                  ("foreign command publishers", " ".join(sorted(self.foreign_publishers))),
                  ("state re-offers", str(self.reoffers))])]

    def _publish_report(self, entries: list[DiagnosticEntry]) -> None:
        if self.context.ok():
            self.diagnostics_pub.publish(encode_diagnostic_array(self.plant.steps * self.dt_ns, entries))

    def deliver(self, timeout: float = 2.0) -> list[str]:
        """Wait until every subscriber has acknowledged what was published (the last
        outputs and the final report reach the recorder before the process exits).
        Returns the topics still unacknowledged. /diagnostics is not waited for: a 1 Hz
        writer is acknowledged at the reliable writer's 3 s heartbeat, while its final report
        has already gone out (the installed-graph test finds it in the bag)."""
        if not self.context.ok():
            return ["(context shut down)"]
        wait = Duration(nanoseconds=int(timeout * 1e9))
        return [p.topic_name for p in (self.outputs_pub, self.applied_pub, self.state_pub, self.clock_pub)
                if not p.wait_for_all_acked(wait)]

    def cpu_percent(self) -> float:
        """CPU time of the process (all threads) since the first step, in % of one core."""
        cpu, wall_ns = self._cpu_start
        wall = (time.monotonic_ns() - wall_ns) * 1e-9
        return 100.0 * (time.process_time() - cpu) / wall if wall > 0 else float("nan")

    def summary(self) -> str:
        return (summary_text(self.timing.close(), f"{self.get_name()} ({self.cfg.mode}) timing")
                + f"\n  cpu              {self.cpu_percent():.0f} % of a core")
