"""Are the quarter car's hybrid gains good on the full car? The hybrid's five gains searched on
the car itself, then both sets checked on fresh roads.

    python benchmarks/car_gains.py [--duration 30] [--evaluations 150] [--check-seeds 4]
                                   [--check-duration 60]

The search: Nelder-Mead in log space from the shipped gains (config/gains.yaml, tuned on the
quarter car), on the tuning road (C, 60 km/h, seed 1, ``--duration`` s), maximising the tuner's
rule (``tuning.rule_score`` "closest": the worst ratio of the improvements over passive to the
paper's Table 5), the car's SMA, TD, SD and MGD pooled over its four corners (each output's mean
square over the corners, its root). The check: both gain sets on ``--check-seeds`` fresh C roads
(seeds 1001...), the RMS over the seeds (mean squares averaged), each corner, the seat's ISO
2631-1 a_v. Prints Markdown; every run is ``run_car`` (simulated).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import minimize

from iwm_core import paper
from iwm_core.control.gains import load_gains
from iwm_core.control.law_ids import GAIN_NAMES
from iwm_core.optimize.tuning import rule_score
from iwm_core.physics.car import CORNERS
from iwm_core.physics.models import OUTPUT_NAMES
from iwm_core.physics.roads import DriveSegment
from iwm_core.physics.tracks import CarTracks, drive_tracks
from iwm_core.sim.car_scenario import car_for_law
from iwm_core.sim.car_simulation import CarConfig, CarRun, CarRunResult, run_car, run_cars
from iwm_core.sim.scenario import Scenario


def pooled(result: CarRunResult) -> np.ndarray:
    """SMA, TD, SD, MGD mean squares pooled over the corners."""
    return np.array([np.mean([result.rms(f"{c}.{o}") ** 2 for c in CORNERS]) for o in OUTPUT_NAMES])


def tracks_for(car: CarConfig, seed: int, duration: float) -> CarTracks:
    return drive_tracks((DriveSegment("C", duration),), car.speed, seed=seed, track=car.geometry.track,
                        wheelbase=car.geometry.wheelbase)


def check(cars: dict[str, CarConfig], gains: dict[str, np.ndarray], seeds: list[int], duration: float) -> None:
    labels = ["passive", *gains]
    runs, keys = [], []
    for seed in seeds:
        tracks = tracks_for(cars["passive"], seed, duration)
        for label in labels:
            law = "passive" if label == "passive" else "hybrid"
            runs.append(CarRun(cars[law], tracks, duration, None, law, tuple(gains.get(label, ()))))
            keys.append(label)
    results = run_cars(runs)
    squares = {label: np.mean([pooled(r) for k, r in zip(keys, results) if k == label], axis=0) for label in labels}
    corner_sq = {label: {c: np.mean([[r.rms(f"{c}.{o}") ** 2 for o in OUTPUT_NAMES] for k, r in zip(keys, results)
                                     if k == label], axis=0) for c in CORNERS} for label in labels}
    a_v = {label: float(np.sqrt(np.mean([r.comfort().a_v ** 2 for k, r in zip(keys, results) if k == label])))
           for label in labels}
    print(f"\nfresh roads: {len(seeds)} C roads of {duration:g} s (seeds {seeds[0]}-{seeds[-1]}), improvement over "
          "passive (%), the corners pooled, then each corner\n")
    print("| gains | SMA | TD | SD | MGD | worst ratio to Table 5 | seat a_v m/s² (passive "
          f"{a_v['passive']:.3f}) | fl / fr / rl / rr worst ratio |")
    print("|---|---|---|---|---|---|---|---|")
    for label in gains:
        imp = 100 * (1 - np.sqrt(squares[label] / squares["passive"]))
        per_corner = [float(rule_score(100 * (1 - np.sqrt(corner_sq[label][c] / corner_sq["passive"][c])),
                                       "closest")[0]) for c in CORNERS]
        print(f"| {label} | " + " | ".join(f"{v:+.1f}" for v in imp)
              + f" | {float(rule_score(imp, 'closest')[0]):.3f} | {a_v[label]:.3f} "
              f"({100 * (1 - a_v[label] / a_v['passive']):+.1f} %) | "
              + " / ".join(f"{v:.3f}" for v in per_corner) + " |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=30.0, help="s of the tuning road (C, seed 1)")
    p.add_argument("--evaluations", type=int, default=150, help="Nelder-Mead function evaluations")
    p.add_argument("--check-seeds", type=int, default=4, help="fresh C roads (seeds 1001...)")
    p.add_argument("--check-duration", type=float, default=60.0, help="s per fresh road")
    args = p.parse_args()
    start = time.perf_counter()
    scenario = Scenario(road="C", duration=args.duration, seed=1)
    cars = {law: car_for_law(scenario, dict(paper.TABLE3), law) for law in ("passive", "hybrid")}
    tracks = tracks_for(cars["passive"], 1, args.duration)
    base = pooled(run_car(cars["passive"], tracks, args.duration))
    shipped = np.array(load_gains().vector())

    def score(log_gains: np.ndarray) -> float:
        result = run_car(cars["hybrid"], tracks, args.duration, law="hybrid", gains=tuple(np.exp(log_gains)))
        if result.status != 0:
            return 1e3
        return -float(rule_score(100 * (1 - np.sqrt(pooled(result) / base)), "closest")[0])

    first = -score(np.log(shipped))
    found = minimize(score, np.log(shipped), method="Nelder-Mead",
                     options={"maxfev": args.evaluations, "initial_simplex": None, "xatol": 1e-3, "fatol": 1e-4})
    tuned = np.exp(found.x)
    print(f"full car, hybrid gains searched on the car: C road, 60 km/h, seed 1, {args.duration:g} s, "
          f"{found.nfev} evaluations ({time.perf_counter() - start:.1f} s)\n")
    print("| gains | " + " | ".join(f"{n} N s/m" for n in GAIN_NAMES) + " | worst ratio, tuning road |")
    print("|---|" + "---|" * len(GAIN_NAMES) + "---|")
    print("| quarter car's (shipped) | " + " | ".join(f"{v:.1f}" for v in shipped) + f" | {first:.3f} |")
    print("| tuned on the car | " + " | ".join(f"{v:.1f}" for v in tuned) + f" | {-found.fun:.3f} |")
    check(cars, {"quarter car's (shipped)": shipped, "tuned on the car": tuned},
          list(range(1001, 1001 + args.check_seeds)), args.check_duration)
    print(f"\n({time.perf_counter() - start:.1f} s in all)")


if __name__ == "__main__":
    main()
