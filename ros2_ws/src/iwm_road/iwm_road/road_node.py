"""Road node: publishes the ISO 8608 profile ahead of the plant as preview chunks.

The profile (a class A-H or the paper's B/C/D drive, seeded) is synthesised once at start.
Chunks of ``chunk`` seconds are published as nav_msgs/Path (sample time, distance, height;
the Path's frame_id names this node, the plant takes its road from the road node it is
bound to) so that the published road always runs at least ``preview`` seconds ahead of the
plant's sim time, read from its clock (with several plants on one clock: ahead of the
fastest). The first ``preview`` seconds go out at start: the whole profile of a run is
known then, and a road node starved of the CPU for seconds (a loaded machine, the plant and
controller at real-time priority) must not starve the plant; ``road_timeout`` is for a
road node that really stopped. By default ``preview`` is an hour, so the whole road of a run
goes out at start: with 10 s, a road node at normal priority beside 8 busy processes fell
10 s behind and the plant stopped at t = 19.4 s, road lost (measured, the main job).
Every chunk stays latched (transient local, the whole profile
up to MAX_LATCHED_CHUNKS): a plant started against a running road node receives the road
from its first sample, and a plant already running drops the repeats it has stepped past.

Beyond the paper, the road node is also the look-ahead sensor of the preview law: with
``preview_m`` > 0 it publishes on ``iwm/road_ahead`` what a sensor ``preview_m`` metres long
sees ahead of the wheel (``physics.preview_sensor``: its grid, height noise and position
error), as strips of the sensed heights entering the window, one at start and one each time
the plant's clock passes a sensor frame (``preview_rate``), never beyond the window.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from iwm_core.errors import ConfigError
from iwm_core.physics.car import CORNERS
from iwm_core.physics.preview_sensor import PreviewSensor, sensed_heights
from iwm_core.physics.roads import drive_profile
from iwm_core.sim.scenario import FULL_CAR, ROADS, Scenario
from iwm_msgs_py.cdr import stamp_ns
from iwm_msgs_py.graph import ROAD_REPORT, TOPIC_CLOCK, TOPIC_DIAGNOSTICS, TOPIC_ROAD, TOPIC_ROAD_AHEAD
from iwm_msgs_py.interfaces import CONTROL_QOS, DIAGNOSTICS_QOS, road_ahead_qos, road_qos, road_wire
from iwm_msgs_py.wire import encode_diagnostic_array
from iwm_runtime.configuration import ConfigurationPublisher
from iwm_runtime.params import (
    ParameterError,
    accept_integers,
    declare_config,
    help_text,
    param,
    parameter_types,
    shared,
    table,
)
from iwm_runtime.shared_params import DT, MODEL, PARAMS_FILE, SPEED_KMH
from iwm_runtime.spin import StopRequest, run_node

__all__ = ["PARAMETERS", "RoadNode", "RoadNodeConfig", "main"]


@dataclass(frozen=True)
class RoadNodeConfig:
    """The road node's parameters (``--help`` lists them in this order)."""

    road: str = param("drive", "ISO 8608 class A..H, or drive: the paper's B, C, D in sequence", choices=ROADS)
    seed: int = param(1, "random phases of the synthesis", range=(0, 2**31 - 1))
    speed_kmh: float = shared(SPEED_KMH)
    duration: float = param(10.0, "seconds of road (per drive segment) (s)", range=(0.1, 1e5))
    dt: float = shared(DT)
    preview: float = param(3600.0, "road published ahead of the plant's sim time (s; the default sends the whole "
                                   "road of a run up to an hour at start)", range=(0.002, 3600.0))
    chunk: float = param(0.1, "seconds of road per message (s)", range=(0.001, 10.0))
    preview_m: float = param(0.0, "the look-ahead sensor for the preview law: metres of road it sees ahead of the "
                                  "wheel, published on iwm/road_ahead (m; 0: no sensor)", range=(0.0, 100.0))
    preview_spacing: int = param(1, "the sensor's grid: a point every N steps of road (1 step = speed * dt)",
                                 range=(1, 1000))
    preview_noise_m: float = param(0.0, "RMS height error of each sensed point (m)", range=(0.0, 0.1))
    preview_offset_m: float = param(0.0, "the sensed profile's position error along the road (m)",
                                    range=(-10.0, 10.0))
    preview_rate: float = param(100.0, "sensor frames per second of sim time, paced by the plant's clock (Hz)",
                                range=(1.0, 1000.0))
    model: str = shared(MODEL)  # full_car: the four wheels' roads, else one wheel's
    params_file: str = shared(PARAMS_FILE)  # the design file; a full car's track and wheelbase from its car.* keys


