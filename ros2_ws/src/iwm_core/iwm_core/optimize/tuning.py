"""Pareto tuning of the hybrid coefficients (eq. 36) with NSGA-II, and the LQR reference front.

Minimise rms(SMA) and rms(TD) on the C road at 60 km/h over the gains
(c_sp, c_dp, c_sky1, c_sky2, c_grd), subject to 3 rms(SD) <= stroke limit and
3 rms(MGD) <= gap limit; the plant is the optimised passive design with semi-active
dampers in place of c_s and c_d. Whole populations are simulated as one batch.
pymoo's NSGA-II does the search: a well-kept implementation with constraint handling
(Deb's rule), which a hand-written one would only re-derive.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from iwm_core import paper
from iwm_core.control.gains import PreviewWeights, lqr_vector, preview_control
from iwm_core.control.law_ids import CLIPPED_OPTIMAL, GAIN_NAMES, HYBRID, HYBRID_IDEAL
from iwm_core.control.lqr import LqrWeights
from iwm_core.control.spec import Control
from iwm_core.physics.limits import Limits
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import RoadProfile
from iwm_core.sim.simulation import run_batch

__all__ = [
    "GAIN_LOWER",
    "GAIN_UPPER",
    "LQR_LOG_BOX",
    "PAPER_TARGET",
    "RULES",
    "SEARCH_BOX",
    "ParetoFront",
    "TuningProblem",
    "best_all_round",
    "choose_design",
    "clipped_optimal_search",
    "lqr_front",
    "preview_search",
    "rule_score",
    "tune_hybrid",
]

Array = NDArray[np.float64]
# Search box (N s/m, assumed): passive parts from the damper's floor to twice Table 1,
# virtual skyhook/groundhook coefficients up to what the dampers' c_max can express.
GAIN_LOWER = np.array([300.0, 200.0, 0.0, 0.0, 0.0])
GAIN_UPPER = np.array([4000.0, 3000.0, 8000.0, 4000.0, 4000.0])
# hybrid-ideal's box: its passive dampers need no floor (no semi-active damper's residual
# damping), its virtual dampers no c_max; the same widths otherwise (assumed)
SEARCH_BOX = {HYBRID: (GAIN_LOWER, GAIN_UPPER),
              HYBRID_IDEAL: (np.zeros(5), np.array([4000.0, 3000.0, 8000.0, 4000.0, 4000.0]))}


@dataclass(frozen=True)
class TuningProblem:
    config: PlantConfig  # passive design with damper limits (and the law's actuation)
    road: RoadProfile
    duration: float  # s
    limits: Limits
    law: int = HYBRID  # the law tuned: HYBRID or HYBRID_IDEAL (one gain vector, GAIN_NAMES)

    def simulate(self, controls: list[Control]) -> Array:
        """Run the tuning road once per control.

        Parameters
        ----------
        controls : list of Control
            One law and gain vector per run.

        Returns
        -------
        (B, 4) ndarray
            RMS of SMA, TD, SD, MGD; inf for failed runs.
        """
        params = [self.config.params] * len(controls)
        return np.asarray(run_batch(self.config, params, self.road, duration=self.duration,
                                    controls=controls).overall)

    def passive(self) -> Array:
        return np.asarray(self.simulate([Control()])[0], dtype=np.float64)

    @property
    def box(self) -> tuple[Array, Array]:
        """The gains' search box (N s/m), lower and upper."""
        return SEARCH_BOX[self.law]

    def hybrid(self, gains: Array) -> Array:
        """The tuned law's RMS for gain vectors.

        Parameters
        ----------
        gains : (B, 5) or (5,) array_like
            ``GAIN_NAMES`` (N s/m) per run.

        Returns
        -------
        (B, 4) ndarray
            RMS of SMA, TD, SD, MGD; inf for failed runs.
        """
        return self.simulate([Control(self.law, tuple(map(float, g))) for g in np.atleast_2d(gains)])

    def constraints(self, rms: Array) -> Array:
        """The design constraints of RMS rows, g <= 0 feasible.

        Parameters
        ----------
        rms : (B, 4) ndarray
            RMS of SMA, TD, SD, MGD.

        Returns
        -------
        (B, 2) ndarray
            3 rms(SD) - stroke limit, 3 rms(MGD) - gap limit (m).
        """
        return np.column_stack([3 * rms[:, 2] - self.limits.stroke_limit,
                                3 * rms[:, 3] - self.limits.gap_limit])


