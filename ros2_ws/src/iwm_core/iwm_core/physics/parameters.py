"""IWM-suspension parameter sets (paper Table 1), YAML loading and flat overrides."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, fields, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

from iwm_core.errors import ConfigError
from iwm_core.yaml_files import CONFIG_DIR, load_yaml

__all__ = [
    "CONFIG_DIR",
    "DvaParameters",
    "SuspensionParameters",
    "TraditionalParameters",
    "apply_overrides",
    "default_parameters",
    "read_annotated_yaml",
    "read_flat_overrides",
]



def _require_positive(obj: object) -> None:
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ConfigError(f"{f.name} = {value!r}: must be a finite number > 0")


@dataclass(frozen=True)
class TraditionalParameters:
    """Eq. 19, 3 DOF: body, stator+axle, rotor+tyre. kg, N/m, N s/m."""

    m_b: float
    k_s: float
    c_s: float
    m_sa: float
    k_sa: float
    m_wa: float
    k_t: float

    def __post_init__(self) -> None:
        _require_positive(self)


@dataclass(frozen=True)
class DvaParameters:
    """Eq. 20, 5 DOF: body, rotor, stator, axle, wheel. kg, N/m, N s/m."""

    m_b: float
    k_s: float
    c_s: float
    m_r: float
    k_b: float
    m_s: float
    k_d: float
    c_d: float
    m_k1: float
    k_sa: float
    m_w1: float
    k_t: float

    def __post_init__(self) -> None:
        _require_positive(self)


SuspensionParameters = TraditionalParameters | DvaParameters


def _load_yaml(path: Path) -> Any:
    return load_yaml(path, "parameter file")


@lru_cache(maxsize=32)
def _annotated_document(path: str, _mtime_ns: int, _size: int) -> Any:
    # a study builds thousands of runs from the same shipped files: read each once (keyed by
    # its mtime and size, so an edited file is read again)
    return _load_yaml(Path(path))


def read_annotated_yaml(path: Path, section: str) -> dict[str, Any]:
    """Values of one section of a shipped file whose entries are ``{value, unit, source}``.

    Parameters
    ----------
    path : Path
        The YAML file (read with the strict loader).
    section : str
        The top-level key.

    Returns
    -------
    dict of str to Any
        Each entry's ``value`` (a bare entry as it is); ConfigError names a missing section.
    """
    try:
        stat = Path(path).stat()
    except OSError:
        data = _load_yaml(path)  # says what is wrong with the path
    else:
        data = _annotated_document(str(path), stat.st_mtime_ns, stat.st_size)
    if not isinstance(data, dict) or not isinstance(data.get(section), dict):
        raise ConfigError(f"{path}: section '{section}' is missing")
    return {key: copy.deepcopy(entry["value"] if isinstance(entry, dict) else entry)
            for key, entry in data[section].items()}


def read_flat_overrides(path: Path) -> dict[str, float]:
    """A flat ``symbol: number`` YAML file, as written by ``optimize`` and read by ``--params``.

    Parameters
    ----------
    path : Path
        The file.

    Returns
    -------
    dict of str to float
        The values by symbol (SI); ConfigError names a non-number or a bad file, and an empty
        one (a design file that changes nothing is a mistake more often than a wish: the
        defaults need no file).
    """
    data = _load_yaml(path)
    if data is None or data == {}:
        raise ConfigError(f"parameter file {path}: holds no overrides (empty); give symbol: number lines, "
                          "or no file for the defaults")
    if not isinstance(data, dict):
        raise ConfigError(f"parameter file {path}: must be a flat mapping of symbol: number")
    overrides: dict[str, float] = {}
    for key, value in data.items():
        if isinstance(value, str):
            # PyYAML reads 1.0e30 (no exponent sign, YAML 1.1) as a string: accept the number
            try:
                value = float(value)
            except ValueError:
                raise ConfigError(f"{key} = {value!r} in {path}: must be a number") from None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key} = {value!r} in {path}: must be a number")
        if not math.isfinite(value):
            raise ConfigError(f"{key} = {value!r} in {path}: must be finite")
        overrides[str(key)] = float(value)
    return overrides


def default_parameters(model: str) -> SuspensionParameters:
    """The paper's Table 1 parameter set of a model.

    Parameters
    ----------
    model : {"traditional", "dva"}
        The 3-DOF or the 5-DOF model.

    Returns
    -------
    SuspensionParameters
        TraditionalParameters or DvaParameters (SI).
    """
    if model not in ("traditional", "dva"):
        raise ConfigError(f"model = {model!r}: must be one of traditional, dva")
    path = CONFIG_DIR / "suspension.yaml"
    try:
        stat = path.stat()
    except OSError:
        return _parameter_set.__wrapped__(model, -1, -1)  # reading it says what is wrong with the path
    return _parameter_set(model, stat.st_mtime_ns, stat.st_size)


@lru_cache(maxsize=8)
def _parameter_set(model: str, _mtime_ns: int, _size: int) -> SuspensionParameters:
    # a study asks for it twice per run (400 runs: 47 ms of YAML copies and checks); the set is
    # frozen, so one instance is shared, and an edited file (mtime, size) is read again
    cls: type[SuspensionParameters] = TraditionalParameters if model == "traditional" else DvaParameters
    values = read_annotated_yaml(CONFIG_DIR / "suspension.yaml", model)
    return cls(**{f.name: float(values[f.name]) for f in fields(cls)})


def apply_overrides(params: SuspensionParameters, overrides: dict[str, float]
                    ) -> SuspensionParameters:
    """A copy of a parameter set with some symbols replaced.

    Parameters
    ----------
    params : SuspensionParameters
        The set to start from.
    overrides : dict of str to float
        New values by symbol (SI); an unknown symbol is refused, naming the allowed ones.

    Returns
    -------
    SuspensionParameters
        The new set, validated by its class (ConfigError names a bad value).
    """
    names = [f.name for f in fields(params)]
    unknown = sorted(set(overrides) - set(names))
    if unknown:
        raise ConfigError(f"unknown parameter {unknown[0]!r}: allowed are {', '.join(names)}")
    return replace(params, **overrides)  # type: ignore[arg-type]
