"""The laws' names, numeric ids and gain names: what a configuration, a study or a
message names a law by. Apart from ``laws`` so that naming a law does not import numba
(about 1.5 s with the compiled laws' load) where none is run: ``--help``, the road node,
the recorder, a study's spec check."""

from __future__ import annotations

__all__ = ["CLIPPED_OPTIMAL", "GAIN_NAMES", "GROUNDHOOK", "HYBRID", "LAW_IDS", "PASSIVE", "SKYHOOK"]

PASSIVE, SKYHOOK, GROUNDHOOK, HYBRID, CLIPPED_OPTIMAL = 0, 1, 2, 3, 4
LAW_IDS = {"passive": PASSIVE, "skyhook": SKYHOOK, "groundhook": GROUNDHOOK, "hybrid": HYBRID,
           "clipped-optimal": CLIPPED_OPTIMAL}
GAIN_NAMES = ("c_sp", "c_dp", "c_sky1", "c_sky2", "c_grd")
