"""The paper's published results, as reference data for reports and tests (SI units)."""

from __future__ import annotations

from iwm_core.physics.models import OUTPUT_NAMES as OUTPUTS  # the four metrics, in the tables' order

__all__ = ["OUTPUTS", "TABLE2", "TABLE3", "TABLE4", "TABLE5", "TABLE5_IMPROVEMENT"]

# Table 2: C road, 60 km/h. SMA (m/s^2), TD, SD, MGD (m).
TABLE2: dict[str, dict[str, float]] = {
    "traditional": {"SMA": 1.4967, "TD": 0.0039, "SD": 0.0085, "MGD": 9.1269e-05},
    "dva": {"SMA": 1.1740, "TD": 0.0032, "SD": 0.0082, "MGD": 2.5363e-05},
}

# Table 3: optimised suspension and absorber parameters (N/m, N s/m).
TABLE3: dict[str, float] = {"k_s": 23192.0, "c_s": 1680.0, "k_d": 43179.0, "c_d": 1440.0}

# Table 4: DVA model before/after optimisation on B, C, D roads at 60 km/h.
TABLE4: dict[tuple[str, str], dict[str, float]] = {
    ("B", "before"): {"SMA": 0.587, "TD": 0.0016, "SD": 0.0041, "MGD": 1.2648e-05},
    ("B", "after"): {"SMA": 0.5323, "TD": 0.0015, "SD": 0.0047, "MGD": 1.0993e-05},
    ("C", "before"): {"SMA": 1.1740, "TD": 0.0032, "SD": 0.0082, "MGD": 2.5363e-05},
    ("C", "after"): {"SMA": 1.0646, "TD": 0.0031, "SD": 0.0093, "MGD": 2.2082e-05},
    ("D", "before"): {"SMA": 2.3985, "TD": 0.0065, "SD": 0.0164, "MGD": 5.0905e-05},
    ("D", "after"): {"SMA": 2.1293, "TD": 0.0061, "SD": 0.0187, "MGD": 4.4088e-05},
}

# Table 5: hybrid control against the optimised passive system, C road, 60 km/h.
TABLE5: dict[str, dict[str, float]] = {
    "passive": {"SMA": 1.0646, "TD": 0.0031, "SD": 0.0093, "MGD": 2.2082e-05},
    "hybrid": {"SMA": 0.6942, "TD": 0.0029, "SD": 0.0083, "MGD": 1.6383e-05},
}
TABLE5_IMPROVEMENT: dict[str, float] = {"SMA": 34.79, "TD": 6.45, "MGD": 25.81, "SD": 10.75}  # %