PARAMETERS = table(RoadNodeConfig)
SUMMARY = ("Road node: synthesises an ISO 8608 profile once and publishes it ahead of the plant as "
           "latched nav_msgs/Path chunks, the whole profile kept for plants that join later.")
MAX_SAMPLES = 10_000_000  # a longer road is refused before any allocation (80 MB per array)
MAX_LATCHED_CHUNKS = 6000  # chunks kept for late-joining plants (10 min of road at 0.1 s chunks)


def parameter_types_of_node() -> dict[str, type]:
    """The road node's parameters, by name: their types (for ``--params-file`` checks)."""
    return parameter_types(PARAMETERS)


def declare_parameters(node: Node) -> RoadNodeConfig:
    cfg = declare_config(node, RoadNodeConfig)
    if cfg.model == FULL_CAR and cfg.preview_m > 0:
        raise ParameterError(f"preview_m = {cfg.preview_m:g} m: the full car's look-ahead sensor is not built yet "
                             "(preview_m must be 0 with model full_car)")
    segments = 3 if cfg.road == "drive" else 1
    samples = segments * cfg.duration / cfg.dt
    if samples > MAX_SAMPLES:
        raise ParameterError(f"duration = {cfg.duration:g} s at dt = {cfg.dt:g} s: {samples:.3g} road samples, "
                             f"more than {MAX_SAMPLES:.0e} (shorten duration or lengthen dt)")
    return cfg


