"""Stroke and air-gap limits of the 3-sigma constraints (sec. 3.1, eq. 36)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from .errors import ConfigError
from .parameters import CONFIG_DIR, read_annotated_yaml

__all__ = ["Limits", "load_limits"]


@dataclass(frozen=True)
class Limits:
    stroke_limit: float  # m: 3 rms(SD) must not exceed it
    gap_limit: float  # m: 3 rms(MGD) must not exceed it

    def __post_init__(self) -> None:
        for name in ("stroke_limit", "gap_limit"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise ConfigError(f"{name} = {value!r}: must be a finite number > 0 m")

    def stroke_ok(self, sd_rms: float) -> bool:
        return 3.0 * sd_rms <= self.stroke_limit

    def gap_ok(self, mgd_rms: float) -> bool:
        return 3.0 * mgd_rms <= self.gap_limit


def load_limits(path: Path | None = None, overrides: dict[str, float] | None = None) -> Limits:
    values = read_annotated_yaml(path or CONFIG_DIR / "limits.yaml", "limits")
    values.update(overrides or {})
    return Limits(float(values["stroke_limit"]), float(values["gap_limit"]))