@dataclass(frozen=True)
class ParetoFront:
    gains: Array  # (P, 5) or LQR weights (P,)
    rms: Array  # (P, 4)
    feasible: NDArray[np.bool_]
    evaluated_rms: Array  # every evaluated point (N, 4), for the plot


def _nondominated(f: Array) -> NDArray[np.bool_]:
    keep = np.ones(len(f), bool)
    for i in range(len(f)):
        dominated = np.all(f <= f[i], axis=1) & np.any(f < f[i], axis=1)
        keep[i] = not dominated.any()
    return keep


def tune_hybrid(problem: TuningProblem, *, population: int = 60, generations: int = 40, seed: int = 1,
                progress: Callable[[int, int, int], None] | None = None, objectives: int = 4) -> ParetoFront:
    """NSGA-II over the hybrid gains (pymoo).

    Parameters
    ----------
    problem : TuningProblem
        The tuning road, design and constraints.
    population, generations : int
        NSGA-II's size.
    seed : int, default 1
        The search's seed.
    progress : callable, optional
        Called with (generation, generations, points on the front) after each generation.
    objectives : {2, 4}
        2: eq. 36 (rms SMA and TD); 4: all of SMA, TD, SD, MGD, so that a choice among
        the four improvements is made on the real front.

    Returns
    -------
    ParetoFront
        The final feasible non-dominated set and every evaluated point.
    """
    if objectives not in (2, 4):
        raise ValueError(f"objectives = {objectives}: must be 2 (eq. 36) or 4")
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.callback import Callback
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    evaluated: list[Array] = []

    class _Eq36(Problem):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__(n_var=len(GAIN_NAMES), n_obj=objectives, n_ieq_constr=2, xl=problem.box[0],
                             xu=problem.box[1])

        def _evaluate(self, x: Array, out: dict[str, Array], *args: object, **kwargs: object) -> None:
            rms = problem.hybrid(x)
            evaluated.append(rms)
            bad = ~np.all(np.isfinite(rms), axis=1)
            rms = np.where(bad[:, None], 1e3, rms)
            out["F"] = rms[:, :objectives]
            out["G"] = problem.constraints(rms)

    class _Progress(Callback):  # type: ignore[misc]
        def notify(self, algorithm: object) -> None:
            if progress is not None:
                opt = algorithm.opt  # type: ignore[attr-defined]
                progress(algorithm.n_gen, generations, len(opt))  # type: ignore[attr-defined]

    result = minimize(_Eq36(), NSGA2(pop_size=population), ("n_gen", generations), seed=seed,
                      callback=_Progress(), verbose=False)
    return _feasible_front(problem, np.asarray(result.pop.get("X")), objectives, np.concatenate(evaluated))


def _feasible_front(problem: TuningProblem, x: Array, objectives: int, evaluated: Array) -> ParetoFront:
    """The feasible non-dominated set of the final population ``x``, by rms SMA."""
    rms = problem.hybrid(x)
    feasible = np.all(problem.constraints(rms) <= 0, axis=1)
    candidates = np.flatnonzero(feasible)
    front = candidates[_nondominated(rms[candidates][:, :objectives])]
    order = front[np.argsort(rms[front, 0])]
    return ParetoFront(x[order], rms[order], feasible[order], evaluated)


def lqr_front(problem: TuningProblem, rho_td: Array, base: LqrWeights | None = None) -> ParetoFront:
    """The clipped-optimal law over a sweep of the tyre-deflection weight.

    Parameters
    ----------
    problem : TuningProblem
        The tuning road, design and constraints.
    rho_td : (P,) ndarray
        TD weights to try.
    base : LqrWeights, optional
        The other weights; default ``LqrWeights()``.

    Returns
    -------
    ParetoFront
        ``gains`` holds rho_td (P,); RMS and feasibility per point.
    """
    weights = [replace(base or LqrWeights(), rho_td=float(r)) for r in rho_td]
    controls = [Control(CLIPPED_OPTIMAL, tuple(lqr_vector(problem.config, w))) for w in weights]
    rms = problem.simulate(controls)
    feasible = np.all(problem.constraints(rms) <= 0, axis=1)
    return ParetoFront(np.asarray(rho_td, float), rms, feasible, rms)


RULES = {"closest": "the largest worst ratio of improvement to the paper's Table 5 improvement over SMA, TD, "
                    "SD and MGD (the point closest to Table 5)",
         "max-min": "the largest worst improvement over SMA, TD, SD and MGD (the point closest to improving "
                    "all four at once)"}
