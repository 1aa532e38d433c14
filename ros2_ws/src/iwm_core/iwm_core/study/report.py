"""A study's results on disk: the tidy table as Parquet and CSV (pyarrow), summary plots."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from iwm_core.study.runs import OUTPUT_KEYS

__all__ = ["plot_summary", "write_table"]

_UNITS = {"SMA": "m/s²", "TD": "m", "SD": "m", "MGD": "m"}


def write_table(rows: list[dict[str, Any]], out: Path) -> list[Path]:
    """results.parquet and results.csv, one row per run and segment."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist(rows)
    pq.write_table(table, out / "results.parquet")
    pacsv.write_csv(table, out / "results.csv")
    return [out / "results.parquet", out / "results.csv"]


def _pyplot():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_summary(rows: list[dict[str, Any]], out: Path) -> list[Path]:
    """rms_vs_speed.png (per road class and law, mean over seeds and designs), improvement.png
    (per law against passive), seed_spread.png (each run's RMS over the seeds)."""
    plt = _pyplot()
    whole = [r for r in rows if r["segment"] == "all" and r["status"] == "ok"]
    written = []
    # RMS against speed: one line per (road, controller), mean over seeds
    groups: dict[tuple[str, str], dict[float, list[list[float]]]] = defaultdict(lambda: defaultdict(list))
    for r in whole:
        groups[(r["road"], r["controller"])][r["speed_kmh"]].append([r[k] for k in OUTPUT_KEYS])
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.4))
    laws = sorted({law for _, law in groups})
    roads = sorted({road for road, _ in groups})
    colours = {law: f"C{i % 10}" for i, law in enumerate(laws)}  # colour: the law
    styles = {road: ("-", "--", ":", "-.")[i % 4] for i, road in enumerate(roads)}  # line style: the road
    markers = {road: "osD^v<>"[i % 7] for i, road in enumerate(roads)}
    for (road, law), by_speed in sorted(groups.items()):
        speeds = sorted(by_speed)
        means = np.array([np.mean(by_speed[s], axis=0) for s in speeds])
        for o, ax in enumerate(axes.flat):
            ax.plot(speeds, means[:, o], color=colours[law], ls=styles[road], marker=markers[road], ms=4, lw=1.1)
    for o, ax in enumerate(axes.flat):
        ax.set_title(OUTPUT_KEYS[o], fontsize=9, loc="left")
        ax.set_xlabel("speed (km/h)")
        ax.set_ylabel(f"RMS ({_UNITS[OUTPUT_KEYS[o]]})")
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3), useOffset=False)
        ax.grid(alpha=0.3)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=colours[law], lw=2, label=law) for law in laws] + \
        [Line2D([], [], color="0.3", ls=styles[r], marker=markers[r], ms=4, label=f"road {r}") for r in roads]
    fig.suptitle("RMS against speed (mean over seeds and designs; simulated)", y=0.99)
    fig.legend(handles=handles, loc="upper center", ncol=len(handles), frameon=False, fontsize=8,
               bbox_to_anchor=(0.5, 0.955))
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    written.append(out / "rms_vs_speed.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)
    # improvement against passive, per law: mean and spread over all matched runs
    laws = sorted({r["controller"] for r in whole if r["controller"] != "passive"})
    if laws:
        fig, ax = plt.subplots(figsize=(8, 4))
        width = 0.8 / len(laws)
        for i, law in enumerate(laws):
            imp = np.array([[r[f"{k}_improvement_pct"] for k in OUTPUT_KEYS] for r in whole if r["controller"] == law])
            mean = np.nanmean(imp, axis=0) if imp.size else np.full(4, np.nan)
            spread = np.nanstd(imp, axis=0) if imp.size else np.zeros(4)
            ax.bar(np.arange(4) + (i - (len(laws) - 1) / 2) * width, mean, width, yerr=spread, capsize=3, label=law)
        ax.set_xticks(range(4), OUTPUT_KEYS)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_ylabel("improvement over passive (%)")
        ax.set_title("mean over the matched runs, bars: ±1 standard deviation (simulated)", fontsize=9, loc="left")
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
        ax.grid(alpha=0.3, axis="y")
        fig.tight_layout()
        written.append(out / "improvement.png")
        fig.savefig(written[-1], dpi=110)
        plt.close(fig)
    # spread over seeds: SMA per (road, speed, controller)
    cells: dict[tuple[str, float, str], list[float]] = defaultdict(list)
    for r in whole:
        cells[(r["road"], r["speed_kmh"], r["controller"])].append(r["SMA"])
    if cells:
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
        written.append(out / "seed_spread.png")
        fig.savefig(written[-1], dpi=110)
        plt.close(fig)
    return written