class RoadNode(Node):
    """The road: an ISO 8608 profile (or the paper's B/C/D drive) for a seed and speed, sent as
    latched chunks that keep ``preview`` seconds ahead of the plant's clock."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("iwm_road", **kwargs)  # type: ignore[arg-type]
        self.cfg = declare_parameters(self)
        accept_integers(self, lambda: PARAMETERS)
        scenario = Scenario(road=self.cfg.road, speed_kmh=self.cfg.speed_kmh, duration=self.cfg.duration,
                            seed=self.cfg.seed, dt=self.cfg.dt)
        n_steps = int(round(scenario.total_duration / self.cfg.dt))
        # one row per wheel: one wheel's road, or the full car's four (its two tracks, the rear
        # wheels a wheelbase behind the front), each sent in chunks of its own (frame road/<wheel>)
        self.wheels: tuple[str, ...] = CORNERS if self.cfg.model == FULL_CAR else ()
        self.heights, self.distances = _wheel_roads(self.cfg, scenario, n_steps)
        self.dt_ns = int(round(self.cfg.dt * 1e9))
        self.chunk_steps = max(1, int(round(self.cfg.chunk / self.cfg.dt)))
        self.preview_steps = max(2, int(round(self.cfg.preview / self.cfg.dt)))
        self.published_until = 0  # exclusive step index
        self._sim_step = 0  # the plant's, from /clock
        # building 100 PoseStamped objects costs ms: the chunks are written into a layout made once
        self._wires = [road_wire(source=self.get_fully_qualified_name(), wheel=w) for w in self.wheels or ("",)]
        self.chunks_published = 0
        # Latched: the whole profile (up to MAX_LATCHED_CHUNKS), so that a plant started
        # against a running road node gets its road from the start.
        self.steps = self.heights.shape[1]
        total_chunks = -(-self.steps // self.chunk_steps) * len(self._wires)
        self.latched_chunks = min(total_chunks, MAX_LATCHED_CHUNKS)
        self.publisher = self.create_publisher(PathMsg, TOPIC_ROAD, road_qos(self.latched_chunks))
        # never more ahead than the history holds: a chunk pushed out of it before a reader
        # took it would be lost to that reader
        self.preview_steps = min(self.preview_steps,
                                 max(2, self.latched_chunks // len(self._wires) * self.chunk_steps - 1))
        if total_chunks > MAX_LATCHED_CHUNKS:
            self.get_logger().warning(
                f"the profile has {total_chunks} chunks, {MAX_LATCHED_CHUNKS} are kept: a plant that joins after "
                f"{MAX_LATCHED_CHUNKS // len(self._wires) * self.chunk_steps * self.cfg.dt:g} s of road cannot get it "
                "from the start")
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS,
                                                     DIAGNOSTICS_QOS)
        self.create_timer(1.0, self._report, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self.create_subscription(Clock, TOPIC_CLOCK, self._on_clock, CONTROL_QOS, raw=True)
        self._publish_up_to(self.preview_steps + 1)
        self.sensor = SensorStrips(self, scenario.speed, self.cfg, self.heights[0]) if self.cfg.preview_m > 0 else None
        if self.sensor is not None:
            self.sensor.publish_until(0)
        segments = scenario.drive()
        self.configuration = ConfigurationPublisher(self, lambda: {
            "road.segments": ", ".join(f"{s.road_class} {s.duration:g} s" for s in segments),
            "road.samples": int(self.steps), "road.rms_height": float(np.sqrt(np.mean(self.heights ** 2))),
            "road.wheels": ", ".join(self.wheels) or "1",
            **({"sensor.preview_m": self.cfg.preview_m, "sensor.spacing_steps": self.cfg.preview_spacing,
                "sensor.noise_m": self.cfg.preview_noise_m, "sensor.offset_m": self.cfg.preview_offset_m,
                "sensor.rate_hz": self.cfg.preview_rate} if self.sensor is not None else {})})
        self.get_logger().info(f"road {self.cfg.road}, seed {self.cfg.seed}, {scenario.total_duration:g} s, "
                               f"{self.cfg.speed_kmh:g} km/h" + (", the full car's four wheels" if self.wheels else ""))

    def _on_clock(self, data: bytes) -> None:
        # raw: a rosgraph_msgs/Clock is its stamp, read without building a message (100 Hz)
        step = self._sim_step = stamp_ns(data) // self.dt_ns
        if self.published_until - step < self.preview_steps:
            self._publish_up_to(step + self.preview_steps + self.chunk_steps)
        if self.sensor is not None:
            self.sensor.publish_until(step)

    def _report(self) -> None:
        if not self.context.ok():
            return
        ahead = (self.published_until - self._sim_step) * self.cfg.dt
        name = self.get_fully_qualified_name()
        entry = (0, f"{name}{ROAD_REPORT}", "ok", name,
                 [("road", self.cfg.road), ("seed", str(self.cfg.seed)),
                  (f"published {self.publisher.topic_name}", str(self.chunks_published)),
                  ("preview until (s)", f"{self.published_until * self.cfg.dt:.3f}"),
                  ("ahead of sim time (s)", f"{ahead:.3f}"),
                  *(self.sensor.key_values() if self.sensor is not None else [])])
        self.diagnostics_pub.publish(encode_diagnostic_array(self.get_clock().now().nanoseconds, [entry]))

    def _publish_up_to(self, end: int) -> None:
        end = min(end, self.steps)
        while self.published_until < end:
            first = self.published_until
            last = min(first + self.chunk_steps, self.steps)
            times = np.arange(first, last, dtype=np.int64) * self.dt_ns
            for wire, distances, heights in zip(self._wires, self.distances, self.heights):
                self.publisher.publish(wire.encode(times, distances[first:last], heights[first:last]))
                self.chunks_published += 1
            self.published_until = last


def _wheel_roads(cfg: RoadNodeConfig, scenario: Scenario, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """(wheels, n_steps + 1) heights (m) and distances along each wheel's track (m)."""
    s = np.arange(n_steps + 1, dtype=np.float64) * (cfg.dt * scenario.speed)
    if cfg.model != FULL_CAR:
        profile = drive_profile(scenario.drive(), scenario.speed, seed=cfg.seed)
        return profile.sample(scenario.speed, cfg.dt, n_steps)[None, :], s[None, :]
    from iwm_core.physics.tracks import drive_tracks
    from iwm_core.sim.car_scenario import node_car_geometry

    geometry = node_car_geometry(cfg.params_file)
    tracks = drive_tracks(scenario.drive(), scenario.speed, seed=cfg.seed, track=geometry.track,
                          wheelbase=geometry.wheelbase)
    front = s + geometry.wheelbase  # the front wheels a wheelbase along the tracks, the rear at their start
    return tracks.wheel_inputs(scenario.speed, cfg.dt, n_steps), np.vstack([front, front, s, s])


