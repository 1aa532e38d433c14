"""Controller configuration: a gains file to the ``Control`` the integrator and node run.

A gains file is flat YAML: the hybrid family's coefficients (``laws.GAIN_NAMES``, N s/m)
and the clipped-optimal law's LQR weights (``lqr_rho_td``, ``lqr_rho_mgd``, ``lqr_rho_sd``,
``lqr_r``), and the preview law's (``PREVIEW_KEYS``: its weights and its preview time
``preview_s``). ``tune`` writes one; the shipped defaults are ``config/gains.yaml`` (tuned for the
semi-active hybrid law, used by every semi-active law) and ``config/gains_hybrid_ideal.yaml``
(tuned for hybrid-ideal, ``tune --law hybrid-ideal``): ``default_gains_file`` picks a law's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from iwm_core.control.law_ids import CLIPPED_OPTIMAL, GAIN_NAMES, LAW_IDS, PASSIVE, PREVIEW
from iwm_core.control.lqr import LqrWeights, lqr_gains
from iwm_core.control.spec import Control
from iwm_core.errors import ConfigError
from iwm_core.physics.parameters import CONFIG_DIR, read_flat_overrides
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.preview_sensor import PreviewSensor
from iwm_core.physics.spectral import stationary_rms

__all__ = ["DEFAULT_GAINS_FILE", "GAIN_RANGE", "IDEAL_GAINS_FILE", "LQR_KEYS", "PREVIEW_KEYS", "ControllerGains",
           "PreviewWeights", "default_gains_file", "load_gains", "make_control", "preview_control", "tuned_preview"]

DEFAULT_GAINS_FILE = CONFIG_DIR / "gains.yaml"
IDEAL_GAINS_FILE = CONFIG_DIR / "gains_hybrid_ideal.yaml"
LQR_KEYS = ("lqr_rho_td", "lqr_rho_mgd", "lqr_rho_sd", "lqr_r")
PREVIEW_KEYS = ("preview_rho_td", "preview_rho_sd", "preview_rho_mgd", "preview_r", "preview_s")


@dataclass(frozen=True)
class PreviewWeights:
    """The preview law's design: output weights against SMA, effort weight, preview time (s);
    the defaults are config/gains.yaml's (``tune --law preview``)."""

    rho_td: float = 0.1583
    rho_sd: float = 0.1594
    rho_mgd: float = 1.065
    r: float = 2.988
    preview_s: float = 0.5

    def __post_init__(self) -> None:
        for name, value in zip(PREVIEW_KEYS, (self.rho_td, self.rho_sd, self.rho_mgd, self.r)):
            if not (math.isfinite(value) and 0 < value <= 1e6):
                raise ConfigError(f"{name} = {value!r}: must be in (0, 1e6]")
        if not (math.isfinite(self.preview_s) and 0 <= self.preview_s <= 2.0):
            raise ConfigError(f"preview_s = {self.preview_s!r} s: must be in [0, 2] s")


def default_gains_file(law: str) -> Path:
    """The shipped gains a law runs by default.

    Parameters
    ----------
    law : str
        A name of ``LAW_IDS``.

    Returns
    -------
    Path
        hybrid-ideal: its own tuned set (``IDEAL_GAINS_FILE``); every other law the
        semi-active hybrid's (``DEFAULT_GAINS_FILE``).
    """
    return IDEAL_GAINS_FILE if law == "hybrid-ideal" else DEFAULT_GAINS_FILE


PREVIEW_SCHEDULE_FILE = CONFIG_DIR / "preview_weights.yaml"


def tuned_preview(preview_s: float, lag_s: float = 0.0, path: Path | None = None) -> tuple[PreviewWeights, bool]:
    """The preview law's weights tuned for a preview time (and damper lag), where tuned.

    The best weights depend on how far ahead the law sees (tuned at 0.5 s, the law at 0.1 s
    reached 0.54 of Table 5; tuned there, 1.04): ``config/preview_weights.yaml`` keeps each
    ``tune --law preview --preview S [--lag L]`` result.

    Parameters
    ----------
    preview_s, lag_s : float
        The preview time and damper lag (s).
    path : Path, optional
        Default the shipped schedule.

    Returns
    -------
    weights : PreviewWeights
        The tuned set with this preview time and lag, or the shipped weights (config/gains.yaml)
        with ``preview_s`` when none was tuned there.
    tuned : bool
        Whether a tuned set was found.
    """
    from iwm_core.yaml_files import load_yaml

    rows = load_yaml(path or PREVIEW_SCHEDULE_FILE, "preview schedule").get("tuned", [])
    for row in rows:
        if abs(row["preview_s"] - preview_s) < 1e-9 and abs(row.get("lag_s", 0.0) - lag_s) < 1e-9:
            return PreviewWeights(row["rho_td"], row["rho_sd"], row["rho_mgd"], row["r"], preview_s), True
    return replace(load_gains().preview, preview_s=preview_s), False


GAIN_RANGE = (0.0, 1e5)  # N s/m: every gain, offline and in the controller node (a damper's c_max is 6,000)


@dataclass(frozen=True)
class ControllerGains:
    c_sp: float
    c_dp: float
    c_sky1: float
    c_sky2: float
    c_grd: float
    lqr: LqrWeights = field(default_factory=LqrWeights)
    preview: PreviewWeights = field(default_factory=PreviewWeights)

    def __post_init__(self) -> None:
        lo, hi = GAIN_RANGE
        for name in GAIN_NAMES:
            value = getattr(self, name)
            if not (math.isfinite(value) and lo <= value <= hi):
                raise ConfigError(f"gain {name} = {value:g}: must be in [{lo:g}, {hi:g}] N s/m")

    def vector(self) -> tuple[float, ...]:
        return tuple(float(getattr(self, name)) for name in GAIN_NAMES)


