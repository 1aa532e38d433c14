"""``score`` of a full car's bag (beyond the paper): each corner, the body and the seat's comfort.

The bag's outputs are ``car_output_names``: the table gives each corner's SMA, TD, SD, MGD,
the body's heave, pitch and roll accelerations, and the driver's seat's ISO 2631-1 comfort
(``physics.comfort``: Wk vertical, We roll and pitch, a_v, VDV, the comfort class). The
quarter car's columns of ``score`` hold the corners pooled (each output's mean square over the
four corners, its root), so the bags of a car compare as a quarter car's do.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from iwm_bag.scoring import BagScore
from iwm_core.cli.car_report import BODY, BODY_UNITS, car_improvements
from iwm_core.cli.car_report import car_lines as report_lines
from iwm_core.physics.car import CORNERS
from iwm_core.physics.comfort import ride_comfort
from iwm_core.physics.models import OUTPUT_NAMES

__all__ = ["car_block", "car_improvements", "car_lines"]


def car_block(s: BagScore) -> dict[str, Any] | None:
    """A full car's per-corner, body and comfort figures of a scored bag (None for a quarter car).

    Parameters
    ----------
    s : BagScore
        A scored bag.

    Returns
    -------
    dict or None
        Per corner TD, SD, MGD and SMA (m, m/s²), the body's accelerations, the seat's comfort.
    """
    run = s.run
    if run is None or not run.full_car or not s.outputs:
        return None
    names = run.output_names
    dt = float(np.median(np.diff(run.t))) if run.t.size > 1 else 1e-3
    column = {n: run.outputs[:, i] for i, n in enumerate(names)}
    comfort = ride_comfort(column["seat_acc"], column["roll_acc"], column["pitch_acc"], dt) if run.t.size > 1 else None
    return {"corners": {c: {o: s.outputs[f"{c}.{o}"] for o in OUTPUT_NAMES} for c in CORNERS},
            "body": {b: s.outputs[b] for b in BODY}, "body_units": BODY_UNITS,
            "comfort": comfort.as_dict() if comfort is not None else None}


def car_lines(d: dict[str, Any]) -> list[str]:
    """The car's lines under its bag's header (``car_report.car_lines``).

    Parameters
    ----------
    d : dict
        ``car_block``'s figures.

    Returns
    -------
    list of str
        The lines.
    """
    return report_lines(d["car"], d.get("car_improvement_percent"), "the first bag")
