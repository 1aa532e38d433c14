"""``sweep``: a parameter study (model, road, speed, seed, design, law, gains) on Dask."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from iwm_core.cli.common import MAX_WORKERS, CommandParser, Phases, bounded_int, jsonable, make_out_dir, run_command
from iwm_core.plots import plot_study
from iwm_core.study.engine import Engine
from iwm_core.study.report import write_table
from iwm_core.study.runs import batches, run_study
from iwm_core.study.spec import KEYS, load_spec

__all__ = ["main"]


def _main(argv: list[str] | None) -> int:
    p = CommandParser(prog="sweep", description=__doc__.splitlines()[0],
                      epilog=f"spec keys (each a value or a list; the study is their product): {', '.join(KEYS)}; "
                             "seed may be {count: N}")
    p.add_argument("spec", type=Path, help="the study, a YAML file")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="results.parquet, results.csv, summary plots, study.json")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler (tcp://host:8786); 'none': serially in this process; "
                        "default: a local cluster sized to the machine")
    p.add_argument("--workers", type=bounded_int(1, MAX_WORKERS), default=None, metavar="N",
                   help="worker processes of the local cluster (default: one per CPU)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    args = p.parse_args(argv)
    spec = load_spec(args.spec)  # every entry checked before any work
    make_out_dir(args.out)
    start = time.perf_counter()
    phases = Phases("sweep", args.quiet)
    with phases.phase(f"{len(spec.cases)} runs: starting the engine ({args.scheduler or 'a local cluster'})"):
        engine = Engine(args.scheduler, args.workers, quiet=args.quiet)
    with engine, phases.phase(f"{len(spec.cases)} runs on {engine.where}"):
        where, overhead = engine.where, engine.task_overhead()
        groups = batches(spec.groups(), engine.workers, overhead)
        rows = run_study(spec, engine, groups)
    wall = time.perf_counter() - start
    with phases.phase("the table and the plots"):
        files = write_table(rows, args.out) + plot_study(rows, args.out)
    failed = sum(1 for r in rows if r["segment"] == "all" and r["status"] != "ok")
    summary = {"spec": str(args.spec), "values": spec.values, "runs": len(spec.cases), "rows": len(rows),
               "failed_runs": failed, "where": where, "batches": len(groups), "task_overhead_s": overhead,
               "wall_time_s": wall,
               "runs_per_s": len(spec.cases) / wall if wall > 0 else None, "files": [str(f) for f in files]}
    (args.out / "study.json").write_text(json.dumps(jsonable(summary), indent=2), encoding="utf-8")
    print(f"sweep: {len(spec.cases)} runs ({failed} failed) in {wall:.1f} s on {where}; "
          f"{', '.join(str(f) for f in [*files, args.out / 'study.json'])}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_command("sweep", lambda: _main(argv))


if __name__ == "__main__":
    sys.exit(main())
