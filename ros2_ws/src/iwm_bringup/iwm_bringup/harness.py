"""The node graph in one process, for a user's own tests: road, plant, controller (and a
recorder) on a private rclpy context, spun by the plant's own loop.

    from iwm_bringup.harness import InProcessGraph

    def test_my_gains_in_the_graph(tmp_path):
        with InProcessGraph(duration=1.0, controller="hybrid", controller_params={"c_sky1": 3000.0},
                            record=tmp_path / "run") as graph:
            result = graph.run()
        assert result.finished and result.failure is None
        assert result.rms.MGD < graph.offline_rms("passive").MGD

The nodes are the installed ones, built from the same parameters a user passes with
``--ros-args -p``, so a test exercises what ``ros2 run`` starts; a private context keeps the
test's graph apart from the process's other contexts (rclpy's own tests do this). Lockstep
(the default) is deterministic and equals the offline run (``offline_rms``) to 1e-9; realtime
runs on the steady clock in this process, so its timing measures one process doing the work
of four. The environment (discovery range, domain) is the caller's: a pytest process that
runs graphs beside other ROS traffic sets ``ROS_DOMAIN_ID`` of its own first
(``iwm_runtime.environment.graph_environment``).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import TracebackType
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from iwm_bag.recorder_node import RecorderNode
from iwm_controller.controller_node import ControllerNode
from iwm_core.control.gains import default_gains_file, load_gains, make_control
from iwm_core.errors import ConfigError
from iwm_core.physics.metrics import PerformanceRms
from iwm_core.physics.preview_sensor import PreviewSensor
from iwm_core.physics.roads import DriveSegment, drive_profile
from iwm_core.sim.scenario import ROADS, Scenario, for_law, node_plant_config
from iwm_core.sim.simulation import run
from iwm_plant.loop import spin_plant
from iwm_plant.plant_node import PlantNode
from iwm_road.road_node import RoadNode

__all__ = ["GraphResult", "InProcessGraph"]

SENSOR_M = 15.0  # m the road node senses ahead for the preview law (its 0.5 s is 8.3 m at 60 km/h)


@dataclass(frozen=True)
class GraphResult:
    """What a run of the graph gave, from the plant's own counters."""

    finished: bool  # the plant ran its duration
    failure: str | None  # why the physics stopped (the air gap closed ...), else None
    lost: str | None  # an input lost (road, controller, recording), else None
    rms: PerformanceRms | None  # SMA (m/s^2), TD, SD, MGD (m) over the run; None before any step
    steps: int
    fresh_fraction: float  # of steps, the command applied answered the state one step before
    failsafe_steps: int
    real_time_factor: float  # sim time over wall time (lockstep: as fast as it goes)
    command_ages: dict[int, int] = field(default_factory=dict)  # age (steps) -> steps applied at it
    bag: Path | None = None  # the recorded bag folder, when ``record`` was given
    outputs: dict[str, float] = field(default_factory=dict)  # RMS of every output by name (a full car's 20)


def _parameters(values: Mapping[str, Any]) -> list[Parameter]:
    return [Parameter(name, value=value) for name, value in values.items()]


