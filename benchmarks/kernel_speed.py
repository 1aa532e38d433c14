"""Integrator speed: simulated seconds per wall second, against a solve_ivp baseline.

Prints, after a warm-up (JIT compile and cache load):
- one 30 s drive (30,000 steps, radial force on), DVA model;
- a batch of 200 parameter sets x 30 s;
- scipy.integrate.solve_ivp (RK45, rtol 1e-6, outputs every 1 ms) on the same model and
  road, per candidate, timed over a few candidates and scaled to 200.
The batch is timed ``--repeats`` times (best of them, and its rate in candidate-steps per
second). Targets: single run < 0.1 s, batch of 200 < 1 s on 2 cores (issue 2); batch
>= 18 M candidate-steps/s (issue 20).

Usage: python benchmarks/kernel_speed.py [--baseline-candidates N (0: no baseline)] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numba
import numpy as np
from scipy.integrate import solve_ivp

from iwm_core.physics.indices import ROTOR, STATOR
from iwm_core.physics.parameters import default_parameters
from iwm_core.physics.plant import KernelArrays, PlantConfig
from iwm_core.physics.roads import PAPER_DRIVE, drive_profile
from iwm_core.physics.srm import load_srm_parameters
from iwm_core.sim.simulation import run, run_batch, segments_for

SPEED = 60 / 3.6
DURATION = 30.0


def solve_ivp_run(cfg: PlantConfig, road: np.ndarray) -> float:
    """Straightforward baseline: the same equations as a numpy right-hand side."""
    model = cfg.model
    a = KernelArrays.from_config(cfg)
    k = model.stiffness_matrix()
    inc = model.damper_incidence
    damping = (inc.T * model.damper_coefficients) @ inc
    f_road = model.road_force_vector()
    minv = 1 / model.mass_vector
    n = model.n_dof
    rot, sta = a.idx[ROTOR], a.idx[STATOR]
    times = np.arange(road.size) * cfg.dt
    samples = a.radial_weights.shape[1]

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        x, v = y[:n], y[n:]
        z = np.interp(t, times, road)
        force = f_road * z - k @ x - damping @ v
        eps = x[rot] - x[sta]  # the SRM's radial pull as the kernel's tables give it (eqs. 17-18)
        weights = a.radial_weights[:, int(a.tab_rate * t) % samples]
        pull = float(np.sum(weights * eps / (a.gap ** 2 - eps ** 2 * a.radial_c2)))
        force[rot] += pull
        force[sta] -= pull
        return np.concatenate([v, minv * force])

    sol = solve_ivp(rhs, (0, DURATION), np.zeros(2 * n), t_eval=times[:-1], rtol=1e-6, atol=1e-9)
    return float(np.sqrt(np.mean((sol.y[0] - sol.y[3]) ** 2)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-candidates", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    params = default_parameters("dva")
    cfg = PlantConfig(params, load_srm_parameters(), SPEED)
    road = drive_profile(PAPER_DRIVE, SPEED, seed=1)
    segs = segments_for(PAPER_DRIVE, cfg.dt)
    candidates = [replace(params, c_s=c, k_d=kd) for c, kd in
                  zip(np.linspace(1000, 3500, 200), np.linspace(3e4, 7e4, 200))]
    run(cfg, road, duration=DURATION, segments=segs)  # warm-up
    run_batch(cfg, candidates[:2], road, duration=DURATION, segments=segs)

    t0 = time.perf_counter()
    reps = 20
    for _ in range(reps):
        run(cfg, road, duration=DURATION, segments=segs, record=False)
    single = (time.perf_counter() - t0) / reps
    def batch_times() -> list[float]:
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            run_batch(cfg, candidates, road, duration=DURATION, segments=segs)
            times.append(time.perf_counter() - t0)
        return times

    batches = batch_times()
    batch = min(batches)
    rate = 200 * 30000 / batch
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    alone = batch_times()
    numba.set_num_threads(threads)

    print(f"{'case':<44}{'wall s':>10}{'sim s / wall s':>16}")
    print(f"{'one 30 s drive (30,000 steps), numba RK4':<44}{single:>10.4f}{DURATION / single:>16.0f}")
    print(f"{'200 sets x 30 s, numba RK4 batched':<44}{batch:>10.3f}{200 * DURATION / batch:>16.0f}")
    if args.baseline_candidates > 0:
        samples = road.sample(SPEED, cfg.dt, 30000)
        t0 = time.perf_counter()
        for p in candidates[: args.baseline_candidates]:
            solve_ivp_run(replace(cfg, params=p), samples)
        ivp_each = (time.perf_counter() - t0) / args.baseline_candidates
        print(f"{'one 30 s drive, solve_ivp RK45 (baseline)':<44}{ivp_each:>10.3f}{DURATION / ivp_each:>16.1f}")
        print(f"{'200 sets x 30 s, solve_ivp (scaled)':<44}{200 * ivp_each:>10.1f}{DURATION / ivp_each:>16.1f}")
        print(f"speed-up over solve_ivp: single {ivp_each / single:.0f}x, batch {200 * ivp_each / batch:.0f}x")
    print(f"batch: {rate / 1e6:.2f} M candidate-steps/s on {threads} threads, best of {args.repeats} "
          f"({', '.join(f'{t:.3f}' for t in batches)} s); on 1 thread {200 * 30000 / min(alone) / 1e6:.2f} M "
          f"({min(alone) / batch:.2f}x the time; see benchmarks/simd_cores.py)")
    print(f"targets: single < 0.1 s: {'met' if single < 0.1 else 'MISSED'}; "
          f"batch < 1 s: {'met' if batch < 1.0 else 'MISSED'}; "
          f">= 18 M candidate-steps/s: {'met' if rate >= 18e6 else 'MISSED'}")


if __name__ == "__main__":
    main()
