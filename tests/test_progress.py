"""Long phases say what they do (one line per unit of work on stderr), say nothing under
--quiet, and reporting progress changes no result."""

from __future__ import annotations

import numpy as np
import pytest

from iwm_core.cli.common import Phases
from iwm_core.optimize.baseline import run_differential_evolution


def test_a_phase_says_when_it_starts_and_how_long_it_took(capsys: pytest.CaptureFixture[str]) -> None:
    phases = Phases("tune", quiet=False, every=3600.0)
    with phases.phase("direct search"):
        for done in range(1, 11):
            phases.step(done, 10, "runs")
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("tune: direct search ...")
    # the step lines are throttled to one per `every` seconds, but the last is always said
    assert [line for line in lines if "/10 runs" in line] == [next(line for line in lines if "10/10 runs" in line)]
    assert "direct search: done in" in lines[-1] and lines[-1].endswith(" s]")


def test_quiet_says_nothing(capsys: pytest.CaptureFixture[str]) -> None:
    phases = Phases("tune", quiet=True)
    with phases.phase("anything"):
        phases.step(1, 1, "runs")
    phases.say("a line")
    assert capsys.readouterr() == ("", "")


def test_progress_of_differential_evolution_changes_nothing() -> None:
    def sphere(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.sum((x - 0.3) ** 2, axis=1), np.zeros(len(x))

    lower, upper = np.zeros(3), np.ones(3)
    calls: list[tuple[int, int, float]] = []
    quiet = run_differential_evolution(sphere, lower, upper, evaluations=300, population=12, seed=4)
    told = run_differential_evolution(sphere, lower, upper, evaluations=300, population=12, seed=4,
                                      progress=lambda done, total, best: calls.append((done, total, best)))
    np.testing.assert_array_equal(quiet.best_x, told.best_x)
    assert len(calls) == len(told.history) and [c[0] for c in calls] == sorted(c[0] for c in calls)
    assert calls[-1][0] == told.evaluations <= calls[-1][1] and calls[-1][2] == told.best_score


def test_in_a_terminal_progress_is_one_line_updated_in_place_with_the_time_left(
        capsys: pytest.CaptureFixture[str]) -> None:
    phases = Phases("ceiling", quiet=False, every=0.0, live=True)
    with phases.phase("coefficients optimised"):
        for done in (1, 1, 2, 3):  # a repeated count is not said again
            phases.step(done, 4, "iterations")
    err = capsys.readouterr().err
    lines = err.split("\n")
    progress = [line for line in lines if "iterations" in line]
    assert len(progress) == 1 and progress[0].count("\r") == 3  # three updates of one line
    assert "s left" in progress[0] and "1/4 iterations" in progress[0] and "3/4 iterations" in progress[0]
    assert "coefficients optimised: done in" in lines[-2]  # the phase's end on its own line


def test_in_a_log_file_a_line_only_when_the_count_moved(capsys: pytest.CaptureFixture[str]) -> None:
    phases = Phases("ceiling", quiet=False, every=0.0, live=False)
    with phases.phase("optimised"):
        for done in (1, 1, 1, 2):
            phases.step(done, 2, "iterations")
    lines = [line for line in capsys.readouterr().err.splitlines() if "/2 iterations" in line]
    assert [line.split(": ")[2].split(" (")[0] for line in lines] == ["1/2 iterations", "2/2 iterations"]
    assert "\r" not in "".join(lines)
