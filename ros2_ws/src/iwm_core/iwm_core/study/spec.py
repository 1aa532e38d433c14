"""A study spec (YAML) turned into validated runs, grouped into kernel batches.

Keys are named as in ``simulate --json``'s output; each is a value or a list, and the study
is their product::

    model: dva                     # traditional | dva | full_car (four dva corners, study.car_runs)
    road: [B, C, D]                # A..H | drive (the paper's B, C, D)
    speed_kmh: [40.0, 60.0, 80.0]  # (0, 250]
    seed: {count: 8}               # a seed, a list, or {count: N[, first: S]}: S, S+1, ...
    duration: 10.0                 # s (for drive: per segment)
    params: [null, paper_table3.yaml, {k_s: 23192.0}]   # the default design (Table 3; traditional: Table 1),
                                                        # a design file, overrides on the default design
    controller: [passive, hybrid]  # the laws of simulate --controller (full_car: the car's; hybrid-ideal: the car only)
    gains: null                    # the law's shipped gains (as simulate's), a gains file, or {c_sky1: 1500.0, ...}

Files are relative to the spec's folder. Every entry is checked before any work: a bad one
is one line naming the key and what is allowed. Runs that share a model, a motor and a
length form one batch through the kernel (roads, speeds, seeds, laws, gains and designs vary
within it; ``runs.batches`` cuts it to bound its memory and to feed every worker), each run
as ``simulate`` would run it (passive: no damper ranges; semi-active: those of dampers.yaml).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

from iwm_core.control.car_modal import CAR_LAWS
from iwm_core.control.gains import ControllerGains, default_gains_file, load_gains
from iwm_core.control.law_ids import FORCE_LAWS, GAIN_NAMES, LAW_IDS
from iwm_core.errors import ConfigError
from iwm_core.physics.car import CarGeometry
from iwm_core.physics.parameters import read_flat_overrides
from iwm_core.sim.car_scenario import split_car_keys
from iwm_core.sim.scenario import FULL_CAR, MAX_SPEED_KMH, NODE_MODELS, ROADS, Scenario, check_size, split_overrides
from iwm_core.yaml_files import load_yaml

__all__ = ["KEYS", "Case", "Group", "StudySpec", "load_spec", "parse_spec"]

KEYS = ("model", "road", "speed_kmh", "seed", "duration", "params", "controller", "gains")
DEFAULTS: dict[str, Any] = {"model": "dva", "road": "drive", "speed_kmh": 60.0, "seed": 1, "duration": 10.0,
                            "params": None, "controller": "passive", "gains": None}
MAX_RUNS = 100_000
FORCE_LAW_NAMES = tuple(name for name, law_id in LAW_IDS.items() if law_id in FORCE_LAWS)
MAX_SEEDS = 10_000


@dataclass(frozen=True)
class Choice:
    """A design or a gains set: its label in the results, and its values."""

    label: str  # "" for the default (Table 1 / the shipped gains)
    values: tuple[tuple[str, float], ...]


@lru_cache(maxsize=64)
def _gains_of(values: tuple[tuple[str, float], ...], law: str) -> ControllerGains:
    # a study's thousands of runs share a few gains sets: the gains file read once per set; the
    # shipped set is the law's own, as simulate's (hybrid-ideal: gains_hybrid_ideal.yaml)
    shipped = load_gains(default_gains_file(law))
    return replace(shipped, **dict(values)) if values else shipped  # type: ignore[arg-type]


@dataclass(frozen=True)
class Case:
    """One run of the study, by its inputs."""

    model: str
    road: str
    speed_kmh: float
    seed: int
    duration: float
    params: Choice
    controller: str
    gains: Choice

    @property
    def semi_active(self) -> bool:
        return self.controller != "passive"

    def scenario(self) -> Scenario:
        return Scenario(model=self.model, road=self.road, speed_kmh=self.speed_kmh, duration=self.duration,
                        seed=self.seed)

    def controller_gains(self) -> ControllerGains:
        return _gains_of(self.gains.values, self.controller)

    def inputs(self) -> dict[str, Any]:
        """The run's inputs under the spec's names, as the results table has them."""
        return {"model": self.model, "road": self.road, "speed_kmh": self.speed_kmh, "seed": self.seed,
                "duration": self.duration, "params": self.params.label, "controller": self.controller,
                "gains": self.gains.label}


@dataclass(frozen=True)
class Group:
    """Runs that share a model, a motor and a length: one kernel batch."""

    index: int
    cases: tuple[Case, ...]


@dataclass(frozen=True)
class StudySpec:
    values: Mapping[str, tuple[Any, ...]]  # per key, the validated values
    cases: tuple[Case, ...]

    def groups(self) -> tuple[Group, ...]:
        by_key: dict[tuple[Any, ...], list[Case]] = {}
        for case in self.cases:
            corner_model, values = ("dva", split_car_keys(dict(case.params.values))[0]) if case.model == FULL_CAR \
                else (case.model, dict(case.params.values))
            srm_keys = tuple(sorted(split_overrides(corner_model, values)[1].items()))
            # one model, motor and run length (and the drive's segments) per batch: roads,
            # speeds, seeds, laws, gains and designs vary within it
            key = (case.model, case.road == "drive", case.duration, srm_keys)
            by_key.setdefault(key, []).append(case)
        return tuple(Group(i, tuple(cases)) for i, cases in enumerate(by_key.values()))


def _as_list(spec: Mapping[str, Any], key: str) -> list[Any]:
    value = spec.get(key, DEFAULTS[key])
    items = list(value) if isinstance(value, list) else [value]
    if not items:
        raise ConfigError(f"spec: {key} is an empty list; give a value or a list of values")
    return items


def _number(key: str, value: Any, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not low < value <= high:
        raise ConfigError(f"spec: {key} = {value!r}: must be a number in ({low:g}, {high:g}]")
    return float(value)


def _seeds(value: Any) -> list[int]:
    if isinstance(value, dict):
        if set(value) - {"count", "first"} or "count" not in value:
            raise ConfigError(f"spec: seed = {value!r}: a count is {{count: N}} or {{count: N, first: S}}")
        count, first = value["count"], value.get("first", 1)
        if not isinstance(count, int) or isinstance(count, bool) or not 1 <= count <= MAX_SEEDS:
            raise ConfigError(f"spec: seed count = {count!r}: must be an integer in [1, {MAX_SEEDS}]")
        if not isinstance(first, int) or isinstance(first, bool) or first < 0:
            raise ConfigError(f"spec: seed first = {first!r}: must be an integer >= 0")
        return list(range(first, first + count))
    items = value if isinstance(value, list) else [value]
    for s in items:
        if not isinstance(s, int) or isinstance(s, bool) or s < 0:
            raise ConfigError(f"spec: seed = {s!r}: must be an integer >= 0, a list of them, or {{count: N}}")
    if not items:
        raise ConfigError("spec: seed is an empty list")
    return list(items)


def _design(value: Any, base: Path, model: str) -> Choice:
    if value is None:
        return Choice("", ())
    if isinstance(value, str):
        path = (base / value) if not Path(value).is_absolute() else Path(value)
        overrides = read_flat_overrides(path)
        label = value
    elif isinstance(value, dict):
        overrides = {}
        for k, v in value.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"spec: params {k} = {v!r}: must be a finite number")
            overrides[str(k)] = float(v)
        label = ",".join(f"{k}={v:g}" for k, v in overrides.items())
    else:
        raise ConfigError(f"spec: params = {value!r}: must be null (the default design), a design file or a mapping "
                          "symbol: number")
    if model == FULL_CAR:  # the corners' symbols (dva), the body's car.* keys
        corner, car = split_car_keys(overrides)
        split_overrides("dva", corner)
        CarGeometry.from_mapping(car)
    else:
        split_overrides(model, overrides)  # unknown symbols refused, naming the allowed ones
    return Choice(label, tuple(overrides.items()))


def _gains(value: Any, base: Path) -> Choice:
    if value is None:
        return Choice("", ())
    if isinstance(value, str):
        path = (base / value) if not Path(value).is_absolute() else Path(value)
        gains = load_gains(path)
        return Choice(value, tuple(zip(GAIN_NAMES, gains.vector())))
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(GAIN_NAMES))
        if unknown:
            raise ConfigError(f"spec: gains key {unknown[0]!r}: allowed are {', '.join(GAIN_NAMES)}")
        values = tuple((k, _number(f"gains {k}", v, -1e-300, 1e6)) for k, v in value.items())
        replace(load_gains(), **dict(values))  # type: ignore[arg-type]  # range checks of the gains themselves
        return Choice(",".join(f"{k}={v:g}" for k, v in values), values)
    raise ConfigError(f"spec: gains = {value!r}: must be null (the shipped gains), a gains file or a mapping")


def parse_spec(spec: Any, base: Path = Path(".")) -> StudySpec:
    """Validate a spec mapping (files relative to ``base``) into its runs."""
    if not isinstance(spec, dict):
        raise ConfigError(f"spec: must be a mapping of {', '.join(KEYS)}")
    unknown = sorted(set(spec) - set(KEYS))
    if unknown:
        raise ConfigError(f"spec: unknown key {unknown[0]!r}: allowed are {', '.join(KEYS)}")
    models = _as_list(spec, "model")
    for m in models:
        if m not in NODE_MODELS:
            raise ConfigError(f"spec: model = {m!r}: must be one of {', '.join(NODE_MODELS)}")
    roads = _as_list(spec, "road")
    for r in roads:
        if r not in ROADS:
            raise ConfigError(f"spec: road = {r!r}: must be one of {', '.join(ROADS)}")
    speeds = [_number("speed_kmh", v, 0.0, MAX_SPEED_KMH) for v in _as_list(spec, "speed_kmh")]
    durations = [_number("duration", v, 0.0, 3600.0) for v in _as_list(spec, "duration")]
    seeds = _seeds(spec.get("seed", DEFAULTS["seed"]))
    controllers = _as_list(spec, "controller")
    quarter = [m for m in models if m != FULL_CAR]
    for c in controllers:
        if c not in LAW_IDS and c not in CAR_LAWS:
            laws = dict.fromkeys([*LAW_IDS, *CAR_LAWS])
            raise ConfigError(f"spec: controller = {c!r}: must be one of {', '.join(laws)}")
        if quarter and c in FORCE_LAW_NAMES:  # the quarter car's batch kernel runs semi-active dampers only
            raise ConfigError(f"spec: controller = {c!r}: force actuators; a study runs it for model full_car "
                              f"only (the quarter car's: simulate --controller {c})")
        if quarter and c not in LAW_IDS:
            raise ConfigError(f"spec: controller = {c!r}: a law of the full car only; model {quarter[0]} runs "
                              f"{', '.join(LAW_IDS)}")
        if FULL_CAR in models and c not in CAR_LAWS:
            raise ConfigError(f"spec: controller = {c!r}: the full car runs {', '.join(CAR_LAWS)}")
    gains = [_gains(v, base) for v in _as_list(spec, "gains")]
    designs = {m: [_design(v, base, m) for v in _as_list(spec, "params")] for m in models}
    total = len(models) * len(roads) * len(speeds) * len(seeds) * len(durations) * len(designs[models[0]]) \
        * len(controllers) * len(gains)
    if total > MAX_RUNS:
        raise ConfigError(f"spec: {total} runs, more than {MAX_RUNS}: split the study")
    for road, speed, duration in itertools.product(roads, speeds, durations):
        check_size(Scenario(road=road, speed_kmh=speed, duration=duration))
    cases = []
    for model, road, speed, seed, duration in itertools.product(models, roads, speeds, seeds, durations):
        for design, controller in itertools.product(designs[model], controllers):
            # the gains matter to semi-active laws only: a passive run is not repeated per gains set
            for g in (gains if controller != "passive" else gains[:1]):
                cases.append(Case(model, road, speed, seed, duration, design, controller,
                                  g if controller != "passive" else Choice("", ())))
    values = {"model": tuple(models), "road": tuple(roads), "speed_kmh": tuple(speeds), "seed": tuple(seeds),
              "duration": tuple(durations), "params": tuple(d.label for d in designs[models[0]]),
              "controller": tuple(controllers), "gains": tuple(g.label for g in gains)}
    return StudySpec(values, tuple(cases))


def load_spec(path: Path) -> StudySpec:
    return parse_spec(load_yaml(path, "study spec"), path.parent)
