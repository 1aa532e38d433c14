"""Plant node: integrates the IWM-suspension and SRM air-gap dynamics at a fixed 1 ms step.

Owns sim time (``clock``). Each step uses the road preview for t_k and t_k+1 and the damper
command in force, then publishes the state (for the controller) and keeps the step's outputs
and damper record, published every ``record_every`` steps as one batch each (and what is
left at the end of a run, a stop or a fault). What each step applies (command acceptance, age, hold, fail-safe,
road hold) is the pure ``iwm_core.loop.policy.StepPolicy``; this node feeds it the messages
and publishes what it decides. The loops that drive it are in ``iwm_plant.loop``:

- ``realtime``: step k is due at t0 + k dt on the steady clock (never the ROS clock, so
  ``use_sim_time`` cannot stall it). t0 is when the answer to state 0 arrived, so step 0
  applies a command like every other. A late step is still taken and counted.
- ``lockstep``: a step is taken as soon as the command answering the current state
  arrives: deterministic, as fast as the graph allows, equal to the offline run.

Inputs come from the peers named by ``controller_node`` and ``road_node`` only
(``iwm_plant.peers``); anything else on those topics is refused by its sender's name before
it is deserialised, counted per sender, and a flood of it is reported by name.
"""

from __future__ import annotations

import threading
import time
from dataclasses import asdict, replace

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from iwm_core.control.law_ids import FORCE, SEMI_ACTIVE
from iwm_core.errors import SimulationError
from iwm_core.loop.policy import CommandRefusedError, StepPolicy
from iwm_core.loop.road_buffer import RoadChunkError
from iwm_core.loop.timer_probe import TimerProbe
from iwm_core.loop.timing import StepTiming
from iwm_core.physics.car import CORNERS
from iwm_core.physics.metrics import RunningRms
from iwm_core.physics.plant import Plant
from iwm_core.sim.car_plant import CarPlant
from iwm_core.sim.scenario import FULL_CAR, design_values, node_plant_config
from iwm_msgs_py.graph import (
    OUTPUT_NAMES,
    TOPIC_APPLIED,
    TOPIC_CLOCK,
    TOPIC_COMMAND,
    TOPIC_CONFIG,
    TOPIC_OUTPUTS,
    TOPIC_ROAD,
    TOPIC_STATE,
)
from iwm_msgs_py.interfaces import (
    CONTROL_QOS,
    POLLED_CONTROL_QOS,
    ROAD_QOS,
    STREAM_QOS,
    applied_wire,
    command_wire,
    outputs_wire,
    road_wire,
    state_wire,
)
from iwm_runtime.configuration import ConfigurationPublisher, configurations_of
from iwm_runtime.params import accept_integers, change_checker
from iwm_runtime.rclpy_private import TakenSubscription
from iwm_runtime.throttled import ThrottledWarning

from .inputs import ForeignCommandError, decode_command, decode_wheel_road
from .peers import Peer, qualified_name
from .plant_params import PARAMETERS, declare_parameters, policy_config
from .plant_report import PlantCounts, car_done_table, done_table
from .reporting import PlantReporter

__all__ = ["PlantNode"]

_SENT_RING = 1024  # states whose publish time is kept, for the latency of their answers
# s: a sample dropped on the way in a burst is sent again after the reliable writer's next
# heartbeat (0.25 s apart, config/fastdds.xml); a subscriber that has not acknowledged within
# this is gone. 15, not 5: measured 2026-12-16 beside 4 busy processes, a recorder that took
# over 5 s to acknowledge the end got every message (its bag complete) while the plant called
# the recording lost. A dead recorder ends the wait sooner: its reader is dropped at its 3 s
# lease.
DELIVER_TIMEOUT = 15.0