class SensorStrips:
    """The look-ahead sensor's output: the sensed road (``preview_sensor.sensed_heights``,
    computed once) published in strips as its window moves, ``preview_m`` ahead of the step."""

    def __init__(self, node: RoadNode, speed: float, cfg: RoadNodeConfig, heights: np.ndarray) -> None:
        self.sensor = PreviewSensor(cfg.preview_m, cfg.preview_spacing, cfg.preview_noise_m, cfg.preview_offset_m,
                                    seed=0)
        self.window_steps = self.sensor.horizon_steps(speed, cfg.dt)
        # the road past the run's end held, as an offline run sees it (a window at the last step reaches there)
        self.heights = sensed_heights(heights, self.sensor, speed, cfg.dt, self.window_steps + 2)
        self.distances = np.arange(self.heights.size, dtype=np.float64) * (cfg.dt * speed)
        self.dt_ns = node.dt_ns
        self.frame_steps = max(1, int(round(1.0 / (cfg.preview_rate * cfg.dt))))
        self.until = 0  # exclusive step index published
        self.frames = 0
        self._next_frame = 0
        depth = -(-self.window_steps // self.frame_steps) + 4  # a window's worth of strips, latched
        self.publisher = node.create_publisher(PathMsg, TOPIC_ROAD_AHEAD, road_ahead_qos(depth))
        self._wire = road_wire(source=node.get_fully_qualified_name())

    def publish_until(self, step: int) -> None:
        """The strip entering the window of the frame at ``step`` (none between frames)."""
        if step < self._next_frame:
            return
        self._next_frame = (step // self.frame_steps + 1) * self.frame_steps
        end = min(step + self.window_steps + 1, self.heights.size)
        if end <= self.until:
            return
        times = np.arange(self.until, end, dtype=np.int64) * self.dt_ns
        self.publisher.publish(self._wire.encode(times, self.distances[self.until:end], self.heights[self.until:end]))
        self.until = end
        self.frames += 1

    def key_values(self) -> list[tuple[str, str]]:
        return [(f"published {self.publisher.topic_name}", str(self.frames)),
                ("sensor window (m)", f"{self.sensor.preview_m:g}"),
                ("sensed until (s)", f"{self.until * self.dt_ns * 1e-9:.3f}")]


def _exit(node: Node, _stop: StopRequest) -> int:
    assert isinstance(node, RoadNode)
    node._report()  # the final count, for the recorder
    return 0


def main(args: list[str] | None = None) -> None:
    """The road node's process: ``ros2 run iwm_road road_node``.

    Parameters
    ----------
    args : list of str, optional
        The arguments (default: ``sys.argv``), ``--ros-args`` and what follows included.
    """
    run_node(RoadNode, "road_node", args, config_errors=(ConfigError,), on_exit=_exit,
             help_text=lambda: help_text("road_node", SUMMARY, PARAMETERS),
             parameter_types=parameter_types_of_node, node_name="iwm_road")
