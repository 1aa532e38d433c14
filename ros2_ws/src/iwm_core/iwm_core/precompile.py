"""Compile the numba kernels once, at set-up, into numba's on-disk cache.

    python -m iwm_core.precompile

A fresh install otherwise compiles them in the first process that runs one: the first
plant node took 8.3 s to be ready instead of 2.1 s, the first controller 3.2 s instead of
1.6 s (``benchmarks/startup.py`` with an empty ``NUMBA_CACHE_DIR``). ``scripts/setup``
runs this after every build; it compiles what the nodes call (the plant's step and
outputs, the laws called from Python) and the whole-run kernel of the offline commands,
with the argument types they use, and the full car's run loop.
"""

from __future__ import annotations

import time

import numpy as np

from iwm_core.control import laws
from iwm_core.control.law_ids import LAW_IDS
from iwm_core.control.spec import Control
from iwm_core.physics.plant import Plant
from iwm_core.sim.scenario import node_plant_config
from iwm_core.sim.simulation import run


def main() -> None:
    start = time.perf_counter()
    config = node_plant_config("dva", "", 60.0, radial_force=True)
    plant = Plant(config)
    plant.warm_up()
    arrays = plant.arrays
    n = arrays.inv_mass.size
    out, push = np.zeros(arrays.passive.size), np.zeros(arrays.passive.size)
    laws.command_dampers(LAW_IDS["hybrid"], np.zeros(5), np.zeros(n), np.zeros(n), 0.0, arrays.idx,
                         arrays.passive, arrays.c_min, arrays.c_max, out, push)
    # the full-state laws' calls from the controller: with the preview term, and the next step's command
    gains = np.zeros(2 * (2 * n + 1) + 2 * n * (2 * n + 4))
    laws.command_dampers(LAW_IDS["preview"], gains, np.zeros(n), np.zeros(n), 0.0, arrays.idx, arrays.passive,
                         arrays.c_min, arrays.c_max, out, push, np.zeros(out.size))
    laws.command_next(LAW_IDS["preview"], gains, np.zeros(n), np.zeros(n), 0.0, 0.0, arrays.idx, arrays.passive,
                      arrays.c_min, arrays.c_max, out, np.zeros(out.size), np.zeros(out.size))
    run(config, np.zeros(11), duration=0.01, control=Control())
    from iwm_core.physics.car import CarGeometry
    from iwm_core.sim.car_simulation import CarConfig, run_car_inputs

    run_car_inputs(CarConfig.uniform(CarGeometry(), config), np.zeros((4, 11)), law="hybrid",
                   gains=(0.0,) * 5)  # the full car's run loop (simulate --model full_car)
    print(f"precompile: numba kernels cached in {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