PAPER_TARGET = np.array([paper.TABLE5_IMPROVEMENT[k] for k in ("SMA", "TD", "SD", "MGD")])  # %, Table 5


def rule_score(improvement: Array, rule: str) -> Array:
    """A design rule's score of improvements (larger is better).

    Parameters
    ----------
    improvement : (B, 4) ndarray
        Improvements (%) of SMA, TD, SD, MGD.
    rule : str
        A rule of ``RULES``: "closest" (worst ratio to Table 5) or "max-min" (worst improvement).

    Returns
    -------
    (B,) ndarray
        Scores; -inf where not finite.
    """
    if rule not in RULES:
        raise ValueError(f"rule = {rule!r}: must be one of {', '.join(RULES)}")
    imp = np.atleast_2d(improvement)
    score = np.min(imp / PAPER_TARGET[None], axis=1) if rule == "closest" else np.min(imp, axis=1)
    return np.where(np.isfinite(score), score, -np.inf)


def choose_design(front: ParetoFront, passive: Array, rule: str = "closest") -> tuple[int, Array]:
    """The feasible front point with the best rule score.

    Parameters
    ----------
    front : ParetoFront
        The front.
    passive : (4,) ndarray
        The passive RMS the improvements are taken against.
    rule : str, default "closest"
        A rule of ``RULES``.

    Returns
    -------
    index : int
        The point in the front.
    improvement : (4,) ndarray
        Its improvements (%).
    """
    improvement = 100 * (1 - front.rms / passive[None, :])
    score = np.where(front.feasible, rule_score(improvement, rule), -np.inf)
    best = int(np.argmax(score))
    return best, improvement[best]


def _rule_objective(problem: TuningProblem, rms: Array, passive: Array, rule: str) -> tuple[Array, Array]:
    """``run_differential_evolution``'s (objective, violation) of RMS rows: minus the rule's
    score, and 1 for an infeasible or failed design, which the optimiser then ranks
    INFEASIBLE + 1, below every feasible one and alike."""
    value = rule_score(100 * (1 - rms / passive[None, :]), rule)
    infeasible = np.any(problem.constraints(rms) > 0, axis=1) | ~np.isfinite(value)
    return np.where(infeasible, 0.0, -value), infeasible.astype(float)


def _counts_only(progress: Callable[[int, int], None] | None) -> Callable[[int, int, float], None] | None:
    """``run_differential_evolution``'s progress callback for one that takes (runs so far, budget)."""
    if progress is None:
        return None
    report = progress
    return lambda done, total, _best: report(done, total)


LQR_LOG_BOX = ((-3.0, 3.0), (-3.0, 3.0), (-3.0, 3.0), (-7.0, 0.0))  # log10 of rho_td, rho_mgd, rho_sd, r


def clipped_optimal_search(problem: TuningProblem, passive: Array, *, evaluations: int = 1600, seed: int = 1,
                           rule: str = "closest", progress: Callable[[int, int], None] | None = None) -> ParetoFront:
    """The clipped-optimal law at its strength: its four LQR weights searched (differential
    evolution over their logarithms, ``LQR_LOG_BOX``) for a rule's best time-domain score.

    Parameters
    ----------
    problem : TuningProblem
        The tuning road, the semi-active design and the constraints.
    passive : (4,) ndarray
        The passive RMS.
    evaluations : int, default 1600
        Budget of runs.
    seed : int, default 1
        The search's seed.
    rule : str, default "closest"
        A rule of ``RULES``.
    progress : callable, optional
        Called after each generation with (evaluations so far, the budget).

    Returns
    -------
    ParetoFront
        Every evaluated weight set (D, 4: rho_td, rho_mgd, rho_sd, r) with its RMS and
        feasibility (a design whose Riccati equation has no stabilising solution is infeasible).
    """
    from iwm_core.optimize.baseline import run_differential_evolution

    weights: list[Array] = []
    results: list[Array] = []

    def controls(candidates: Array) -> list[Control]:
        out = []
        for logs in candidates:
            w = 10.0 ** logs
            try:
                vector = lqr_vector(problem.config, LqrWeights(rho_td=w[0], rho_mgd=w[1], rho_sd=w[2], r=w[3]))
                out.append(Control(CLIPPED_OPTIMAL, tuple(map(float, vector))))
            except (np.linalg.LinAlgError, ValueError):  # no stabilising Riccati solution
                out.append(Control(CLIPPED_OPTIMAL, (np.nan,)))
            weights.append(w)
        return out

    def objective(candidates: Array) -> tuple[Array, Array]:
        ctrl = controls(candidates)
        bad_design = np.array([not np.all(np.isfinite(c.gains)) for c in ctrl])
        rms = problem.simulate([Control() if bad else c for c, bad in zip(ctrl, bad_design)])
        rms[bad_design] = np.inf
        results.append(rms)
        return _rule_objective(problem, rms, passive, rule)

    lower, upper = (np.array(bound) for bound in zip(*LQR_LOG_BOX))
    run_differential_evolution(objective, lower, upper, evaluations=evaluations, population=10 * lower.size,
                               seed=seed, progress=_counts_only(progress))
    rms = np.concatenate(results)
    feasible = np.all(problem.constraints(rms) <= 0, axis=1) & np.all(np.isfinite(rms), axis=1)
    return ParetoFront(np.array(weights), rms, feasible, rms)


