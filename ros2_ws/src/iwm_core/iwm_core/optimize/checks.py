"""The tuned law checked beyond its tuning road: on fresh roads (seeds not tuned on), against
what the paper left open (damper ranges, the passive baseline), and against the active H2
bound; and the best LQR weights of a clipped-optimal search. Science the ``tune`` command
reports, here so a study or a test runs it without the command. In ``optimize`` (not
``control``) because each runs the closed loop (``sim``), which sits above the laws."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from iwm_core.control.bounds import active_model, refine_closest, sweep_active
from iwm_core.control.lqr import LqrWeights
from iwm_core.control.spec import Control
from iwm_core.optimize.tuning import PAPER_TARGET, ParetoFront, TuningProblem, choose_design
from iwm_core.physics.models import OUTPUT_NAMES as KEYS  # SMA, TD, SD, MGD
from iwm_core.physics.parameters import default_parameters
from iwm_core.physics.plant import DamperLimits, PlantConfig
from iwm_core.physics.roads import iso8608_profile
from iwm_core.sim.simulation import run

__all__ = ["active_bound_report", "best_lqr_weights", "improvement_on_fresh_roads", "sensitivity"]


def best_lqr_weights(clipped: ParetoFront, passive: np.ndarray, rule: str) -> LqrWeights:
    """The evaluated LQR weights with the best rule score (feasible ones first).

    Parameters
    ----------
    clipped : ParetoFront
        The clipped-optimal law's evaluated weights (rho_td, rho_mgd, rho_sd, r) and RMS.
    passive : (4,) ndarray
        The passive run's RMS of SMA, TD, SD, MGD.
    rule : str
        A name of ``RULES``.

    Returns
    -------
    LqrWeights
        The chosen weights.
    """
    w = clipped.gains[choose_design(clipped, passive, rule)[0]]
    return LqrWeights(rho_td=float(w[0]), rho_mgd=float(w[1]), rho_sd=float(w[2]), r=float(w[3]))


def improvement_on_fresh_roads(config: PlantConfig, control: Control, seeds: list[int],
                          duration: float = 60.0) -> np.ndarray:
    """Improvement (%) of the chosen law and gains over passive on fresh C roads of
    ``duration`` s (seeds not tuned on), from the mean square over the seeds.

    Parameters
    ----------
    config : PlantConfig
        The plant.
    control : Control
        The chosen law and gains.
    seeds : list of int
        The roads' seeds; none: NaN.
    duration : float, optional
        Seconds of each road (s).

    Returns
    -------
    (4,) ndarray
        Improvement (%) of SMA, TD, SD, MGD.
    """
    if not seeds:
        return np.full(4, np.nan)
    check: dict[str, list[np.ndarray]] = {"passive": [], "hybrid": []}
    for s in seeds:
        r = iso8608_profile("C", duration * config.speed, seed=s)
        check["passive"].append(run(config, r, duration=duration, record=False).overall.as_array())
        check["hybrid"].append(run(config, r, duration=duration, record=False, control=control).overall.as_array())
    ms = {k: np.sqrt(np.mean(np.square(v), axis=0)) for k, v in check.items()}
    return 100 * (1 - ms["hybrid"] / ms["passive"])  # type: ignore[no-any-return]


def sensitivity(problem: TuningProblem, gains: tuple[float, ...]) -> list[dict[str, Any]]:
    """The chosen gains' improvements when what the paper left open changes: the damper
    ranges and the passive design the improvement is measured against.

    Parameters
    ----------
    problem : TuningProblem
        The tuning's plant, road, duration and law.
    gains : tuple of float
        The chosen gains (``GAIN_NAMES``).

    Returns
    -------
    list of dict
        One row per variant: its label and the improvement (%) of SMA, TD, SD, MGD.
    """
    config = problem.config
    limits = config.damper_limits
    inf = (np.inf,) * len(limits.c_min)
    variants = [("shipped ranges (dampers.yaml)", limits, None),
                ("c_min = 0", replace(limits, c_min=(0.0,) * len(limits.c_min)), None),
                ("c_max x 1.5", replace(limits, c_max=tuple(1.5 * c for c in limits.c_max)), None),
                ("c_max x 0.75", replace(limits, c_max=tuple(0.75 * c for c in limits.c_max)), None),
                ("no force limit (f_max = inf)", replace(limits, f_max=inf), None),
                ("baseline: Table 1 passive design", limits, default_parameters("dva"))]
    rows = []
    for label, lim, baseline in variants:
        cfg = replace(config, limits=DamperLimits(tuple(lim.c_min), tuple(lim.c_max), tuple(lim.f_max)))
        hybrid = run(cfg, problem.road, duration=problem.duration, record=False,
                     control=Control(problem.law, gains)).overall.as_array()
        base_cfg = replace(config, params=baseline) if baseline is not None else config
        passive = run(base_cfg, problem.road, duration=problem.duration, record=False).overall.as_array()
        rows.append({"variant": label, **dict(zip(KEYS, map(float, 100 * (1 - hybrid / passive))))})
    return rows


def active_bound_report(config: PlantConfig, seed: int) -> dict[str, Any]:
    """The active H2 bound on the linearised plant: its sweep and its point closest to Table 5.

    Parameters
    ----------
    config : PlantConfig
        The plant (design, SRM, speed); the road is class C.
    seed : int
        Seed of the sweep's weights.

    Returns
    -------
    dict
        The sweep's improvements (%), the closest point's weights, improvement (%) and worst
        ratio to Table 5, and whether the paper's point lies inside the bound.
    """
    model = active_model(config.params, config.srm, config.speed, "C")
    sweep = sweep_active(model, samples=1500, seed=seed)
    weights, improvement, ratio = refine_closest(model, sweep, PAPER_TARGET)
    return {"sweep_improvement": sweep.improvement, "closest_weights": dict(zip(("rho_td", "rho_sd", "rho_mgd", "r"),
                                                                                map(float, weights))),
            "closest_improvement": dict(zip(KEYS, map(float, improvement))), "closest_ratio": ratio,
            "paper_inside": ratio >= 1.0}
