"""The full car's laws over passive, offline: each corner, the body and the seat's ISO 2631-1
comfort, on ISO 8608 tracks (Ammon's coherence, the rear wheels a wheelbase behind).

    python benchmarks/full_car.py [--road C] [--speed 60] [--duration 60] [--seeds 1 2 3]
                                  [--laws hybrid modal-skyhook]

Every law runs on the same tracks as passive (the Table 3 design at each corner, the shipped
gains of config/gains.yaml, the radial force on); the RMS are over all seeds (mean squares
averaged), the improvements 100 (1 - law / passive) %. Prints Markdown tables.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from iwm_core import paper
from iwm_core.control.gains import load_gains
from iwm_core.physics.car import BODY_MODES, CORNERS, CarGeometry
from iwm_core.physics.comfort import SEAT_AXES, comfort_class
from iwm_core.physics.models import OUTPUT_NAMES
from iwm_core.physics.tracks import track_pair
from iwm_core.sim.car_simulation import CarConfig, car_output_names, run_car
from iwm_core.sim.scenario import Scenario, for_law, plant_and_limits


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--road", default="C")
    p.add_argument("--speed", type=float, default=60.0, help="km/h")
    p.add_argument("--duration", type=float, default=60.0, help="s per seed")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--laws", nargs="+", default=["hybrid", "modal-skyhook"])
    args = p.parse_args()
    start = time.perf_counter()
    corner, _ = plant_and_limits(Scenario(road=args.road, speed_kmh=args.speed), dict(paper.TABLE3))
    geometry = CarGeometry()
    gains = load_gains().vector()
    names = car_output_names()
    squares: dict[str, list[np.ndarray]] = {}
    comfort: dict[str, list[dict[str, float]]] = {}
    for seed in args.seeds:
        tracks = track_pair(args.road, args.duration * corner.speed, seed=seed, track=geometry.track,
                            wheelbase=geometry.wheelbase)
        for law in ("passive", *args.laws):
            plant = for_law(corner, "hybrid" if law == "modal-skyhook" else law)
            car = CarConfig.uniform(geometry, plant)
            result = run_car(car, tracks, args.duration, law=law, gains=gains if law != "passive" else ())
            squares.setdefault(law, []).append(result.overall ** 2)
            c = result.comfort()
            comfort.setdefault(law, []).append({**c.weighted_rms, "a_v": c.a_v, "vdv": c.vdv["vertical"]})
    rms = {law: dict(zip(names, np.sqrt(np.mean(v, axis=0)))) for law, v in squares.items()}
    seat = {law: {k: float(np.sqrt(np.mean([c[k] ** 2 for c in v]))) for k in v[0]} for law, v in comfort.items()}
    print(f"full car, road {args.road}, {args.speed:g} km/h, {len(args.seeds)} seeds x {args.duration:g} s, Table 3 "
          f"corners, gains config/gains.yaml ({time.perf_counter() - start:.1f} s)\n")
    print("| law | corner | SMA m/s² | TD mm | SD mm | MGD µm | SMA % | TD % | SD % | MGD % |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    scale = {"SMA": 1.0, "TD": 1e3, "SD": 1e3, "MGD": 1e6}
    for law in ("passive", *args.laws):
        for c in CORNERS:
            vals = [rms[law][f"{c}.{o}"] for o in OUTPUT_NAMES]
            imps = ["" if law == "passive" else f"{100 * (1 - v / rms['passive'][f'{c}.{o}']):+.1f}"
                    for v, o in zip(vals, OUTPUT_NAMES)]
            cells = " | ".join(f"{v * scale[o]:.4g}" for v, o in zip(vals, OUTPUT_NAMES))
            print(f"| {law} | {c} | {cells} | {' | '.join(imps)} |")
    print("\n| law | heave m/s² | pitch rad/s² | roll rad/s² | seat m/s² | seat a_v m/s² (Wk, We roll/pitch) | "
          "VDV m/s^1.75 | comfort (ISO 2631-1 C.2.3) | a_v % |")
    print("|---|---|---|---|---|---|---|---|---|")
    body = [f"{m}_acc" for m in BODY_MODES] + ["seat_acc"]
    for law in ("passive", *args.laws):
        def cell(b: str, law: str = law) -> str:
            return f"{rms[law][b]:.4f}" + (
                "" if law == "passive" else f" ({100 * (1 - rms[law][b] / rms['passive'][b]):+.1f} %)")

        vals = " | ".join(cell(b) for b in body)
        a_v = seat[law]["a_v"]
        imp = "" if law == "passive" else f"{100 * (1 - a_v / seat['passive']['a_v']):+.1f}"
        print(f"| {law} | {vals} | {a_v:.4f} | {seat[law]['vdv']:.3f} | {comfort_class(a_v)} | {imp} |")
    axes = ", ".join(f"{axis} {w} k {k}" for axis, w, k in SEAT_AXES)
    print(f"\n(seat axes: {axes}; VDV of the vertical axis over one seed's run, RMS over the seeds)")


if __name__ == "__main__":
    main()
