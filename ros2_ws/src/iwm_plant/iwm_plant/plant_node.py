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

import time
from dataclasses import replace

import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter

from iwm_core.control.law_ids import FORCE
from iwm_core.errors import SimulationError
from iwm_core.loop.policy import StepPolicy
from iwm_core.loop.timing import StepTiming
from iwm_core.physics.car import CORNERS
from iwm_core.physics.metrics import RunningRms
from iwm_core.sim.car_plant import CarPlant
from iwm_core.sim.scenario import FULL_CAR
from iwm_msgs_py.graph import (
    OUTPUT_NAMES,
)
from iwm_runtime.configuration import ConfigurationPublisher
from iwm_runtime.params import accept_integers, change_checker

from .inputs import PlantInputs
from .kernel_load import KernelLoad
from .outbox import PlantOutbox
from .plant_params import PARAMETERS, declare_parameters, make_plant, policy_config
from .plant_report import PlantCounts, car_done_table, done_table
from .reporting import PlantReporter, ReportedRun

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
        self.plant, design = make_plant(self.cfg, bool(self.wheels))
        self.kernel = KernelLoad(self.plant, self.cfg.timer_probe if self.cfg.mode == "realtime" else 0.0,
                                 self.get_logger())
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
        # the streams the plant sends, their counts the report's
        self.outbox = PlantOutbox(self, self.model.bodies, self.model.damper_names, self.output_names(), self.wheels,
                                  self.dt_ns, self.cfg.record_every, self.cfg.clock_every)
        self.counts.published = self.outbox.published
        self._init_inputs()
        self.reports = PlantReporter(self, ReportedRun(
            self.cfg, self.counts, self.timing, self.inputs, self.outbox, self.kernel, self.plant,
            lambda: (self.clock_started, self.finished, self.failed or "", self.lost or ""), self._lose_recording))
        self.peer_configs = self.inputs.peer_configs
        self.configuration = ConfigurationPublisher(self, lambda: {"model.name": self.model.name,
                                                                   "road.wheels": ", ".join(self.wheels) or "1",
                                                                   **design})
        self.get_logger().info(f"plant {self.model.name}, {self.cfg.speed_kmh:g} km/h, dt {self.cfg.dt:g} s, "
                               f"mode {self.cfg.mode}; controller {self.controller.name}, road {self.road_peer.name}")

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

    def _init_inputs(self) -> None:
        """Commands and road (``PlantInputs``); the answer to a state gives its latency and, in
        lockstep, the step."""
        self.inputs = PlantInputs(self, self.cfg, self.dampers, self.wheels, self.dt_ns,
                                  self.outbox.state_pub.topic_name, self.policy, self.counts, self.timing,
                                  lambda: self.plant.steps if self.started else -1, self._answered)
        self.controller, self.road_peer = self.inputs.controller, self.inputs.road_peer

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
        self.kernel.wait()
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
        self.kernel.start_probe()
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
    def _answered(self, step: int, received_ns: int) -> None:
        """The answer to state ``step`` taken (received at ``received_ns``, wall clock): its latency;
        lockstep steps on the answer to the newest state."""
        newest = self.plant.steps if self.started else -1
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
        self.outbox.keep(k, values, self.plant.damper_step(), step.timing(start_ns - deadline_ns))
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

    def output_names(self) -> tuple[str, ...]:
        """The outputs' names, in the order of iwm/outputs."""
        return self.plant.model.output_names if isinstance(self.plant, CarPlant) else OUTPUT_NAMES

    def _publish_state(self) -> None:
        k = self.plant.steps
        roads = self.policy.road.get(k, float("nan"))  # the height under each wheel
        self._sent_ns[k % _SENT_RING] = self.outbox.publish_state(k, self.plant.state, roads)

    def reoffer_state(self) -> None:
        """The newest state once more (its answer is overdue: lost, or a controller restarted)."""
        self.outbox.republish_state()
        self.counts.reoffers += 1
        self.timing.reoffers += 1
        self.reoffers_this_step += 1

    # -- faults -------------------------------------------------------------------------
    def _lose_recording(self, why: str) -> None:
        self.lost = why  # the run goes on; its exit status will be 4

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

    def destroy_node(self) -> None:
        """A polled command reader first (no executor knows it), then the node."""
        self.kernel.stop_probe()
        self.inputs.destroy()
        super().destroy_node()

    def deliver(self, timeout: float = DELIVER_TIMEOUT) -> list[str]:
        """Wait until every subscriber has acknowledged what was published (the last outputs and
        the final report reach the recorder before the process exits; /diagnostics is not waited
        for: its final report is out, and is repaired like any sample if lost on the way).

        Parameters
        ----------
        timeout : float, optional
            Seconds of wall time to wait (s).

        Returns
        -------
        list of str
            The topics still unacknowledged.
        """
        return self.outbox.unacknowledged(timeout) if self.context.ok() else ["(context shut down)"]