class PlantNode(Node):
    """The plant: parameters to a frozen config, messages into the step policy, each step's
    state, outputs and damper record out, reports on /diagnostics."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("iwm_plant", **kwargs)  # type: ignore[arg-type]
        self.cfg = declare_parameters(self)
        accept_integers(self, lambda: PARAMETERS)
        self.wheels: tuple[str, ...] = CORNERS if self.cfg.model == FULL_CAR else ()  # a full car's, each a road
        self.plant, design = self._make_plant()
        self._start_kernel_load()
        self.model = self.plant.model
        self.dampers = self.model.damper_names  # once: the model's property builds the tuple each call
        self.passive = self.model.damper_coefficients
        config = self.plant.config.corners[0] if isinstance(self.plant, CarPlant) else self.plant.config
        self.forced = config.actuation == FORCE  # a command is then coefficients, then forces
        self.dt_ns = int(round(self.cfg.dt * 1e9))
        # the fail-safe: the passive coefficients (and no actuator force)
        fail_safe = np.concatenate([self.passive, np.zeros_like(self.passive)]) if self.forced else self.passive
        self.policy = StepPolicy(policy_config(self.cfg), fail_safe, wheels=len(self.wheels) or 1)
        self.add_on_set_parameters_callback(change_checker(lambda: PARAMETERS))
        self.add_post_set_parameters_callback(self._apply_change)
        self._init_run_state()
        self._init_outputs()
        self.reports = PlantReporter(self)
        self._init_inputs()
        self.peer_configs: dict[str, dict[str, str]] = {}
        self.create_subscription(DiagnosticArray, TOPIC_CONFIG,
                                 lambda msg: self.peer_configs.update(configurations_of(msg)), ROAD_QOS)
        self.configuration = ConfigurationPublisher(self, lambda: {"model.name": self.model.name,
                                                                   "road.wheels": ", ".join(self.wheels) or "1",
                                                                   **design})
        self.get_logger().info(f"plant {self.model.name}, {self.cfg.speed_kmh:g} km/h, dt {self.cfg.dt:g} s, "
                               f"mode {self.cfg.mode}; controller {self.controller.name}, road {self.road_peer.name}")

    def _make_plant(self) -> tuple[Plant | CarPlant, dict[str, float]]:
        """The quarter car's plant, or the full car's (``model`` full_car), and the design it runs
        by name (what iwm/config says of it)."""
        c = self.cfg
        if self.wheels:
            from iwm_core.sim.car_scenario import node_car_config
            from iwm_runtime.params import ParameterError

            if c.damper_lag_s:
                raise ParameterError(f"damper_lag_s = {c.damper_lag_s:g} s: the full car models ideal dampers (0)")
            car = node_car_config(c.params_file, c.speed_kmh, c.radial_force, c.dt, c.semi_active, c.actuation,
                                  c.design)
            values = {**design_values(car.corners[0]), **{f"car.{k}": v for k, v in asdict(car.geometry).items()}}
            return CarPlant(car), values
        config = replace(node_plant_config(c.model, c.params_file, c.speed_kmh, c.radial_force, c.dt, c.semi_active,
                                           c.actuation, c.design), damper_lag_s=c.damper_lag_s)
        return Plant(config), design_values(config)

    def _init_run_state(self) -> None:
        self.counts = PlantCounts()
        self.command_latency_ns: int | None = None
        self._sent_ns = [0] * _SENT_RING
        self.rms = RunningRms(len(self.output_names()))
        self.timing = StepTiming(self.cfg.dt, lockstep=self.cfg.mode == "lockstep")
        self.finished = self.started = self.clock_started = False
        self.failed: str | None = None  # the physics left its valid region: exit status 1
        self.refused_to_start: str | None = None  # a peer runs something else: exit status 2
        self.lost: str | None = None  # an input (road, controller, recording) lost: exit status 4
        self.reoffers_this_step = 0
        self.progress_ns = 0  # steady-clock time of the last step taken
        self._last_state = b""
        self.warn_command = ThrottledWarning(self.get_logger())
        self._warn_road = ThrottledWarning(self.get_logger())

    def _init_outputs(self) -> None:
        """The recorded streams' wires, buffers and publishers, and their counts."""
        me = self.get_fully_qualified_name()
        self._state_wire = state_wire(self.model.bodies, source=me, wheels=self.wheels)
        self._outputs_wire = outputs_wire(self.dt_ns, source=me, names=self.output_names())
        self._applied_wire = applied_wire(self.model.damper_names, self.dt_ns, source=me)
        batch, n_applied = self.cfg.record_every, len(self._applied_wire.names)
        # the batch being filled: step batch_start + i in row i, batch_rows rows so far
        self._outputs = np.zeros((batch, len(self._outputs_wire.names)))
        self._applied = {f: np.zeros((batch, n_applied)) for f in ("position", "velocity", "effort")}
        self._batch_start = self._batch_rows = 0
        n = self.model.n_dof + (len(self.wheels) or 1)  # the bodies, then the road under each wheel
        self._position, self._velocity = np.zeros(n), np.zeros(n)
        self._clock_msg = Clock()
        self.clock_pub = self.create_publisher(Clock, TOPIC_CLOCK, STREAM_QOS)
        self.state_pub = self.create_publisher(JointState, TOPIC_STATE, STREAM_QOS)
        self.outputs_pub = self.create_publisher(JointTrajectory, TOPIC_OUTPUTS, STREAM_QOS)
        self.applied_pub = self.create_publisher(JointTrajectory, TOPIC_APPLIED, STREAM_QOS)
        self.counts.published = {p.topic_name: 0 for p in (self.state_pub, self.outputs_pub, self.clock_pub,
                                                           self.applied_pub)}
        # the counts' keys, resolved once (a publisher's topic_name asks rcl each time: 4-5 us)
        self._topic_of = {"state": self.state_pub.topic_name, "outputs": self.outputs_pub.topic_name,
                          "clock": self.clock_pub.topic_name, "applied": self.applied_pub.topic_name}

    def _init_inputs(self) -> None:
        """Commands and road, each from one named peer (refused by sender before decoding).
        Real time takes the commands at each deadline (``take_commands``), so the loop wakes
        once a step, at the deadline, not also when the answer arrives; lockstep steps on the
        answer, so its commands are the executor's callbacks."""
        self.command_sub: TakenSubscription | Subscription
        if self.cfg.mode == "realtime":
            self.command_sub = TakenSubscription(self, JointState, TOPIC_COMMAND, POLLED_CONTROL_QOS)
        else:
            self.command_sub = self.create_subscription(JointState, TOPIC_COMMAND, self._on_command_now, CONTROL_QOS,
                                                        raw=True)
        self.road_sub = self.create_subscription(PathMsg, TOPIC_ROAD, self._on_road, ROAD_QOS, raw=True)
        self.controller = Peer("controller", qualified_name(self, self.cfg.controller_node),
                               self.command_sub.topic_name, listens=self.state_pub.topic_name)
        self.road_peer = Peer("road node", qualified_name(self, self.cfg.road_node), self.road_sub.topic_name)
        self.counts.controller, self.counts.road = self.controller.name, self.road_peer.name
        self._command_wire = command_wire(self.model.damper_names, source=self.controller.name,
                                          actuation=self.cfg.actuation)
        self._sequence_wire = command_wire(self.model.damper_names, source=self.controller.name, sequence=True) \
            if self.cfg.actuation == SEMI_ACTIVE else None
        self._road_wires = [road_wire(source=self.road_peer.name, wheel=w) for w in self.wheels or ("",)]

    def _start_kernel_load(self) -> None:
        """The compiled kernel loads (``Plant.warm_up``: numba's import and its cached machine
        code, about 1.5 s here) in a thread while the node is already discoverable and waits
        for its peers; the first step waits for it (``kernel_ready``, ``begin``)."""
        self.kernel_error: str | None = None  # the load failed: the start is refused (status 2)
        self.timer_probe: TimerProbe | None = None  # the machine's timer floor beside the run (real time)
        self._probing = self.cfg.mode == "realtime" and self.cfg.timer_probe > 0
        self._probe_error: str | None = None
        self._kernel_thread = threading.Thread(target=self._load_kernel, name="kernel-load", daemon=True)
        self._kernel_thread.start()

    def _load_kernel(self) -> None:
        start = time.monotonic()
        try:
            self.plant.warm_up()
        except Exception as exc:  # a broken install or numba cache: said at the start, never raised in a thread
            self.kernel_error = f"the compiled kernel did not load ({type(exc).__name__}: {exc})"
            return
        if self._probing:
            self._probe_error = TimerProbe.load()  # compiled now: in the loop it would hold the GIL
        self.get_logger().info(f"kernel loaded in {time.monotonic() - start:.2f} s")

    def kernel_ready(self) -> bool:
        """The compiled kernel is loaded (or failed to: ``kernel_error``)."""
        return not self._kernel_thread.is_alive()

    def _await_kernel(self) -> None:
        self._kernel_thread.join()
        if self.kernel_error:
            raise SimulationError(self.kernel_error)

    @property
    def command(self) -> np.ndarray:
        """The command in force (N s/m, before the plant's clipping; force actuation: the
        coefficients, then the forces in N)."""
        return self.policy.command

    def _apply_change(self, params: list[RosParameter]) -> None:
        # callbacks run between steps on the executor's thread: in force from the next step
        names = [p.name for p in params if p.name in ("command_timeout", "stall_timeout", "road_timeout")]
        if not names:
            return
        self.cfg = replace(self.cfg, **{p.name: float(p.value) for p in params if p.name in names})  # type: ignore[arg-type]
        self.policy.config = policy_config(self.cfg)
        self.get_logger().info(", ".join(f"{n} {getattr(self.cfg, n):g} s" for n in names)
                               + f" from step {self.plant.steps}")
        self.configuration.publish()

    # -- start-up -----------------------------------------------------------------------
    def begin(self) -> None:
        """State 0 goes out; the loop then waits for its answer (``start_clock``)."""
        self._await_kernel()
        self.started = True
        self.plant.reset(self.policy.road[0])
        self.policy.last_height = self.policy.road[0]
        self._publish_state()

    def start_clock(self, now_ns: int) -> None:
        """Time origin of the run (steady clock, ns): step k is due at now + k dt. In real
        time the timer probe starts with it (a thread: the process's scheduling).

        Parameters
        ----------
        now_ns : int
            The steady clock now (ns).
        """
        if self._probing:
            if self._probe_error:
                self.get_logger().warning(f"{self._probe_error}: the report has no timer floor")
            else:
                self.timer_probe = TimerProbe(self.cfg.timer_probe).start()
        self.clock_started = True
        self.progress_ns = now_ns
        self.timing.start(now_ns)
        self.reports.start(now_ns)

    def resume(self, now_ns: int) -> int:
        """After the loop was left: the time origin that makes the next step due one period
        from ``now_ns``.

        Parameters
        ----------
        now_ns : int
            The steady clock now (ns).

        Returns
        -------
        int
            The new time origin (ns).
        """
        self.timing.resume(now_ns)
        return now_ns - self.plant.steps * self.dt_ns

    # -- inputs -------------------------------------------------------------------------
    def _on_road(self, data: bytes) -> None:
        try:
            wheel, chunk = decode_wheel_road(data, self._road_wires, self.road_peer.name, self.dt_ns)
            if self.wheels:
                self.policy.road.add(chunk.times_ns, chunk.distances, chunk.heights, wheel=wheel)
            else:
                self.policy.road.add(chunk.times_ns, chunk.distances, chunk.heights)
        except RoadChunkError as exc:
            self.counts.road_refused += 1
            self._warn_road(f"road chunk refused: {exc}")

    def take_commands(self) -> None:
        """Real time: the commands waiting, oldest first, into the step policy."""
        reader = self.command_sub
        if isinstance(reader, TakenSubscription):
            while (message := reader.take()) is not None:
                self._on_command(*message)

    def _on_command_now(self, data: bytes) -> None:
        self._on_command(data, time.time_ns())

    def _on_command(self, data: bytes, received_ns: int) -> None:
        """A command received at ``received_ns`` (wall clock, ns): decoded, checked, taken
        by the policy; lockstep steps on the answer to the newest state."""
        newest = self.plant.steps if self.started else -1
        try:
            stamp_ns, values, following = decode_command(data, self._command_wire, self.controller.name,
                                                         self.dampers, self.cfg.actuation,
                                                         self._sequence_wire)
            if not self.policy.accept(stamp_ns, values, newest, following):
                return  # a repeat or an older answer than the one in force
        except CommandRefusedError as exc:
            if isinstance(exc, ForeignCommandError):
                self.counts.refuse(exc.source)
            self.timing.record_refused()
            self.warn_command(f"damper command refused: {exc}")
            return
        step = self.policy.command_step
        assert step is not None
        # an answer older than the ring (a long command_timeout) has no publish time left
        self.command_latency_ns = received_ns - self._sent_ns[step % _SENT_RING] if newest - step < _SENT_RING \
            else None
        if self.cfg.mode == "lockstep" and step == newest and self.clock_started:
            now = time.monotonic_ns()
            self.take_step(now, now)

    # -- stepping -----------------------------------------------------------------------
    def step_if_answered(self, now_ns: int) -> None:
        """Lockstep: take the step whose answer is in but which waited (for the road).

        Parameters
        ----------
        now_ns : int
            The steady clock now (ns).
        """
        if self.clock_started and self.answered():
            self.take_step(now_ns, now_ns)

    def answered(self) -> bool:
        """The newest state's answer is in."""
        return self.policy.answered(self.plant.steps)

    def take_step(self, start_ns: int, deadline_ns: int) -> None:
        """Step k -> k+1 (``deadline_ns``: when it was due; lockstep: now).

        Parameters
        ----------
        start_ns : int
            When the step starts (steady clock, ns).
        deadline_ns : int
            When it was due (ns); its lateness is ``start_ns - deadline_ns``.
        """
        if self.finished:
            return
        k = self.plant.steps
        step = self.policy.next_step(k, start_ns)
        if step is None:
            if self.policy.lost:
                self.lose(self.policy.lost)
            return  # lockstep: waits for the road; the next chunk resumes the step
        try:
            if self.forced:
                n = self.passive.size
                out = self.plant.step(step.z0, step.z1, step.coefficients[:n], step.coefficients[n:])
            else:
                out = self.plant.step(step.z0, step.z1, step.coefficients)
        except SimulationError as exc:
            self.failed = str(exc)
            self.finished = True
            self.get_logger().error(f"{exc}; plant stopped")
            return
        self.policy.taken(k, step.z1)
        self.counts.predicted += step.predicted
        self.progress_ns = start_ns
        self.reoffers_this_step = 0
        done = bool(self.cfg.duration) and self.plant.time >= self.cfg.duration - 1e-12
        if not done:
            self._publish_state()  # first: the controller is waiting for it
        values = out.values
        self._keep_record(k, values, step.timing(start_ns - deadline_ns))
        if self.wheels:
            self.rms.add_values(values)
        else:
            self.rms.add(*values)
        self.timing.record_step(start_ns, deadline_ns, step.age, None if step.fail_safe else self.command_latency_ns,
                                step.fail_safe, step.road_hold)
        if done:
            self.finished = True
            self.get_logger().info(car_done_table(self.plant.steps, self.plant.time, self.output_names(),
                                                  self.rms.values()) if self.wheels else
                                   done_table(self.plant.steps, self.plant.time, self.rms.value()))

    def _keep_record(self, k: int, values: tuple[float, ...], timing: tuple[float, ...]) -> None:
        """Step k's outputs, its dampers' step (coefficient applied, relative velocity, force)
        and its timing entries (``Step.timing``) into the batch; the batch out when full."""
        if not self._batch_rows:
            self._batch_start = k
        row = self._batch_rows
        self._outputs[row] = values
        dampers = self.plant.damper_step()
        n = dampers.coefficients.size
        position, velocity, effort = self._applied["position"], self._applied["velocity"], self._applied["effort"]
        position[row, :n] = dampers.coefficients
        position[row, n:] = timing
        velocity[row, :n] = dampers.velocities
        effort[row, :n] = dampers.forces
        self._batch_rows += 1
        if self._batch_rows == self.cfg.record_every:
            self.publish_records()

    def publish_records(self) -> None:
        """The steps kept since the last batch, on iwm/outputs and iwm/applied (nothing when none).
        Called when a batch is full, and by the loops when they end (the run done, a fault, an
        input lost, a stop): every step taken reaches the recorder."""
        rows = self._batch_rows
        if not rows:
            return
        self._batch_rows = 0
        stamp = self._batch_start * self.dt_ns
        self.outputs_pub.publish(self._outputs_wire.encode(stamp, position=self._outputs[:rows]))
        self.counts.published[self._topic_of["outputs"]] += 1
        self.applied_pub.publish(self._applied_wire.encode(stamp, **{f: a[:rows] for f, a in self._applied.items()}))
        self.counts.published[self._topic_of["applied"]] += 1

    def output_names(self) -> tuple[str, ...]:
        """The outputs' names, in the order of iwm/outputs."""
        return self.plant.model.output_names if isinstance(self.plant, CarPlant) else OUTPUT_NAMES

    def _publish_state(self) -> None:
        k = self.plant.steps
        n = self.model.n_dof
        self._position[:n] = self.plant.state[:n]
        self._position[n:] = self.policy.road.get(k, float("nan"))  # the height under each wheel
        self._velocity[:n] = self.plant.state[n:]
        data = self._last_state = self._state_wire.encode(k * self.dt_ns, position=self._position,
                                                          velocity=self._velocity)
        self._sent_ns[k % _SENT_RING] = time.time_ns()  # the wall clock, as the commands' reception times
        self.state_pub.publish(data)
        self.counts.published[self._topic_of["state"]] += 1
        if k % self.cfg.clock_every == 0:
            self.publish_clock(k)

    def publish_clock(self, k: int) -> None:
        """/clock at step ``k``'s sim time.

        Parameters
        ----------
        k : int
            The step.
        """
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(k * self.dt_ns, 1_000_000_000)
        self.clock_pub.publish(self._clock_msg)
        self.counts.published[self._topic_of["clock"]] += 1

    def reoffer_state(self) -> None:
        """The newest state once more (its answer is overdue: lost, or a controller restarted)."""
        self.state_pub.publish(self._last_state)
        self.counts.published[self._topic_of["state"]] += 1  # a message like any other: the bag holds it
        self.counts.reoffers += 1
        self.timing.reoffers += 1
        self.reoffers_this_step += 1

    # -- faults -------------------------------------------------------------------------
    def lose(self, why: str) -> None:
        """An input is gone for good: stop, say why, exit with status 4.

        Parameters
        ----------
        why : str
            What was lost, for the log and the report.
        """
        self.lost = self.lost or why
        self.finished = True
        self.get_logger().error(f"{why}; plant stopped")

    def stop_probe(self) -> None:
        """The timer probe ends (within a burst); its counts stay for the last report."""
        if self.timer_probe is not None:
            self.timer_probe.stop()

    def destroy_node(self) -> None:
        """A polled command reader first (no executor knows it), then the node."""
        self.stop_probe()
        if isinstance(self.command_sub, TakenSubscription):
            self.command_sub.destroy()
        super().destroy_node()

    def deliver(self, timeout: float = DELIVER_TIMEOUT) -> list[str]:
        """Wait until every subscriber has acknowledged what was published (the last
        outputs and the final report reach the recorder before the process exits).
        Returns the topics still unacknowledged. /diagnostics is not waited for: its final
        report has already gone out, and is repaired like any sample if lost on the way
        (the installed-graph test finds it in the bag).

        Parameters
        ----------
        timeout : float, optional
            Seconds of wall time to wait (s).
        """
        if not self.context.ok():
            return ["(context shut down)"]
        wait = Duration(nanoseconds=int(timeout * 1e9))
        return [p.topic_name for p in (self.outputs_pub, self.applied_pub, self.state_pub, self.clock_pub)
                if not p.wait_for_all_acked(wait)]
