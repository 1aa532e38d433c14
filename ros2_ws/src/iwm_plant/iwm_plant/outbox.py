"""What the plant sends: each step's state (the controller waits for it), /clock every
``clock_every`` steps, and each step's outputs and damper record, kept in batches of
``record_every`` steps and published as one JointTrajectory each (and what is left when a run
ends), with the count of every message published."""

from __future__ import annotations

import time

import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from iwm_core.physics.plant import DamperStep
from iwm_msgs_py.graph import TOPIC_APPLIED, TOPIC_CLOCK, TOPIC_OUTPUTS, TOPIC_STATE
from iwm_msgs_py.interfaces import STREAM_QOS, applied_wire, outputs_wire, state_wire

__all__ = ["PlantOutbox"]


class PlantOutbox:
    """The plant's four streams and their counts (``published``, by topic).

    Parameters
    ----------
    node : Node
        The plant node (the publishers are its).
    bodies, dampers, outputs : tuple of str
        The model's bodies, dampers and outputs, in message order.
    wheels : tuple of str
        A full car's wheels (a road entry each in the state); empty: one road entry.
    dt_ns : int
        The plant's step (ns).
    record_every, clock_every : int
        Steps per batch of the recorded streams, and between /clock messages.
    """

    def __init__(self, node: Node, bodies: tuple[str, ...], dampers: tuple[str, ...], outputs: tuple[str, ...],
                 wheels: tuple[str, ...], dt_ns: int, record_every: int, clock_every: int) -> None:
        me = node.get_fully_qualified_name()
        self.dt_ns, self.record_every, self.clock_every = dt_ns, record_every, clock_every
        self._state_wire = state_wire(bodies, source=me, wheels=wheels)
        self._outputs_wire = outputs_wire(dt_ns, source=me, names=outputs)
        self._applied_wire = applied_wire(dampers, dt_ns, source=me)
        n_applied = len(self._applied_wire.names)
        # the batch being filled: step batch_start + i in row i, batch_rows rows so far
        self._outputs = np.zeros((record_every, len(self._outputs_wire.names)))
        self._applied = {f: np.zeros((record_every, n_applied)) for f in ("position", "velocity", "effort")}
        self._batch_start = self._batch_rows = 0
        self._n_dof = len(bodies)
        n = self._n_dof + (len(wheels) or 1)  # the bodies, then the road under each wheel
        self._position, self._velocity = np.zeros(n), np.zeros(n)
        self._last_state = b""
        self._clock_msg = Clock()
        self.clock_pub = node.create_publisher(Clock, TOPIC_CLOCK, STREAM_QOS)
        self.state_pub = node.create_publisher(JointState, TOPIC_STATE, STREAM_QOS)
        self.outputs_pub = node.create_publisher(JointTrajectory, TOPIC_OUTPUTS, STREAM_QOS)
        self.applied_pub = node.create_publisher(JointTrajectory, TOPIC_APPLIED, STREAM_QOS)
        # the counts' keys, resolved once (a publisher's topic_name asks rcl each time: 4-5 us)
        self._state_t, self._outputs_t = self.state_pub.topic_name, self.outputs_pub.topic_name
        self._clock_t, self._applied_t = self.clock_pub.topic_name, self.applied_pub.topic_name
        self.published = dict.fromkeys((self._state_t, self._outputs_t, self._clock_t, self._applied_t), 0)

    def publish_state(self, k: int, state: np.ndarray, roads: float | np.ndarray) -> int:
        """Step ``k``'s state out (and /clock on its steps).

        Parameters
        ----------
        k : int
            The step.
        state : (2n,) ndarray
            Positions (m), then velocities (m/s).
        roads : float or ndarray
            The road height under each wheel (m).

        Returns
        -------
        int
            The wall clock (ns) when it was handed to the middleware.
        """
        n = self._n_dof
        self._position[:n] = state[:n]
        self._position[n:] = roads
        self._velocity[:n] = state[n:]
        data = self._last_state = self._state_wire.encode(k * self.dt_ns, position=self._position,
                                                          velocity=self._velocity)
        sent = time.time_ns()  # the wall clock, as the commands' reception times
        self.state_pub.publish(data)
        self.published[self._state_t] += 1
        if k % self.clock_every == 0:
            self.publish_clock(k)
        return sent

    def publish_clock(self, k: int) -> None:
        """/clock at step ``k``'s sim time.

        Parameters
        ----------
        k : int
            The step.
        """
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(k * self.dt_ns, 1_000_000_000)
        self.clock_pub.publish(self._clock_msg)
        self.published[self._clock_t] += 1

    def republish_state(self) -> None:
        """The newest state once more (a message like any other: the bag holds it)."""
        self.state_pub.publish(self._last_state)
        self.published[self._state_t] += 1

    def keep(self, k: int, values: tuple[float, ...], dampers: DamperStep, timing: tuple[float, ...]) -> None:
        """Step k's outputs, its dampers' step and its timing entries into the batch; the
        batch out when full.

        Parameters
        ----------
        k : int
            The step.
        values : tuple of float
            Its outputs, in ``outputs`` order (SI).
        dampers : DamperStep
            Each damper's coefficient applied (N s/m), relative velocity (m/s) and force (N).
        timing : tuple of float
            The step's timing entries (``Step.timing``: command age, fail-safe, lateness).
        """
        if not self._batch_rows:
            self._batch_start = k
        row = self._batch_rows
        self._outputs[row] = values
        n = dampers.coefficients.size
        position, velocity, effort = self._applied["position"], self._applied["velocity"], self._applied["effort"]
        position[row, :n] = dampers.coefficients
        position[row, n:] = timing
        velocity[row, :n] = dampers.velocities
        effort[row, :n] = dampers.forces
        self._batch_rows += 1
        if self._batch_rows == self.record_every:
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
        self.published[self._outputs_t] += 1
        self.applied_pub.publish(self._applied_wire.encode(stamp, **{f: a[:rows] for f, a in self._applied.items()}))
        self.published[self._applied_t] += 1

    def recorded_topics(self) -> tuple[str, str]:
        """The recorded streams' topics (outputs, applied)."""
        return self._outputs_t, self._applied_t

    def unacknowledged(self, timeout: float) -> list[str]:
        """Wait until every subscriber has acknowledged what was published.

        Parameters
        ----------
        timeout : float
            Seconds of wall time per topic (s).

        Returns
        -------
        list of str
            The topics still unacknowledged.
        """
        wait = Duration(nanoseconds=int(timeout * 1e9))
        return [p.topic_name for p in (self.outputs_pub, self.applied_pub, self.state_pub, self.clock_pub)
                if not p.wait_for_all_acked(wait)]