def load_gains(path: Path | None = None) -> ControllerGains:
    """The controller's gains from a flat YAML file.

    Parameters
    ----------
    path : Path, optional
        Default the shipped ``config/gains.yaml``.

    Returns
    -------
    ControllerGains
        The five hybrid gains (N s/m) and the clipped-optimal law's LQR weights (defaults for
        those absent); ConfigError names an unknown, missing or negative gain.
    """
    values = read_flat_overrides(path or DEFAULT_GAINS_FILE)
    unknown = sorted(set(values) - set(GAIN_NAMES) - set(LQR_KEYS) - set(PREVIEW_KEYS))
    if unknown:
        raise ConfigError(f"unknown gain {unknown[0]!r}: allowed are {', '.join(GAIN_NAMES + LQR_KEYS + PREVIEW_KEYS)}")
    missing = [n for n in GAIN_NAMES if n not in values]
    if missing:
        raise ConfigError(f"gains file {path or DEFAULT_GAINS_FILE}: {missing[0]} is missing")
    defaults = LqrWeights()
    lqr = LqrWeights(rho_td=values.get("lqr_rho_td", defaults.rho_td),
                     rho_mgd=values.get("lqr_rho_mgd", defaults.rho_mgd),
                     rho_sd=values.get("lqr_rho_sd", defaults.rho_sd),
                     r=values.get("lqr_r", defaults.r))
    for name, value in (("lqr_rho_td", lqr.rho_td), ("lqr_rho_mgd", lqr.rho_mgd),
                        ("lqr_rho_sd", lqr.rho_sd), ("lqr_r", lqr.r)):
        if value < 0 or (name == "lqr_r" and value == 0):
            raise ConfigError(f"{name} = {value!r}: must be >= 0 (lqr_r > 0)")
    shipped = PreviewWeights()
    preview = PreviewWeights(*(values.get(key, getattr(shipped, name)) for key, name in
                               zip(PREVIEW_KEYS, ("rho_td", "rho_sd", "rho_mgd", "r", "preview_s"))))
    return ControllerGains(values["c_sp"], values["c_dp"], values["c_sky1"], values["c_sky2"], values["c_grd"],
                           lqr=lqr, preview=preview)


def make_control(controller: str, gains: ControllerGains, config: PlantConfig,
                 delay_steps: int = 0, sensor: PreviewSensor | None = None) -> Control:
    """The kernel's ``Control`` for a named law; the LQR gain is designed here for the plant.

    Parameters
    ----------
    controller : str
        A law of ``LAW_IDS``.
    gains : ControllerGains
        Its gains.
    config : PlantConfig
        The plant (the clipped-optimal law's design model).
    delay_steps : int, default 0
        Steps by which the state the law sees is old.
    sensor : PreviewSensor, optional
        What the preview law sees of the road ahead; default exact heights, as far as its
        ``preview_s``.

    Returns
    -------
    Control
        Law id, gain vector and delay.
    """
    if controller not in LAW_IDS:
        raise ConfigError(f"controller {controller!r}: must be one of {', '.join(LAW_IDS)}")
    law = LAW_IDS[controller]
    if law == PASSIVE:
        return Control(PASSIVE, (), delay_steps)
    if law == CLIPPED_OPTIMAL:
        return Control(law, tuple(lqr_vector(config, gains.lqr)), delay_steps)
    if law == PREVIEW:
        return preview_control(config, gains.preview, sensor, delay_steps)
    return Control(law, gains.vector(), delay_steps)


def lqr_vector(config: PlantConfig, weights: LqrWeights) -> np.ndarray:
    """The clipped-optimal law's full-state LQR gains for a plant, its outputs normalised by
    its passive stationary RMS on a C road, then its one-step prediction (``preview.prediction``)."""
    from iwm_core.control.bounds import active_model
    from iwm_core.control.preview import prediction, sampled_model

    passive = stationary_rms([config.params], config.srm, config.speed, "C")[0]
    state = lqr_gains(config.params, config.srm, config.speed, passive, weights)
    sampled = sampled_model(active_model(config.params, config.srm, config.speed), config.dt)
    return np.concatenate([state, prediction(config.params, sampled)])


def preview_control(config: PlantConfig, weights: PreviewWeights, sensor: PreviewSensor | None = None,
                    delay_steps: int = 0) -> Control:
    """The preview law for a plant: the preview LQR of ``weights`` (``preview.design_preview``),
    its outputs normalised by the passive stationary RMS on a C road.

    Parameters
    ----------
    config : PlantConfig
        The plant (the design model).
    weights : PreviewWeights
        The design's weights and preview time.
    sensor : PreviewSensor, optional
        What the law sees of the road; default exact heights as far as ``preview_s``.
    delay_steps : int, default 0
        Steps by which the state the law sees is old.

    Returns
    -------
    Control
        The law's gain vector (state gains and prediction), its height weights and sensor.
    """
    from iwm_core.control.preview import design_preview

    passive = stationary_rms([config.params], config.srm, config.speed, "C")[0]
    design = design_preview(config.params, config.srm, config.speed, config.dt, passive,
                            (weights.rho_td, weights.rho_sd, weights.rho_mgd), weights.r, weights.preview_s)
    seen = sensor or PreviewSensor(preview_m=weights.preview_s * config.speed)
    return Control(PREVIEW, tuple(map(float, design.vector())), delay_steps, heights=design.heights, sensor=seen)
