"""Stroke and air-gap limits of the 3-sigma constraints (sec. 3.1, eq. 36)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from iwm_core.errors import ConfigError
from iwm_core.physics.parameters import CONFIG_DIR, read_annotated_yaml
from iwm_core.yaml_files import load_yaml

if TYPE_CHECKING:
    from iwm_core.physics.plant import DamperLimits

__all__ = ["Limits", "load_damper_limits", "load_limits"]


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
        """Whether a suspension-deflection RMS keeps 3 sigma within the stroke.

        Parameters
        ----------
        sd_rms : float
            RMS of the suspension deflection (m).

        Returns
        -------
        bool
            ``3 sd_rms <= stroke_limit`` (Gaussian: 99.7 % of the time within it).
        """
        return 3.0 * sd_rms <= self.stroke_limit

    def gap_ok(self, mgd_rms: float) -> bool:
        """Whether a magnetic-gap-deformation RMS keeps 3 sigma within the gap margin.

        Parameters
        ----------
        mgd_rms : float
            RMS of the magnetic gap deformation (m).

        Returns
        -------
        bool
            ``3 mgd_rms <= gap_limit``.
        """
        return 3.0 * mgd_rms <= self.gap_limit


def load_limits(path: Path | None = None, overrides: dict[str, float] | None = None) -> Limits:
    """The design constraints (stroke, air-gap margin) from ``limits.yaml``.

    Parameters
    ----------
    path : Path, optional
        A limits file; default the shipped ``config/limits.yaml``.
    overrides : dict of str to float, optional
        Values replacing the file's, by key (m).

    Returns
    -------
    Limits
        The constraints (m), each checked by ``Limits`` (ConfigError names a bad one).
    """
    values = read_annotated_yaml(path or CONFIG_DIR / "limits.yaml", "limits")
    values.update(overrides or {})
    return Limits(float(values["stroke_limit"]), float(values["gap_limit"]))


def load_damper_limits(damper_names: tuple[str, ...], path: Path | None = None) -> DamperLimits:
    """Coefficient ranges and force limits of the named dampers, from ``dampers.yaml``.

    Parameters
    ----------
    damper_names : tuple of str
        The model's dampers (``LumpedModel.damper_names``).
    path : Path, optional
        A dampers file; default the shipped ``config/dampers.yaml``.

    Returns
    -------
    DamperLimits
        c_min, c_max (N s/m) and f_max (N) per damper, in ``damper_names``' order.
    """
    from iwm_core.physics.plant import DamperLimits as _DamperLimits

    file = path or CONFIG_DIR / "dampers.yaml"
    document = load_yaml(file, "damper file")
    data = document.get("dampers") if isinstance(document, dict) else None
    if not isinstance(data, dict):
        raise ConfigError(f"damper file {file}: section 'dampers' is missing")
    rows = []
    for name in damper_names:
        if name not in data:
            raise ConfigError(f"damper {name!r} missing from {file}")
        try:
            entry = {k: float(v["value"]) for k, v in data[name].items()}
        except (TypeError, KeyError, ValueError):
            raise ConfigError(f"damper file {file}: {name} needs c_min, c_max, f_max as {{value: number}}") from None
        if set(entry) != {"c_min", "c_max", "f_max"}:
            raise ConfigError(f"damper file {file}: {name} needs exactly c_min, c_max, f_max")
        if not 0 <= entry["c_min"] < entry["c_max"] or entry["f_max"] <= 0:
            raise ConfigError(f"damper {name}: need 0 <= c_min < c_max and f_max > 0")
        rows.append(entry)
    return _DamperLimits(tuple(r["c_min"] for r in rows), tuple(r["c_max"] for r in rows),
                         tuple(r["f_max"] for r in rows))
