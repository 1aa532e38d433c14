"""A serial sweep against the kernel's own time for the same runs.

    python benchmarks/sweep_speed.py [--seeds 200] [--mixed-seeds 25] [--duration 10] [--repeats 3]

Two studies, in process (``sweep``'s serial engine), each timed whole (spec to rows, roads
generated, the improvement over passive computed) and its kernel calls timed inside it
(``batch_kernel.run_batch``, wrapped): the ratio says what the work around the kernel costs.
- seeds: ``--seeds`` seeds x ``--duration`` s of hybrid control on the C road at 60 km/h,
  each with its passive reference (2 x seeds runs);
- mixed: roads B-F x speeds 40, 60, 80, 100 km/h x ``--mixed-seeds`` seeds x passive and
  hybrid (40 x mixed-seeds runs: 1,000 by default).
Also prints the kernel's rate in candidate-steps per second within each study. A first
study of 4 runs loads the compiled kernel first. Each study runs ``--repeats`` times; the
row is the repeat with the shortest sweep (its own kernel time beside it) and the first
repeat's ratio is printed too: this machine's timings vary between runs, the first pays for
memory first touched.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from iwm_core.sim import simulation
from iwm_core.study.engine import Engine
from iwm_core.study.runs import run_study
from iwm_core.study.spec import parse_spec


class KernelClock:
    """``batch_kernel.run_batch`` wrapped: the seconds and candidate-steps of its calls."""

    def __init__(self) -> None:
        self.inner = simulation.batch_kernel.run_batch
        self.seconds = 0.0
        self.cand_steps = 0

    def __call__(self, state0: Any, roads: Any, *args: Any) -> None:
        start = time.perf_counter()
        self.inner(state0, roads, *args)
        self.seconds += time.perf_counter() - start
        self.cand_steps += state0.shape[0] * (roads.shape[1] - 1)


def timed_study(spec: dict[str, Any]) -> tuple[int, float, KernelClock]:
    clock = KernelClock()
    simulation.batch_kernel.run_batch = clock  # type: ignore[misc]
    try:
        with Engine("none", quiet=True) as engine:
            start = time.perf_counter()
            rows = run_study(parse_spec(spec), engine)
            wall = time.perf_counter() - start
    finally:
        simulation.batch_kernel.run_batch = clock.inner  # type: ignore[misc]
    return len(rows), wall, clock


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=200)
    parser.add_argument("--mixed-seeds", type=int, default=25)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    timed_study({"road": "C", "duration": 1.0, "seed": {"count": 2}, "controller": ["passive", "hybrid"]})
    studies = {
        f"seeds: {args.seeds} x {args.duration:g} s hybrid + passive, C, 60 km/h":
            {"road": "C", "speed_kmh": 60.0, "duration": args.duration, "seed": {"count": args.seeds},
             "controller": ["passive", "hybrid"]},
        f"mixed: B-F x 4 speeds x {args.mixed_seeds} seeds x passive, hybrid ({40 * args.mixed_seeds} runs)":
            {"road": ["B", "C", "D", "E", "F"], "speed_kmh": [40.0, 60.0, 80.0, 100.0], "duration": args.duration,
             "seed": {"count": args.mixed_seeds}, "controller": ["passive", "hybrid"]},
    }
    print(f"best of {args.repeats}")
    print(f"{'study':<72} {'rows':>6} {'sweep (s)':>10} {'kernel (s)':>11} {'ratio':>6} {'first':>6} "
          f"{'M cand-steps/s':>15}")
    for name, spec in studies.items():
        repeats = [timed_study(spec) for _ in range(max(1, args.repeats))]
        rows, wall, clock = min(repeats, key=lambda r: r[1])
        first = repeats[0][1] / repeats[0][2].seconds
        print(f"{name:<72} {rows:>6} {wall:>10.2f} {clock.seconds:>11.2f} {wall / clock.seconds:>6.2f} {first:>6.2f} "
              f"{clock.cand_steps / clock.seconds / 1e6:>15.1f}")


if __name__ == "__main__":
    main()
