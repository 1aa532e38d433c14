"""A load of one's own beside the graph: normal-priority busy processes and a disk writer.

    python benchmarks/load.py [--busy N] [--no-disk] [--disk-rate MBPS] [-- COMMAND ...]

Starts N processes that spin (``while True: pass``, normal priority: what a build or a
browser does to a laptop; default 4 per core) and one that keeps writing to disk (1 MiB
blocks into a temporary file up to 256 MiB, fsync every 32 MiB, then again from the start)
at ``--disk-rate`` MB/s (default 20: a download or a build's output; 0: as fast as the disk
takes it, about 290 MB/s here), runs COMMAND under that load and stops the load when it ends
(exit status: COMMAND's). Without a COMMAND it holds the load until Ctrl-C. ``Load`` is the
same as a context manager, for the benchmarks.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from types import TracebackType

__all__ = ["Load"]

DISK_WRITER = """
import os, sys, time
path, rate, block, limit, sync = sys.argv[1], float(sys.argv[2]), b"\\0" * (1 << 20), 256, 32
start, written = time.monotonic(), 0
while True:
    with open(path, "wb") as f:
        for i in range(limit):
            f.write(block)
            written += 1
            if (i + 1) % sync == 0:
                f.flush(); os.fsync(f.fileno())
            if rate > 0:
                time.sleep(max(0.0, start + written / rate - time.monotonic()))
"""
DISK_RATE = 20.0  # MB/s


class Load:
    """``busy`` spinning processes and, with ``disk``, a disk writer, while the block runs."""

    def __init__(self, busy: int = 4 * (os.cpu_count() or 1), disk: bool = True, disk_rate: float = DISK_RATE) -> None:
        self.busy, self.disk, self.disk_rate = busy, disk, disk_rate
        self.procs: list[subprocess.Popen[bytes]] = []
        self._tmp: tempfile.TemporaryDirectory[str] | None = None

    def __enter__(self) -> Load:
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
        self.procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"], **quiet)  # type: ignore[call-overload]
                      for _ in range(self.busy)]
        if self.disk:
            self._tmp = tempfile.TemporaryDirectory(prefix="iwm_load_")
            self.procs.append(subprocess.Popen([sys.executable, "-c", DISK_WRITER,  # type: ignore[call-overload]
                                                str(Path(self._tmp.name) / "load.bin"), str(self.disk_rate)],
                                               **quiet))
        return self

    def __exit__(self, *exc: object | TracebackType | None) -> None:
        for p in self.procs:
            p.kill()
        for p in self.procs:
            p.wait()
        if self._tmp is not None:
            self._tmp.cleanup()

    def describe(self) -> str:
        rate = f"{self.disk_rate:g} MB/s" if self.disk_rate > 0 else "flat out"
        return f"{self.busy} busy processes" + (f" and a disk writer ({rate})" if self.disk else "")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--busy", type=int, default=4 * (os.cpu_count() or 1), help="busy processes (default 4 per core)")
    p.add_argument("--no-disk", action="store_true", help="no disk writer")
    p.add_argument("--disk-rate", type=float, default=DISK_RATE, metavar="MBPS",
                   help=f"the disk writer's rate (default {DISK_RATE:g} MB/s; 0: flat out)")
    p.add_argument("command", nargs=argparse.REMAINDER, help="the command to run under the load (after --)")
    args = p.parse_args()
    if not 0 <= args.busy <= 256:
        p.error(f"--busy {args.busy}: must be in [0, 256]")
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not 0 <= args.disk_rate <= 10_000:
        p.error(f"--disk-rate {args.disk_rate:g}: must be in [0, 10000] MB/s")
    with Load(args.busy, not args.no_disk, args.disk_rate) as load:
        print(f"load: {load.describe()}", file=sys.stderr, flush=True)
        if not command:
            try:
                signal.pause()
            except KeyboardInterrupt:
                return 0
        return subprocess.call(command)


if __name__ == "__main__":
    sys.exit(main())
