"""The batch kernel against an earlier commit's, in one process: the ratio the noisy VM allows.

Extracts ``physics/kernel.py`` and ``control/laws.py`` of ``--base`` (git; a revision before the closed
loop moved to ``sim/batch_kernel.py``, 2026-12-24) into a temporary
folder, compiles both kernels, and times the same batch (``--candidates`` copies of the
paper's Table 3 design, ``--duration`` s of C road, one law) alternately, best of
``--repeats``. Prints both rates, the time ratio (new / base) and whether the RMS sums are
bit-equal.

Usage: python benchmarks/kernel_ab.py [--base fabfd0b] [--law hybrid] [--candidates 200]
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numpy as np

from iwm_core import paper
from iwm_core.control.gains import default_gains_file, load_gains, make_control
from iwm_core.physics.parameters import apply_overrides, default_parameters
from iwm_core.physics.plant import KernelArrays, PlantConfig
from iwm_core.physics.roads import iso8608_profile
from iwm_core.physics.srm import load_srm_parameters
from iwm_core.sim import batch_kernel as new_kernel
from iwm_core.sim.scenario import for_law
from iwm_core.sim.simulation import _batch_physics, _stack

TOP = Path(__file__).resolve().parents[1]
CORE = "ros2_ws/src/iwm_core/iwm_core"


def base_kernel(rev: str, folder: Path) -> ModuleType:
    """``rev``'s kernel, importing ``rev``'s laws (both renamed into ``folder``)."""
    for name, path in (("base_laws", f"{CORE}/control/laws.py"), ("base_kernel", f"{CORE}/physics/kernel.py")):
        text = subprocess.run(["git", "-C", str(TOP), "show", f"{rev}:{path}"], check=True, capture_output=True,
                              text=True).stdout
        text = text.replace("from iwm_core.control.laws import", "from base_laws import")
        (folder / f"{name}.py").write_text(text, encoding="utf-8")
    sys.path.insert(0, str(folder))
    return importlib.import_module("base_kernel")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="fabfd0b")
    ap.add_argument("--law", default="hybrid",
                    choices=("passive", "skyhook", "groundhook", "hybrid", "clipped-optimal"))
    ap.add_argument("--candidates", type=int, default=200)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    config = for_law(PlantConfig(apply_overrides(default_parameters("dva"), paper.TABLE3), load_srm_parameters(),
                                 60 / 3.6), args.law)
    n_steps, b = int(round(args.duration / config.dt)), args.candidates
    roads = iso8608_profile("C", args.duration * config.speed, seed=1).sample(config.speed, config.dt, n_steps)[None]
    arrays = [KernelArrays.from_config(config)] * b
    control = make_control(args.law, load_gains(default_gains_file(args.law)), config)
    n = arrays[0].inv_mass.size
    gains = np.tile(np.array(control.gains or (0.0,)), (b, 1))
    laws = np.full(b, control.law, np.int64)
    physics = _batch_physics(arrays)

    def timed(mod: ModuleType) -> tuple[float, np.ndarray]:
        extras = len(mod.BatchControl._fields) - 6  # a newer kernel's optional arrays, empty (preview, late, lag)
        optional = [np.zeros((0, 1, 3)), np.zeros((0, 0), np.uint8), np.zeros(b)][:extras]
        ctrl = mod.BatchControl(laws, gains, 0, _stack(arrays, "passive"), _stack(arrays, "c_min"),
                                _stack(arrays, "c_max"), *optional)
        sums = np.zeros((b, 1, 4))
        empty = [np.zeros((b, 0, 4)), np.zeros((b, 0, 2))]
        fields = mod.BatchRecord._fields
        extra = [np.zeros((b, 0, 2))] * (len(fields) - 6)  # the record's later per-step arrays, unrecorded
        record = mod.BatchRecord(np.array([n_steps], np.int64), sums, *empty, *extra, np.zeros(b, np.int64),
                                 np.zeros(b, np.int64))
        args = [np.zeros((b, 2 * n)), roads, np.zeros(b, np.int64), config.dt, physics, ctrl, record]
        if "block" in inspect.signature(mod.run_batch.py_func).parameters:  # the kernel in blocks of lanes
            args.append(mod.block_size(b))
        start = time.perf_counter()
        mod.run_batch(*args)
        return time.perf_counter() - start, sums

    with tempfile.TemporaryDirectory() as tmp:
        old = base_kernel(args.base, Path(tmp))
        timed(old), timed(new_kernel)  # compile (or load the cache)
        old_t, new_t = [], []
        for _ in range(args.repeats):
            t, old_sums = timed(old)
            old_t.append(t)
            t, new_sums = timed(new_kernel)
            new_t.append(t)
    steps = b * n_steps
    print(f"law {args.law}, {b} candidates x {args.duration:g} s: base {args.base} {steps / min(old_t) / 1e6:.2f} M "
          f"candidate-steps/s, this tree {steps / min(new_t) / 1e6:.2f} M; time ratio (this / base) best "
          f"{min(new_t) / min(old_t):.3f}, median {np.median(new_t) / np.median(old_t):.3f}; RMS sums bit-equal: "
          f"{np.array_equal(old_sums, new_sums)} (largest relative difference "
          f"{float(np.max(np.abs(new_sums - old_sums) / np.maximum(np.abs(old_sums), 1e-300))):.1e})")


if __name__ == "__main__":
    main()
