"""The paper's optimal-matching problem (sec. 3.1, eqs. 21-24) over k_s, c_s, k_d, c_d.

Objective, per road r in {B, C, D}:
``J_r = w1 SMA/SMA0_r + w2 TD/TD0_r + w3 MGD/MGD0_r`` and ``S = sum_r lambda_r J_r``,
with w = (0.5, 0.3, 0.2) and lambda = 1/3 each (paper sec. 3.3). Normalisation (the paper
is silent, and its raw sum of m/s^2 and m is ~99.7 % acceleration): each RMS is divided
by the Table 1 design's RMS on the same road, so J_r = 1 for the un-optimised design and
every term is a relative change weighted as the paper intends.

Constraint: sigma(SD) / f_sd <= 1/3 on every road, enforced by the feasibility rule of the
optimiser (violation = max over roads of rms(SD)/f_sd - 1/3, when positive).

Evaluators, both batched over a whole population:
- ``spectral``: the exact stationary RMS of the linear model with the radial force as its
  mean negative stiffness (fast, no sampling scatter). For a linear model the roads
  differ only by a level factor, which the normalisation cancels: J_B = J_C = J_D.
- ``time``: the paper's 30 s drive (10 s each on B, C, D, fixed seed) through the
  nonlinear plant, one batch per generation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from iwm_core.errors import ConfigError
from iwm_core.physics.parameters import DvaParameters
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import DriveSegment, class_psd_level, drive_profile
from iwm_core.physics.spectral import stationary_rms
from iwm_core.physics.srm import SrmParameters
from iwm_core.sim.simulation import Segment, run_batch, segments_for

__all__ = ["DEFAULT_LOWER", "DEFAULT_UPPER", "VARIABLES", "Evaluation", "MatchingProblem"]

Array = NDArray[np.float64]
VARIABLES = ("k_s", "c_s", "k_d", "c_d")
# Search box (assumed). Springs from static sag under gravity: k_s in [14, 36] kN/m keeps
# the body's sag m_b g / k_s within 95-245 mm; k_d in [22, 90] kN/m keeps the motor's
# (m_r + m_s) g / k_d within 5-20 mm of absorber travel. Dampers: a usual passenger-car
# range for c_s, and the same span for the absorber.
DEFAULT_LOWER = np.array([14_000.0, 800.0, 22_000.0, 500.0])
DEFAULT_UPPER = np.array([36_000.0, 4_000.0, 90_000.0, 4_000.0])
EVALUATORS = ("spectral", "time")


@dataclass(frozen=True)
class Evaluation:
    objective: Array  # (B,) S
    violation: Array  # (B,) >= 0
    rms: Array  # (B, roads, 4) SMA, TD, SD, MGD


@dataclass(frozen=True)
class MatchingProblem:
    base: DvaParameters
    srm: SrmParameters | None
    speed: float  # m/s
    stroke_limit: float  # f_sd (m)
    evaluator: str = "spectral"
    roads: tuple[str, ...] = ("B", "C", "D")
    road_weights: tuple[float, ...] = (1 / 3, 1 / 3, 1 / 3)  # lambda
    weights: tuple[float, float, float] = (0.5, 0.3, 0.2)  # w on SMA, TD, MGD
    segment_duration: float = 10.0  # s per road (time evaluator)
    seed: int = 1  # road seed (time evaluator)
    lower: Array = field(default_factory=lambda: DEFAULT_LOWER.copy())
    upper: Array = field(default_factory=lambda: DEFAULT_UPPER.copy())
    # the time evaluator's runner of candidate batches (a Dask engine's, say); None: run_batch here
    batches: Callable[[PlantConfig, list[DvaParameters], Array, float, tuple[Segment, ...]], Array] | None = \
        field(default=None, compare=False, repr=False)
    baseline: Array = field(init=False, repr=False)  # (roads, 4) RMS of the base design

    def __post_init__(self) -> None:
        if self.evaluator not in EVALUATORS:
            raise ConfigError(f"evaluator = {self.evaluator!r}: must be one of {', '.join(EVALUATORS)}")
        if len(self.road_weights) != len(self.roads) or abs(sum(self.road_weights) - 1) > 1e-9:
            raise ConfigError("road_weights: one per road, summing to 1")
        if abs(sum(self.weights) - 1) > 1e-9 or min(self.weights) < 0:
            raise ConfigError("weights: three non-negative numbers summing to 1")
        if not np.isfinite(self.stroke_limit) or self.stroke_limit <= 0:
            raise ConfigError(f"stroke_limit = {self.stroke_limit!r}: must be > 0 m")
        # the normalisation of J: the base design's RMS on each road, same evaluator
        object.__setattr__(self, "baseline", self.raw_rms(np.array([self.x_of(self.base)]))[0])

    @staticmethod
    def x_of(params: DvaParameters) -> Array:
        return np.array([getattr(params, v) for v in VARIABLES])

    def params_of(self, x: Array) -> DvaParameters:
        """The design of a point of the search.

        Parameters
        ----------
        x : (4,) ndarray
            The matched variables (``VARIABLES``: SI).

        Returns
        -------
        DvaParameters
            The base design with those replaced.
        """
        return replace(self.base, **dict(zip(VARIABLES, map(float, x))))

    def raw_rms(self, x: Array) -> Array:
        """RMS of the candidates on each of the problem's roads.

        Parameters
        ----------
        x : (B, 4) ndarray
            Candidates (``VARIABLES``).

        Returns
        -------
        (B, roads, 4) ndarray
            RMS of SMA (m/s^2), TD, SD, MGD (m), by the spectral or the time-domain evaluator.
        """
        candidates = [self.params_of(row) for row in np.atleast_2d(x)]
        if self.evaluator == "spectral":
            ref = self.roads[0]
            unit = stationary_rms(candidates, self.srm, self.speed, ref)
            scale = np.sqrt([class_psd_level(r) / class_psd_level(ref) for r in self.roads])
            return unit[:, None, :] * scale[None, :, None]
        config, road, segs = self._drive
        duration = self.segment_duration * len(self.roads)
        if self.batches is not None:
            return self.batches(config, candidates, road, duration, segs)
        return run_batch(config, candidates, road, duration=duration, segments=segs).segment_rms

    @cached_property
    def _drive(self) -> tuple[PlantConfig, Array, tuple[Segment, ...]]:
        """The time evaluator's plant, road samples and segments: the same every generation."""
        drive = tuple(DriveSegment(r, self.segment_duration) for r in self.roads)
        config = PlantConfig(self.base, self.srm, self.speed)
        n_steps = int(round(self.segment_duration * len(drive) / config.dt))
        road = drive_profile(drive, self.speed, seed=self.seed).sample(self.speed, config.dt, n_steps)
        return config, road, segments_for(drive, config.dt)

    def evaluate(self, x: Array) -> Evaluation:
        """The matching objective S (sec. 3.1, eqs. 21-24) and the stroke constraint of candidates.

        Parameters
        ----------
        x : (B, 4) ndarray
            The candidates, as ``raw_rms`` takes them, scored against the base design.

        Returns
        -------
        Evaluation
            Objective S (1 = the base design; inf for a failed run), violation of
            3 rms(SD) <= stroke (0 = met) and the RMS (B, roads, 4).
        """
        rms = self.raw_rms(x)
        rel = rms / self.baseline[None]
        w1, w2, w3 = self.weights
        per_road = w1 * rel[..., 0] + w2 * rel[..., 1] + w3 * rel[..., 3]  # (B, roads)
        objective = per_road @ np.asarray(self.road_weights)
        ratio = np.max(rms[..., 2], axis=1) / self.stroke_limit
        violation = np.maximum(ratio - 1 / 3, 0.0)
        bad = ~np.isfinite(objective)
        objective[bad], violation[bad] = np.inf, np.inf
        return Evaluation(objective, violation, rms)

    def __call__(self, x: Array) -> tuple[Array, Array]:
        e = self.evaluate(x)
        return e.objective, e.violation