class InProcessGraph:
    """Road, plant, controller (and a recorder) on a private context; a context manager.

    Parameters
    ----------
    duration : float, default 1.0
        Seconds of sim time (road length and plant duration), in (0, 3600].
    mode : {"lockstep", "realtime"}, default "lockstep"
    controller : str or None, default "hybrid"
        The controller node's law; None runs without a controller (the plant's fail-safe
        passive dampers, realtime only).
    road : str, default "C"
        ISO 8608 class of the road (one segment of ``duration``), or "drive": the paper's B, C, D
        drive, each segment a third of ``duration``.
    seed : int, default 1
        The road's seed.
    design : {"table1", "table3"}, default "table3"
        The passive design of plant and controller (the main job's: the paper's Table 3).
    model : {"dva", "traditional", "full_car"}, default "dva"
        The plant's model, for every node (full_car: the whole vehicle, its road's four wheels).
    plant_params, controller_params, road_params, recorder_params : mapping, optional
        More ``-p`` parameters of each node (their names and ranges as ``--help`` prints; the
        recorder's, e.g. ``foxglove`` for the live view, with ``record``).
    record : Path, optional
        A bag folder to record into (the recorder node); the plant then waits for it.
    """

    def __init__(self, duration: float = 1.0, *, mode: str = "lockstep", controller: str | None = "hybrid",
                 road: str = "C", seed: int = 1, design: str = "table3", model: str = "dva",
                 plant_params: Mapping[str, Any] | None = None, controller_params: Mapping[str, Any] | None = None,
                 road_params: Mapping[str, Any] | None = None, record: Path | None = None,
                 recorder_params: Mapping[str, Any] | None = None) -> None:
        if not 0.0 < duration <= 3600.0:
            raise ConfigError(f"duration = {duration!r} s: must be in (0, 3600]")
        if road not in ROADS:
            raise ConfigError(f"road = {road!r}: must be one of {', '.join(ROADS)}")
        if mode not in ("lockstep", "realtime"):
            raise ConfigError(f"mode = {mode!r}: must be lockstep or realtime")
        if controller is None and mode == "lockstep":
            raise ConfigError("controller = None: lockstep steps on the controller's answers; give a law, or "
                              "mode='realtime'")
        self.duration, self.mode, self.controller, self.road, self.seed = duration, mode, controller, road, seed
        self.design, self.record, self.model = design, record, model
        self.plant_params = dict(plant_params or {})
        self.controller_params = dict(controller_params or {})
        self.road_params = dict(road_params or {})
        self.recorder_params = dict(recorder_params or {})
        if controller == "preview":  # the law's look-ahead sensor: the road node's
            self.road_params.setdefault("preview_m", SENSOR_M)
        self.context: Context | None = None
        self.executor: Executor | None = None
        self.nodes: list[Node] = []
        self.plant: PlantNode | None = None
        self.controller_node: ControllerNode | None = None
        self.recorder: RecorderNode | None = None

    # -- the graph's life ------------------------------------------------------------------
    def __enter__(self) -> InProcessGraph:
        self.context = Context()
        rclpy.init(context=self.context)
        try:
            self._make_nodes(self.context)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _make_nodes(self, context: Context) -> None:
        self.executor = EventsExecutor(context=context)
        self._add(RoadNode(context=context, parameter_overrides=_parameters(
            {"road": self.road, "duration": self._segment_duration(), "seed": self.seed, "model": self.model,
             **self.road_params})))
        plant = {"duration": self._run_duration(), "mode": self.mode, "design": self.design, "model": self.model,
                 **({"wait_controller": False} if self.controller is None else {}),
                 **({"wait_subscribers": 1} if self.record is not None else {}), **self.plant_params}
        self.plant = PlantNode(context=context, parameter_overrides=_parameters(plant))
        self._add(self.plant)
        if self.controller is not None:
            self.controller_node = ControllerNode(context=context, parameter_overrides=_parameters(
                {"controller": self.controller, "design": self.design, "model": self.model,
                 **self.controller_params}))
            self._add(self.controller_node)
        if self.record is not None:
            self.recorder = RecorderNode(context=context, parameter_overrides=_parameters(
                {"output": str(self.record), "flush_period": 0.05, **self.recorder_params}))
            self._add(self.recorder)

    def _add(self, node: Node) -> None:
        assert self.executor is not None
        self.nodes.append(node)
        self.executor.add_node(node)

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self.recorder is not None:
            self.recorder.close()  # the bag whole whatever happened (idempotent)
        for node in self.nodes:
            node.destroy_node()
        self.nodes = []
        if self.executor is not None:
            self.executor.shutdown()
            self.executor = None
        if self.context is not None:
            rclpy.try_shutdown(context=self.context)
            self.context = None

    def _segment_duration(self) -> float:
        """The road node's ``duration``: of each segment (a third of the drive's)."""
        return self.duration / 3 if self.road == "drive" else self.duration

    def _run_duration(self) -> float:
        """The plant's ``duration``: the road's, each segment a whole number of steps (s)."""
        return sum(segment.duration for segment in self._segments())

    def _segments(self) -> tuple[DriveSegment, ...]:
        """The road offline: the road node's segments."""
        return Scenario(road=self.road, duration=self._segment_duration()).drive()

    # -- running -------------------------------------------------------------------------
    def run(self, timeout: float = 120.0) -> GraphResult:
        """Spin the graph until the plant has run its duration (or ``timeout`` s of wall time).

        Parameters
        ----------
        timeout : float, optional
            Seconds of wall time to wait at most (s).

        Returns
        -------
        GraphResult
            The plant's figures; ``finished`` False when the timeout came first.
        """
        if self.executor is None or self.plant is None:
            raise RuntimeError("InProcessGraph.run: use it inside its `with` block")
        end = time.monotonic() + timeout
        spin_plant(self.executor, self.plant, stop=lambda: time.monotonic() > end)
        if self.recorder is not None:  # what is in flight, then the bag finished
            self.recorder.drain(self.executor)
            self.recorder.close()
        plant = self.plant
        total = plant.timing.close()
        outputs = dict(zip(plant.output_names(), plant.rms.values().tolist())) if plant.rms.count else {}
        return GraphResult(finished=plant.finished and plant.failed is None and plant.lost is None,
                           failure=plant.failed, lost=plant.lost,
                           rms=plant.rms.value() if plant.rms.count else None, steps=total.steps,
                           fresh_fraction=total.fresh_fraction, failsafe_steps=total.failsafe_steps,
                           real_time_factor=total.real_time_factor, command_ages=dict(plant.timing.age_counts()),
                           bag=self.record, outputs=outputs)

    def offline_rms(self, controller: str | None = None) -> PerformanceRms:
        """The same run offline (the batch kernel, no ROS): this graph's road, design and law
        (or ``controller``), with the law's shipped gains and the road node's sensor.

        Parameters
        ----------
        controller : str, optional
            A law's name (default: this graph's).
        """
        law = controller or self.controller or "passive"
        speed_kmh = float(self.plant_params.get("speed_kmh", 60.0))
        if self.model == "full_car":
            return PerformanceRms.from_array(self.offline_outputs(law)[:4])
        config = node_plant_config("dva", "", speed_kmh, True, design=self.design)
        config = for_law(config, law)
        road = drive_profile(self._segments(), config.speed, seed=self.seed)
        sensor = PreviewSensor(float(self.road_params.get("preview_m", SENSOR_M)),
                               int(self.road_params.get("preview_spacing", 1)),
                               float(self.road_params.get("preview_noise_m", 0.0)),
                               float(self.road_params.get("preview_offset_m", 0.0)), seed=0)
        control = make_control(law, load_gains(default_gains_file(law)), config,
                               sensor=sensor if law == "preview" else None)
        return run(config, road, duration=self._run_duration(), control=control).overall

    def offline_outputs(self, controller: str | None = None) -> Any:
        """The RMS of every output of the same run offline, in the plant's output order (a full
        car's ``car_output_names``: its corner fl's four first).

        Parameters
        ----------
        controller : str, optional
            A law's name (default: this graph's).
        """
        law = controller or self.controller or "passive"
        speed_kmh = float(self.plant_params.get("speed_kmh", 60.0))
        if self.model != "full_car":
            return self.offline_rms(law).as_array()
        from iwm_core.physics.tracks import drive_tracks
        from iwm_core.sim.car_scenario import node_car_config
        from iwm_core.sim.car_simulation import run_car

        car = node_car_config("", speed_kmh, True, design=self.design,
                              actuation="force" if law == "hybrid-ideal" else "semi-active")
        corner = for_law(car.corners[0], "hybrid" if law == "modal-skyhook" else law)
        car = replace(car, corners=(corner, corner, corner, corner))
        g = car.geometry
        tracks = drive_tracks(self._segments(), car.speed, seed=self.seed, track=g.track,
                              wheelbase=g.wheelbase)
        gains = load_gains(default_gains_file("hybrid" if law == "modal-skyhook" else law)).vector()
        return run_car(car, tracks, self._run_duration(), law=law, gains=gains if law != "passive" else ()).overall
