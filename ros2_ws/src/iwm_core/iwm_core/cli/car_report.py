"""A full car's figures as ``simulate --model full_car`` and ``score`` print them: each corner's
RMS, the body's and the seat's ISO 2631-1 comfort, and the improvements against a reference."""

from __future__ import annotations

from typing import Any

from iwm_core.physics.car import BODY_MODES, CORNERS
from iwm_core.physics.models import OUTPUT_NAMES

__all__ = ["BODY", "BODY_UNITS", "car_improvements", "car_lines"]

BODY = (*(f"{m}_acc" for m in BODY_MODES), "seat_acc")
BODY_UNITS = {"heave_acc": "m/s^2", "pitch_acc": "rad/s^2", "roll_acc": "rad/s^2", "seat_acc": "m/s^2"}


def car_improvements(reference: dict[str, Any], other: dict[str, Any]) -> dict[str, Any]:
    """Per corner, body output and a_v: 100 (1 - other / reference), positive = better.

    Parameters
    ----------
    reference, other : dict
        Blocks of ``corners`` (corner -> output -> RMS), ``body`` (``BODY`` -> RMS) and
        ``comfort`` (``RideComfort.as_dict`` or None).

    Returns
    -------
    dict
        ``corners`` and ``body`` of the same shape, in %, and ``a_v`` when both have comfort.
    """
    def imp(a: float, b: float) -> float:
        return 100.0 * (1.0 - b / a) if a else float("nan")

    out: dict[str, Any] = {
        "corners": {c: {o: imp(reference["corners"][c][o], other["corners"][c][o]) for o in OUTPUT_NAMES}
                    for c in CORNERS},
        "body": {b: imp(reference["body"][b], other["body"][b]) for b in BODY}}
    if reference["comfort"] and other["comfort"]:
        out["a_v"] = imp(reference["comfort"]["a_v"], other["comfort"]["a_v"])
    return out


def car_lines(block: dict[str, Any], improvement: dict[str, Any] | None = None, against: str = "passive") -> list[str]:
    """The lines of one car run: its corners (each with its improvements, when given), body and seat.

    Parameters
    ----------
    block : dict
        As ``car_improvements`` takes.
    improvement : dict, optional
        ``car_improvements`` of this run against ``against``.
    against : str, default "passive"
        What the improvements are against, for the last line.

    Returns
    -------
    list of str
        Indented lines.
    """
    lines = [f"  {'corner':<8}{'SMA m/s^2':>11}{'TD mm':>9}{'SD mm':>9}{'MGD um':>9}"]
    for c in CORNERS:
        r = block["corners"][c]
        imp = improvement["corners"][c] if improvement else None
        tail = "" if imp is None else "   " + " ".join(f"{imp[o]:+.1f}%" for o in OUTPUT_NAMES)
        lines.append(f"  {c:<8}{r['SMA']:>11.4f}{1e3 * r['TD']:>9.3f}{1e3 * r['SD']:>9.3f}{1e6 * r['MGD']:>9.2f}{tail}")
    b, cf = block["body"], block["comfort"]
    lines.append(f"  body: heave {b['heave_acc']:.4f} m/s^2, pitch {b['pitch_acc']:.4f} rad/s^2, roll "
                 f"{b['roll_acc']:.4f} rad/s^2; seat {b['seat_acc']:.4f} m/s^2")
    if cf:
        w = cf["weighted_rms"]
        lines.append(f"  ISO 2631-1 seat: Wk vertical {w['vertical']:.4f} m/s^2, We roll {w['roll']:.4f} and pitch "
                     f"{w['pitch']:.4f} rad/s^2; a_v {cf['a_v']:.4f} m/s^2 ({cf['comfort']}); VDV vertical "
                     f"{cf['vdv']['vertical']:.3f} m/s^1.75")
    if improvement:
        lines.append(f"  against {against}: " + ", ".join(f"{k} {v:+.1f} %" for k, v in improvement["body"].items())
                     + (f", a_v {improvement['a_v']:+.1f} %" if "a_v" in improvement else "") + " (positive = better)")
    return lines
