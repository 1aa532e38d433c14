"""Figures of searches and studies: the tuned fronts and the bound (``tune``), the matching's
convergence (``optimize``), and a study's summary (``sweep``). Inputs are plain arrays of
RMS or improvements (%), so each figure can be drawn from the files a command wrote.

Improvements are ``100 (1 - rms / rms_passive)`` per index (SMA, TD, SD, MGD); every
figure says it is simulated and names its road.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from iwm_core.physics.models import OUTPUT_DISPLAY, OUTPUT_NAMES
from iwm_core.plots.runs import pyplot

__all__ = ["plot_bound", "plot_convergence", "plot_front", "plot_preview", "plot_study"]

Array = NDArray[np.float64]


def _finite_rows(a: Array) -> Array:
    a = np.asarray(a, float).reshape(-1, 4)
    return a[np.all(np.isfinite(a), axis=1)]


def plot_front(path: Path, hybrid: Array, clipped: Array, chosen: Array, paper: Array, evaluated: Array,
               road: str = "C road, 60 km/h") -> Path:
    """A four-objective front as points, not a line: SMA against TD improvement (%), colour
    the SD improvement, marker size the MGD improvement; the evaluated designs in grey, the
    chosen design and the paper's Table 5 point marked (all arrays of improvements, %)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.2, 5.2))
    ev, h, q = _finite_rows(evaluated), _finite_rows(hybrid), _finite_rows(clipped)
    ax.scatter(ev[:, 0], ev[:, 1], s=3, c="0.85", label="hybrid, every design evaluated")
    both = np.vstack([h, q]) if q.size else h
    mgd_lo, mgd_hi = (float(both[:, 3].min()), float(both[:, 3].max())) if both.size else (0.0, 1.0)

    def size(mgd: Array) -> Array:  # 8-80 pt², larger is better MGD
        return 8 + 72 * (mgd - mgd_lo) / max(mgd_hi - mgd_lo, 1e-9)

    vmin, vmax = (float(both[:, 2].min()), float(both[:, 2].max())) if both.size else (0.0, 1.0)
    points = ax.scatter(h[:, 0], h[:, 1], s=size(h[:, 3]), c=h[:, 2], cmap="viridis", vmin=vmin, vmax=vmax,
                        edgecolors="k", linewidths=0.3, label="hybrid Pareto front (NSGA-II)")
    if q.size:
        ax.scatter(q[:, 0], q[:, 1], s=size(q[:, 3]), c=q[:, 2], cmap="viridis", vmin=vmin, vmax=vmax,
                   marker="s", edgecolors="k", linewidths=0.3, label="clipped-optimal (LQR) front")
    ax.plot(chosen[0], chosen[1], "r*", ms=15, label="chosen")
    ax.plot(paper[0], paper[1], "kx", ms=10, mew=2, label="paper Table 5")
    ax.plot(0, 0, "k+", ms=10, label="passive (optimised)")
    fig.colorbar(points, ax=ax, label="SD improvement over passive (%)")
    ax.set_xlabel("SMA improvement over passive (%)")
    ax.set_ylabel("TD improvement over passive (%)")
    ax.set_title(f"Pareto front, {road} (simulated; cf. paper Fig. 5)\nmarker size: MGD improvement "
                 f"{mgd_lo:.0f} to {mgd_hi:.0f} %", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _limits(*sets: Array) -> tuple[float, float]:
    """Axis range (%) around the designs and the paper's point, with room for the bound
    beside them: the swept active set reaches -800 % and would squeeze them into a corner.
    An improvement is at most 100 %."""
    values = np.concatenate([np.asarray(s, float).ravel() for s in sets if np.size(s)] or [np.zeros(1)])
    values = values[np.isfinite(values)]
    lo, hi = float(values.min()), float(values.max())
    pad = max(0.3 * (hi - lo), 10.0)
    return lo - pad, min(hi + pad, 105.0)


def plot_bound(path: Path, active: Array, hybrid: Array, clipped: Array, chosen: Array, closest: Array | None,
               paper: Array, road: str = "C road, 60 km/h") -> Path:
    """Improvements (%) of the hybrid front, the clipped-optimal sweep and the active H2 bound,
    with the paper's point, in two projections of the four indices (SMA-MGD, TD-SD)."""
    plt = pyplot()
    active, hybrid, clipped = _finite_rows(active), _finite_rows(hybrid), _finite_rows(clipped)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.6))
    for ax, (i, j) in zip(axes, ((0, 3), (1, 2))):
        # the 4-D active set seen in two indices: its points that also reach the paper in the
        # other two are dark; the paper's point is inside the bound if one of them lies above
        # and to the right of it
        others = [k for k in range(4) if k not in (i, j)]
        meets = np.all(active[:, others] >= paper[others][None], axis=1)
        ax.scatter(active[~meets, i], active[~meets, j], s=3, c="0.85", alpha=0.6,
                   label="active H2 bound: LQR, ideal actuators, weights swept (linearised plant)")
        ax.scatter(active[meets, i], active[meets, j], s=5, c="0.35",
                   label="... of those, reaching the paper in the other two indices")
        ax.scatter(clipped[:, i], clipped[:, j], s=10, marker="s", c="C1",
                   label="clipped-optimal, LQR weights swept (nonlinear plant)")
        ax.scatter(hybrid[:, i], hybrid[:, j], s=10, c="C0", label="hybrid front, four objectives (nonlinear plant)")
        ax.plot(chosen[i], chosen[j], "r*", ms=15, label="hybrid, chosen")
        if closest is not None:
            ax.plot(closest[i], closest[j], "kD", ms=7, label="active bound: closest to Table 5")
        ax.plot(paper[i], paper[j], "kx", ms=11, mew=2.5, label="paper Table 5")
        ax.axvline(paper[i], color="k", lw=0.6, ls=":")
        ax.axhline(paper[j], color="k", lw=0.6, ls=":")
        near = [chosen, paper] + ([closest] if closest is not None else [])
        ax.set_xlim(*_limits(hybrid[:, i], clipped[:, i], *[q[i] for q in near]))
        ax.set_ylim(*_limits(hybrid[:, j], clipped[:, j], *[q[j] for q in near]))
        ax.set_xlabel(f"{OUTPUT_NAMES[i]} improvement over passive (%)")
        ax.set_ylabel(f"{OUTPUT_NAMES[j]} improvement over passive (%)")
        ax.set_title(f"dark grey: {OUTPUT_NAMES[others[0]]} and {OUTPUT_NAMES[others[1]]} also at least the "
                     "paper's", fontsize=8, loc="left")
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.suptitle(f"{road}: what the semi-active laws reach, and what any controller at the dampers can "
                 "(simulated)", y=0.99, fontsize=10)
    fig.legend(handles, labels, loc="upper center", ncol=3, frameon=False, fontsize=8, bbox_to_anchor=(0.5, 0.955))
    fig.tight_layout(rect=(0, 0, 1, 0.84))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_convergence(path: Path, evaluations: Array, best: Array, mean: Array,
                     de_evaluations: Array | None = None, de_best: Array | None = None) -> Path:
    """The matching objective S (1 = the Table 1 design) against evaluations: cuckoo search's
    best and mean of nests, and the differential-evolution baseline's best when given."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(evaluations, best, label="cuckoo search, best")
    ax.plot(evaluations, mean, alpha=0.5, label="cuckoo search, mean of nests")
    if de_evaluations is not None and de_best is not None and len(de_best):
        ax.plot(de_evaluations, np.minimum(de_best, 2.0), "--", label="differential evolution, best")
    ax.set_xlabel("objective evaluations (a cuckoo generation costs about 1.7 x nests)")
    ax.set_ylabel("objective S (1 = Table 1 design)")
    ax.set_title("Optimal matching: convergence (cf. paper Fig. 2)")
    ax.set_ylim(min(best) - 0.02, max(min(1.05, max(mean)), best[0]) + 0.02)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_study(rows: list[dict[str, Any]], out: Path) -> list[Path]:
    """A study's summary from its tidy rows: rms_vs_speed.png (per road class and law, mean over
    seeds and designs), improvement.png (per law against passive), seed_spread.png (each
    run's SMA over the seeds). Returns the files written."""
    whole = [r for r in rows if r["segment"] == "all" and r["status"] == "ok"]
    written = [_rms_vs_speed(whole, out / "rms_vs_speed.png")]
    laws = sorted({r["controller"] for r in whole if r["controller"] != "passive"})
    if laws:
        written.append(_improvement(whole, laws, out / "improvement.png"))
    if whole:
        written.append(_seed_spread(whole, out / "seed_spread.png"))
    return written


def _rms_vs_speed(whole: list[dict[str, Any]], path: Path) -> Path:
    plt = pyplot()
    from matplotlib.lines import Line2D

    groups: dict[tuple[str, str], dict[float, list[list[float]]]] = defaultdict(lambda: defaultdict(list))
    for r in whole:
        groups[(r["road"], r["controller"])][r["speed_kmh"]].append([r[k] for k in OUTPUT_NAMES])
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.4))
    laws = sorted({law for _, law in groups})
    roads = sorted({road for road, _ in groups})
    colours = {law: f"C{i % 10}" for i, law in enumerate(laws)}  # colour: the law
    styles = {road: ("-", "--", ":", "-.")[i % 4] for i, road in enumerate(roads)}  # line style: the road
    markers = {road: "osD^v<>"[i % 7] for i, road in enumerate(roads)}
    for (road, law), by_speed in sorted(groups.items()):
        speeds = sorted(by_speed)
        scales = np.array([OUTPUT_DISPLAY[name][1] for name in OUTPUT_NAMES])
        means = np.array([np.mean(by_speed[s], axis=0) for s in speeds]) * scales
        for o, ax in enumerate(axes.flat):
            ax.plot(speeds, means[:, o], color=colours[law], ls=styles[road], marker=markers[road], ms=4, lw=1.1)
    for o, ax in enumerate(axes.flat):
        ax.set_title(OUTPUT_NAMES[o], fontsize=9, loc="left")
        ax.set_xlabel("speed (km/h)")
        ax.set_ylabel(f"RMS ({OUTPUT_DISPLAY[OUTPUT_NAMES[o]][2]})")
        ax.ticklabel_format(axis="y", style="plain", useOffset=False)
        ax.grid(alpha=0.3)
    handles = [Line2D([], [], color=colours[law], lw=2, label=law) for law in laws] + \
        [Line2D([], [], color="0.3", ls=styles[r], marker=markers[r], ms=4, label=f"road {r}") for r in roads]
    fig.suptitle("RMS against speed (mean over seeds and designs; simulated)", y=0.99)
    fig.legend(handles=handles, loc="upper center", ncol=len(handles), frameon=False, fontsize=8,
               bbox_to_anchor=(0.5, 0.955))
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _improvement(whole: list[dict[str, Any]], laws: list[str], path: Path) -> Path:
    """Mean improvement over passive per law and index, bars ±1 standard deviation."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / len(laws)
    for i, law in enumerate(laws):
        imp = np.array([[r[f"{k}_improvement_pct"] for k in OUTPUT_NAMES] for r in whole if r["controller"] == law])
        finite = imp[np.all(np.isfinite(imp), axis=1)] if imp.size else imp
        mean = finite.mean(axis=0) if len(finite) else np.full(4, np.nan)
        spread = finite.std(axis=0) if len(finite) > 1 else np.zeros(4)  # one run: no spread to draw
        ax.bar(np.arange(4) + (i - (len(laws) - 1) / 2) * width, mean, width, yerr=spread, capsize=3, label=law)
    ax.set_xticks(range(4), OUTPUT_NAMES)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_ylabel("improvement over passive (%)")
    ax.set_title("mean over the matched runs, bars: ±1 standard deviation (simulated)", fontsize=9, loc="left")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _seed_spread(whole: list[dict[str, Any]], path: Path) -> Path:
    plt = pyplot()
    cells: dict[tuple[str, float, str], list[float]] = defaultdict(list)
    for r in whole:
        cells[(r["road"], r["speed_kmh"], r["controller"])].append(r["SMA"])
    keys = sorted(cells)
    fig, ax = plt.subplots(figsize=(max(6, 0.5 * len(keys) + 2), 4))
    ax.boxplot([cells[k] for k in keys], showmeans=True)
    ax.set_xticks(range(1, len(keys) + 1), [f"{r} {s:g} {law}" for r, s, law in keys], rotation=60,
                  ha="right", fontsize=7)
    ax.set_ylabel("SMA RMS (m/s²)")
    ax.set_title(f"spread over seeds (n = {max(len(v) for v in cells.values())} per box; simulated)", fontsize=9,
                 loc="left")
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_preview(path: Path, horizons: Array, exact: Array, noisy: Array | None, bound: Array | None,
                 no_preview_bound: float | None, ceiling: float | None, noise_m: float = 0.0,
                 road: str = "8 C roads of 60 s, 60 km/h", lagged: Array | None = None, lag_s: float = 0.0) -> Path:
    """Worst ratio to Table 5 against the preview length (s): the dissipative preview law with
    exact and with noisy heights (and with a damper lag), the ideal-actuator bound with the same preview, the bound
    without preview and the semi-active ceiling (a known road) as lines; 1 is Table 5 in
    every index at once."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(10.0, 4.6))
    ax.plot(horizons, exact, "o-", color="C0", label="preview law, dissipative (simulated, nonlinear plant)")
    if noisy is not None:
        ax.plot(horizons, noisy, "s--", color="C1", label=f"the same, {noise_m * 1e3:g} mm RMS height noise")
    if lagged is not None:
        ax.plot(horizons, lagged, "v-.", color="C4", label=f"the same, dampers lagging {lag_s * 1e3:g} ms")
    if bound is not None:
        ax.plot(horizons, bound, "^-", color="C3", label="ideal actuators with the same preview (linear bound)")
    if no_preview_bound is not None:
        ax.axhline(no_preview_bound, color="C3", ls=":", label=f"ideal actuators, no preview ({no_preview_bound:.3f})")
    if ceiling is not None:
        ax.axhline(ceiling, color="C2", ls="-.", label=f"semi-active ceiling, whole road known ({ceiling:.3f})")
    ax.axhline(1.0, color="k", lw=0.8, label="paper Table 5 (every index)")
    ax.set_xlabel("preview (s of road ahead)")
    ax.set_ylabel("worst ratio of improvement to Table 5")
    ax.set_title(f"What the road ahead is worth, {road}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
