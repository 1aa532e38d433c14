"""What every command shares: one-line errors, validated numbers, JSON without NaN."""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

from iwm_core.errors import ConfigError, SimulationError
from iwm_core.sim.scenario import MAX_SPEED_KMH  # the nodes' bound too

__all__ = ["MAX_SPEED_KMH", "CommandParser", "Phases", "bounded_float", "bounded_int", "finite_or_none",
           "non_negative_int", "positive_float", "run_command"]

# Bounds of the counts and sizes every command takes, checked before any allocation: each
# keeps one run within memory and within hours on this machine (a larger study is several
# runs, or a cluster); the message names the bound.
MAX_WORKERS = 256
MAX_SEED = 2**32 - 1


class _DefaultsShown(argparse.HelpFormatter):
    """Each option's default after its help, unless the help names it already or it has none."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default = action.default
        if (not action.option_strings or default in (None, False, argparse.SUPPRESS) or "default" in text
                or (isinstance(default, list) and not default)):
            return text
        return f"{text} (default {default})".lstrip()


class CommandParser(argparse.ArgumentParser):
    """argparse with a single clear error line (no usage dump) and exit status 2; --help shows
    every option's default."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _DefaultsShown)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def positive_float(unit: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a number (must be > 0 {unit})") from None
        if not math.isfinite(value) or value <= 0:
            raise argparse.ArgumentTypeError(f"{text[:40]!r}: must be a finite number > 0 {unit}")
        return value
    return parse


def bounded_float(lo: float, hi: float, unit: str, *, open_low: bool = False) -> Callable[[str], float]:
    """A finite number in [lo, hi] (``open_low``: (lo, hi]), in ``unit``."""
    span = f"{'(' if open_low else '['}{lo:g}, {hi:g}] {unit}".rstrip()

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a number (must be in {span})") from None
        if not (math.isfinite(value) and (lo < value if open_low else lo <= value) and value <= hi):
            raise argparse.ArgumentTypeError(f"{text[:40]!r}: must be in {span}")
        return value
    return parse


def bounded_int(lo: int, hi: int) -> Callable[[str], int]:
    """A decimal integer in [lo, hi]."""
    def parse(text: str) -> int:
        if len(text) > 20 or not re.fullmatch(r"[+-]?[0-9]+", text.strip()):
            raise argparse.ArgumentTypeError(f"{text[:40]!r}: must be an integer in [{lo}, {hi}]")
        value = int(text)
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{text[:40]!r}: must be an integer in [{lo}, {hi}]")
        return value
    return parse


def non_negative_int(text: str) -> int:
    """A seed or a count without its own bound: [0, 2**32 - 1]."""
    return bounded_int(0, MAX_SEED)(text)


def finite_or_none(value: float) -> float | None:
    """JSON has no Inf or NaN: a failed value is written as null."""
    return value if math.isfinite(value) else None


def make_out_dir(path: Path) -> None:
    """Create ``--out`` (and its parents), or say why not in one line."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {path}: cannot create the folder ({exc.strerror})") from None


def run_command(prog: str, body: Callable[[], int]) -> int:
    """Run a command body; configuration errors become one line on stderr and status 2."""
    try:
        return body()
    except SystemExit as exc:  # argparse's own exit (--help, a bad argument): its status, for callers in-process
        return exc.code if isinstance(exc.code, int) else 2
    except ConfigError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # the reader went away (``| head``): nothing more to say, and no traceback at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def jsonable(obj: Any) -> Any:
    """Replace non-finite floats by None throughout nested dicts/lists."""
    if isinstance(obj, float):
        return finite_or_none(obj)
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    return obj


class Phases:
    """What a long command is doing, on stderr: each phase when it starts and how long it
    took, and inside a phase its progress (a count, its total, the rate and the time left) at
    most every ``every`` seconds. In a terminal the progress is one line updated in place; in
    a log file (stderr not a terminal) a line each time, only when the count moved. Silent
    when ``quiet``."""

    def __init__(self, command: str, quiet: bool, every: float = 2.0, live: bool | None = None) -> None:
        self.command, self.quiet, self.every = command, quiet, every
        self.live = sys.stderr.isatty() if live is None else live  # one line updated in place
        self.start = time.perf_counter()
        self._phase: tuple[str, float] | None = None
        self._said = 0.0
        self._last_done = -1
        self._open_line = False  # a live progress line is on screen, unfinished

    def say(self, text: str) -> None:
        if not self.quiet:
            self._end_line()
            print(f"{self.command}: {text}  [{time.perf_counter() - self.start:.1f} s]", file=sys.stderr, flush=True)

    def _end_line(self) -> None:
        if self._open_line:
            print(file=sys.stderr, flush=True)
            self._open_line = False

    @contextmanager
    def phase(self, what: str) -> Iterator[None]:
        self.say(f"{what} ...")
        began = self._said = time.perf_counter()
        self._phase = (what, began)
        self._last_done = -1
        try:
            yield
        finally:
            self._phase = None
        self.say(f"{what}: done in {time.perf_counter() - began:.1f} s")

    def step(self, done: int, total: int, unit: str) -> None:
        """Inside a phase: ``done`` of ``total`` ``unit``, said when ``every`` s have passed."""
        now = time.perf_counter()
        if self.quiet or self._phase is None or done == self._last_done or (
                now - self._said < self.every and done < total):
            return
        self._said, self._last_done = now, done
        what, began = self._phase
        rate = done / max(now - began, 1e-9)
        left = f", about {(total - done) / rate:.0f} s left" if 0 < done < total else ""
        text = f"{self.command}: {what}: {done}/{total} {unit} ({rate:.3g} {unit}/s{left})  " \
               f"[{now - self.start:.1f} s]"
        if self.live:
            print(f"\r{text}\033[K", end="", file=sys.stderr, flush=True)
            self._open_line = True
        else:
            print(text, file=sys.stderr, flush=True)
