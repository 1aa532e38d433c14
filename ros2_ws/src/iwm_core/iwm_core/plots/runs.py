"""Figures of runs (cf. the paper's Fig. 7 and 8): time series and Welch PSD of the four
outputs, and the damper coefficients applied; one CSV per run. Shared by ``score --plot``,
``simulate --out`` and ``tune``, so a bag, an offline run and a tuning result look alike.

Deflections are drawn in mm and the gap's in µm (labelled), accelerations in m/s²; no offset
notation; the legend sits above the axes, never over the data.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from iwm_core.physics.metrics import welch_psd
from iwm_core.physics.models import OUTPUT_DISPLAY, OUTPUT_NAMES

__all__ = ["Trace", "default_window", "plot_psd", "plot_time_series", "plot_timing", "pyplot", "write_series_csv"]

Array = NDArray[np.float64]
# (name, long name, scale to the drawn unit, unit drawn, PSD unit; log axes of decades, in SI)
_PSD_UNITS = {"SMA": "(m/s²)²/Hz", "TD": "m²/Hz", "SD": "m²/Hz", "MGD": "m²/Hz"}
_OUTPUTS = tuple((name, *OUTPUT_DISPLAY[name], _PSD_UNITS[name]) for name in OUTPUT_NAMES)
# the command-age histogram: ages from this many steps on share the last bar
AGE_BARS = 10
# the ISO band, 0.011-2.83 cycles/m, is 0.18-47 Hz at 60 km/h: show 0.1-50 Hz
PSD_BAND_HZ = (0.1, 50.0)
# Welch segments of 10 s: 0.1 Hz resolution, ten points across the ~1 Hz body mode (4 s gave
# 0.25 Hz and a spectrum starting at 0.75 Hz); shorter runs use half their length
PSD_SEGMENT_S = 10.0


@dataclass
class Trace:
    """One run to draw: outputs by sim time (SMA m/s², TD, SD, MGD m) and optionally the
    damper coefficients applied (N s/m) by their own sim times."""

    label: str
    t: Array
    outputs: Array
    coeff_t: Array = field(default_factory=lambda: np.zeros(0))
    coefficients: Array = field(default_factory=lambda: np.zeros((0, 0)))
    dampers: tuple[str, ...] = ()
    names: tuple[str, ...] = OUTPUT_NAMES  # the outputs' columns (a full car's for its CSV; plots draw the first four)


def pyplot():  # type: ignore[no-untyped-def]
    """matplotlib.pyplot on the Agg backend (files only; no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(plt: Any, fig: Any, path: Path, title: str, lines: list[Any]) -> Path:
    """Title, the legend in a row just below its lines (never over the data), the axes below
    it; saved and closed."""
    height = fig.get_figheight()
    legend_at = 1.0 - (0.3 + 0.2 * (title.count("\n") + 1)) / height  # a title line is about 0.2 in
    fig.tight_layout(rect=(0, 0, 1, legend_at - 0.3 / height))  # first: it would make room for the title again
    fig.suptitle(title)
    fig.legend(handles=lines, loc="upper center", ncol=max(1, len(lines)), bbox_to_anchor=(0.5, legend_at),
               frameon=False)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def default_window(traces: list[Trace], seconds: float = 3.0) -> tuple[float, float]:
    """A ``seconds`` window in the middle of the shortest run: 1 kHz traces over a whole
    drive are a solid band, a few seconds show the waveforms."""
    end = min(float(tr.t[-1]) for tr in traces if tr.t.size)
    start = max(min(float(tr.t[0]) for tr in traces if tr.t.size), end / 2 - seconds / 2)
    return start, min(end, start + seconds)


def plot_time_series(traces: list[Trace], path: Path, window: tuple[float, float] | None = None,
                     title: str = "Time responses") -> Path:
    """The four outputs (and the coefficients, when a trace has them) against sim time."""
    plt = pyplot()
    t0, t1 = window or default_window(traces)
    with_coeff = [tr for tr in traces if tr.coefficients.size]
    dampers = with_coeff[0].dampers if with_coeff else ()
    rows = 4 + len(dampers)
    fig, axes = plt.subplots(rows, 1, figsize=(8, 1.9 * rows + 0.8), sharex=True)
    lines = []
    for o, (name, long, scale, unit, _) in enumerate(_OUTPUTS):
        ax = axes[o]
        for tr in traces:
            inside = (tr.t >= t0) & (tr.t <= t1)
            (line,) = ax.plot(tr.t[inside], tr.outputs[inside, o] * scale, lw=0.8, label=tr.label)
            if o == 0:
                lines.append(line)
        ax.set_ylabel(f"{name} ({unit})")
        ax.set_title(long, fontsize=9, loc="left")
    for d, damper in enumerate(dampers):
        ax = axes[4 + d]
        for tr, line in zip(traces, lines):
            if tr.coefficients.size and damper in tr.dampers:
                inside = (tr.coeff_t >= t0) & (tr.coeff_t <= t1)
                ax.step(tr.coeff_t[inside], tr.coefficients[inside, tr.dampers.index(damper)], where="post",
                        lw=0.8, color=line.get_color())
        ax.set_ylabel("c (N s/m)")
        ax.set_title(f"{damper} damper: coefficient applied", fontsize=9, loc="left")
    for ax in axes:
        ax.ticklabel_format(axis="both", useOffset=False, style="plain")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("sim time (s)")
    axes[-1].set_xlim(t0, t1)
    return _finish(plt, fig, path, f"{title}\nwindow {t0:.2f}-{t1:.2f} s of sim time", lines)


def plot_psd(traces: list[Trace], path: Path, title: str = "PSD of the responses") -> Path:
    """One-sided Welch PSD (Hann, 10 s segments or half a shorter run, 50 % overlap) of the four
    outputs, in SI, over 0.1-50 Hz."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(9, 6.8))
    lines = []
    lo, hi = PSD_BAND_HZ
    for o, (name, long, _, _, psd_unit) in enumerate(_OUTPUTS):
        ax = axes.flat[o]
        shown = []
        for tr in traces:
            if tr.t.size < 16:
                continue
            rate = 1.0 / float(np.median(np.diff(tr.t)))
            f, p = welch_psd(tr.outputs[:, o], rate, segment_seconds=min(PSD_SEGMENT_S, tr.t.size / rate / 2))
            band = (f >= lo) & (f <= hi)
            (line,) = ax.loglog(f[band], p[band], lw=0.9, label=tr.label)
            shown.append(p[band])
            if o == 0:
                lines.append(line)
        if shown and all(s.size for s in shown):
            ax.set_ylim(min(float(np.min(s)) for s in shown) / 3, max(float(np.max(s)) for s in shown) * 3)
        ax.set_xlim(lo, hi)
        ax.set_title(f"{name}: {long}", fontsize=9, loc="left")
        ax.set_ylabel(f"PSD ({psd_unit})")
        ax.set_xlabel("frequency (Hz)")
        ax.grid(alpha=0.3, which="both")
    seconds = min([PSD_SEGMENT_S] + [tr.t.size * float(np.median(np.diff(tr.t))) / 2
                                     for tr in traces if tr.t.size >= 16])
    return _finish(plt, fig, path, f"{title}\nWelch, Hann, {seconds:.3g} s segments ({1 / seconds:.2g} Hz resolution), "
                   "whole run", lines)


def plot_timing(labels: list[str], latencies_us: list[Array], ages: list[dict[int, int]], path: Path) -> Path:
    """Histograms of the command latency (us, from the recorder's arrival times) and of the
    age of the command the plant applied (steps), one series per run."""
    plt = pyplot()
    from matplotlib.ticker import MaxNLocator

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    top = max([float(np.percentile(x, 99.9)) for x in latencies_us if x.size] or [1000.0])
    bins = np.linspace(0.0, max(top, 1.0), 80)
    handles = []
    for label, lat in zip(labels, latencies_us):
        if lat.size:
            _, _, patches = left.hist(np.minimum(lat, bins[-1]), bins=bins, histtype="step", lw=1.0, label=label)
            handles.append(patches[0])
    left.set_yscale("log")
    left.set_xlabel("command latency (µs; the last bin holds everything above)")
    left.set_ylabel("states")
    left.set_title("state published to its answer arriving (recorder clock)", fontsize=9, loc="left")
    width = 0.8 / max(len(labels), 1)
    for i, (label, counts) in enumerate(zip(labels, ages)):
        bars = np.zeros(AGE_BARS + 1)
        for age, n in counts.items():
            bars[min(age, AGE_BARS)] += n
        shown = np.flatnonzero(bars)
        if shown.size:
            right.bar(shown + (i - (len(labels) - 1) / 2) * width, bars[shown], width, label=label)
    right.set_yscale("log")
    right.xaxis.set_major_locator(MaxNLocator(integer=True))
    right.set_xlim(-0.6, AGE_BARS + 0.6)
    right.set_xticks(range(AGE_BARS + 1), ["none", *map(str, range(1, AGE_BARS)), f"≥{AGE_BARS}"])
    right.set_xlabel("age of the command applied (steps of 1 ms; none: no command yet)")
    right.set_ylabel("plant steps")
    right.set_title("the plant's per-step record (/iwm/applied)", fontsize=9, loc="left")
    for ax in (left, right):
        ax.grid(alpha=0.3)
    fig.legend(handles=handles or None, labels=labels, loc="upper center", ncol=max(1, len(labels)), frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_series_csv(trace: Trace, path: Path) -> Path:
    """The run's outputs (and the coefficients applied at the same sim times, when known)
    as CSV, one row per sample, SI units in the header."""
    coeff = None
    if trace.coefficients.size:
        index = np.clip(np.searchsorted(trace.coeff_t, trace.t - 1e-12), 0, len(trace.coeff_t) - 1)
        coeff = trace.coefficients[index]
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        units = {"SMA": "m/s^2", "TD": "m", "SD": "m", "MGD": "m", "heave_acc": "m/s^2", "pitch_acc": "rad/s^2",
                 "roll_acc": "rad/s^2", "seat_acc": "m/s^2"}

        def unit(name: str) -> str:  # fl.SMA: a corner's SMA
            return units[name.split(".")[-1]].replace("/", "_per_").replace("^2", "2")

        writer.writerow(["t_s", *(f"{n}_{unit(n)}" for n in trace.names),
                         *(f"c_{d}_Ns_per_m" for d in (trace.dampers if coeff is not None else ()))])
        for i in range(trace.t.size):
            row = [f"{trace.t[i]:.6f}", *(f"{v:.9g}" for v in trace.outputs[i])]
            if coeff is not None:
                row += [f"{v:.9g}" for v in coeff[i]]
            writer.writerow(row)
    return path
