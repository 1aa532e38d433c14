"""Every figure the project draws, in one place: ``runs`` (time series, PSD, timing and CSV of
runs and bags) and ``searches`` (tuned fronts and bounds, the matching's convergence, a
study's summary)."""

from iwm_core.plots.runs import Trace, default_window, plot_psd, plot_time_series, plot_timing, write_series_csv
from iwm_core.plots.searches import plot_bound, plot_convergence, plot_front, plot_preview, plot_study

__all__ = ["Trace", "default_window", "plot_bound", "plot_convergence", "plot_front", "plot_preview", "plot_psd",
           "plot_study", "plot_time_series", "plot_timing", "write_series_csv"]