PREVIEW_LOG_BOX = ((-2.0, 2.0), (-2.0, 2.0), (-2.0, 2.0), (-3.0, 1.0))  # log10 of rho_td, rho_sd, rho_mgd, r


def preview_search(problem: TuningProblem, passive: Array, preview_s: float, *, evaluations: int = 400,
                   seed: int = 1, rule: str = "closest", progress: Callable[[int, int], None] | None = None
                   ) -> tuple[PreviewWeights, Array]:
    """The preview law's four weights searched (differential evolution over their logarithms,
    ``PREVIEW_LOG_BOX``) for a rule's best time-domain score on the tuning road, the law
    seeing ``preview_s`` s of the road ahead.

    Parameters
    ----------
    problem : TuningProblem
        The tuning road, the semi-active design and the constraints.
    passive : (4,) ndarray
        The passive RMS.
    preview_s : float
        Preview time (s).
    evaluations : int, default 400
        Budget of runs (400 found the weights shipped, 43 s here).
    seed : int, default 1
        The search's seed.
    rule : str, default "closest"
        A rule of ``RULES``.
    progress : callable, optional
        Called after each generation with (evaluations so far, the budget).

    Returns
    -------
    weights : PreviewWeights
        The best weights found, with ``preview_s``.
    improvement : (4,) ndarray
        Their improvements (%) on the tuning road.
    """
    from iwm_core.optimize.baseline import run_differential_evolution

    def weights_of(logs: Array) -> PreviewWeights:
        w = 10.0 ** np.asarray(logs)
        return PreviewWeights(rho_td=float(w[0]), rho_sd=float(w[1]), rho_mgd=float(w[2]), r=float(w[3]),
                              preview_s=preview_s)

    def objective(candidates: Array) -> tuple[Array, Array]:
        rms = problem.simulate([preview_control(problem.config, weights_of(c)) for c in candidates])
        return _rule_objective(problem, rms, passive, rule)

    lower, upper = (np.array(bound) for bound in zip(*PREVIEW_LOG_BOX))
    result = run_differential_evolution(objective, lower, upper, evaluations=evaluations, population=20, seed=seed,
                                        progress=_counts_only(progress))
    best = weights_of(result.best_x)
    rms = problem.simulate([preview_control(problem.config, best)])[0]
    return best, 100 * (1 - rms / passive)


def best_all_round(problem: TuningProblem, passive: Array, *, evaluations: int = 2400, seed: int = 1,
                   rule: str = "max-min", progress: Callable[[int, int], None] | None = None
                   ) -> tuple[Array, Array]:
    """Directly maximise a rule's score over the hybrid gains (differential evolution).

    A question eq. 36's two objectives do not ask; infeasible points rank below all
    feasible ones.

    Parameters
    ----------
    problem : TuningProblem
        The tuning road, design and constraints.
    passive : (4,) ndarray
        The passive RMS.
    evaluations : int, default 2400
        Budget of runs.
    seed : int, default 1
        The search's seed.
    rule : str, default "max-min"
        A rule of ``RULES``.
    progress : callable, optional
        Called after each generation with (evaluations so far, the budget).

    Returns
    -------
    gains : (5,) ndarray
        ``GAIN_NAMES`` (N s/m).
    improvement : (4,) ndarray
        Their improvements (%).
    """
    from iwm_core.optimize.baseline import run_differential_evolution

    lower, upper = problem.box
    result = run_differential_evolution(lambda x: _rule_objective(problem, problem.hybrid(x), passive, rule), lower,
                                        upper, evaluations=evaluations, population=8 * lower.size, seed=seed,
                                        progress=_counts_only(progress))
    rms = problem.hybrid(result.best_x[None])[0]
    return np.asarray(result.best_x), 100 * (1 - rms / passive)
