"""Tables 2 and 4 of the paper beside the project's numbers (radial force on).

Three project columns per value:
- stationary: exact frequency-domain RMS of the linear model, the radial force entering as
  its mean negative stiffness (spectral.stationary_rms);
- drive s1: the time-domain plant (nonlinear radial force), 10 s per road, seed 1, as
  ``simulate`` prints it;
- 20-seed: the same 10 s runs over seeds 1-20, RMS of the mean square.

Usage: python benchmarks/passive_tables.py [--seeds N]
"""

from __future__ import annotations

import argparse

import numpy as np

from iwm_core import paper
from iwm_core.physics.parameters import apply_overrides, default_parameters
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import PAPER_DRIVE, drive_profile
from iwm_core.physics.spectral import stationary_rms
from iwm_core.physics.srm import load_srm_parameters
from iwm_core.sim.simulation import run_batch, segments_for

SPEED = 60 / 3.6
KEYS = paper.OUTPUTS
PAPER_T2 = {m: tuple(v[k] for k in KEYS) for m, v in paper.TABLE2.items()}
PAPER_T4 = {key: tuple(v[k] for k in KEYS) for key, v in paper.TABLE4.items()}


def drive_rms(params, seeds: range) -> np.ndarray:  # type: ignore[no-untyped-def]
    """(n_seeds, 3 roads, 4) time-domain RMS over the paper's drive."""
    srm = load_srm_parameters()
    cfg = PlantConfig(params, srm, SPEED)
    segs = segments_for(PAPER_DRIVE, cfg.dt)
    out = []
    for seed in seeds:
        road = drive_profile(PAPER_DRIVE, SPEED, seed=seed)
        out.append(run_batch(cfg, [params], road, duration=30.0, segments=segs).segment_rms[0])
    return np.array(out)


def c_road_rms(params, seeds: range) -> np.ndarray:  # type: ignore[no-untyped-def]
    """(n_seeds, 4): 10 s of C road alone (Table 2's case)."""
    from iwm_core.physics.roads import iso8608_profile
    cfg = PlantConfig(params, load_srm_parameters(), SPEED)
    return np.array([run_batch(cfg, [params], iso8608_profile("C", 10 * SPEED, seed=s),
                               duration=10.0).overall[0] for s in seeds])


def fmt(x: float) -> str:
    return f"{x:.4g}"


def row(label: str, paper, stat, s1, many) -> str:  # type: ignore[no-untyped-def]
    cells = []
    for k in range(4):
        mean = np.sqrt(np.mean(many[:, k] ** 2))
        dev = 100 * (mean / paper[k] - 1)
        cells.append(f"{fmt(paper[k])} / {fmt(stat[k])} / {fmt(s1[k])} / {fmt(mean)} ({dev:+.1f} %)")
    return f"| {label} | " + " | ".join(cells) + " |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    seeds = range(1, parser.parse_args().seeds + 1)
    srm = load_srm_parameters()
    header = "| case | " + " | ".join(f"{k}: paper / stationary / drive s1 / {len(seeds)}-seed (dev.)"
                                     for k in KEYS) + " |"
    sep = "|---" * 5 + "|"
    print("Table 2: C road, 60 km/h, radial force on\n")
    print(header)
    print(sep)
    for model in ("traditional", "dva"):
        p = default_parameters(model)
        stat = stationary_rms([p], srm, SPEED, "C")[0]
        many = c_road_rms(p, seeds)
        print(row(model, PAPER_T2[model], stat, many[0], many))
    print("\nTable 4: DVA before/after the Table 3 parameters, drive B, C, D (10 s each)\n")
    print(header)
    print(sep)
    before = default_parameters("dva")
    after = apply_overrides(before, paper.TABLE3)
    for tag, p in (("before", before), ("after", after)):
        many = drive_rms(p, seeds)
        for r, road in enumerate("BCD"):
            stat = stationary_rms([p], srm, SPEED, road)[0]
            print(row(f"{road} {tag}", PAPER_T4[(road, tag)], stat, many[0, r], many[:, r]))


if __name__ == "__main__":
    main()
