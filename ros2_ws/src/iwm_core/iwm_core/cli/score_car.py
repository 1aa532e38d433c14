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

from iwm_core.bag.read import BagScore
from iwm_core.physics.car import BODY_MODES, CORNERS
from iwm_core.physics.comfort import ride_comfort
from iwm_core.physics.models import OUTPUT_NAMES

__all__ = ["car_block", "car_improvements", "car_lines"]

BODY = (*(f"{m}_acc" for m in BODY_MODES), "seat_acc")
BODY_UNITS = {"heave_acc": "m/s^2", "pitch_acc": "rad/s^2", "roll_acc": "rad/s^2", "seat_acc": "m/s^2"}


def car_block(s: BagScore) -> dict[str, Any] | None:
    """A full car's per-corner, body and comfort figures of a scored bag (None for a quarter car)."""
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


def car_improvements(reference: dict[str, Any], other: dict[str, Any]) -> dict[str, Any]:
    """Per corner, body output and a_v: 100 (1 - other / reference), positive = better."""
    def imp(a: float, b: float) -> float:
        return 100.0 * (1.0 - b / a) if a else float("nan")

    out: dict[str, Any] = {
        "corners": {c: {o: imp(reference["corners"][c][o], other["corners"][c][o]) for o in OUTPUT_NAMES}
                    for c in CORNERS},
        "body": {b: imp(reference["body"][b], other["body"][b]) for b in BODY}}
    if reference["comfort"] and other["comfort"]:
        out["a_v"] = imp(reference["comfort"]["a_v"], other["comfort"]["a_v"])
    return out


def car_lines(d: dict[str, Any]) -> list[str]:
    """The car's lines under its bag's header."""
    car = d["car"]
    lines = [f"  {'corner':<7}{'SMA m/s^2':>10}{'TD mm':>9}{'SD mm':>9}{'MGD um':>9}"]
    for c in CORNERS:
        r = car["corners"][c]
        lines.append(f"  {c:<7}{r['SMA']:>10.4f}{1e3 * r['TD']:>9.3f}{1e3 * r['SD']:>9.3f}{1e6 * r['MGD']:>9.2f}")
    b = car["body"]
    lines.append(f"  body: heave {b['heave_acc']:.4f} m/s^2, pitch {b['pitch_acc']:.4f} rad/s^2, roll "
                 f"{b['roll_acc']:.4f} rad/s^2; seat {b['seat_acc']:.4f} m/s^2")
    cf = car["comfort"]
    if cf:
        w = cf["weighted_rms"]
        lines.append(f"  ISO 2631-1 seat: Wk vertical {w['vertical']:.4f} m/s^2, We roll {w['roll']:.4f} and pitch "
                     f"{w['pitch']:.4f} rad/s^2; a_v {cf['a_v']:.4f} m/s^2 ({cf['comfort']}); VDV vertical "
                     f"{cf['vdv']['vertical']:.3f} m/s^1.75")
    if "car_improvement_percent" in d:
        imp = d["car_improvement_percent"]
        lines.append("  against the first bag: " + ", ".join(f"{k} {v:+.1f} %" for k, v in imp["body"].items())
                     + (f", a_v {imp['a_v']:+.1f} %" if "a_v" in imp else "") + " (positive = better)")
    return lines
