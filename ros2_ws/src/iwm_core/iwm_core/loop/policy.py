"""What the plant applies at each step, without the middleware (pure, no rclpy).

The plant node writes what arrives into this object (commands through ``accept``, road
chunks into its ``RoadBuffer``) and asks it, at each step k -> k+1, what to step with
(``next_step``), as ros2_control's ``update(time, period)`` reads the buffers its
callbacks wrote. The rules:

- **Acceptance.** A command is accepted when it answers a state published already, not
  older than the watchdog allows (``command_timeout_steps``), on the step grid, with finite
  coefficients; otherwise it is refused with the reason (``CommandRefusedError``). An answer older than
  the command in force (or a repeat) is ignored. Coefficients are clipped by the plant.
- **Age.** The command applied at step k answers state j: its age is k + 1 - j steps
  (1 = the answer to the state just before, "fresh"); 0 when no command has arrived yet.
- **Hold and fail-safe.** The newest accepted command is held while its age is within
  1 + ``command_timeout_steps``; beyond that the dampers go passive (fail-safe). A command
  that also names the next step's coefficients (a full-state law's prediction) has those
  applied at age 2, when the next answer is late (``Step.predicted``). In real
  time, ``stall_timeout_ns`` of wall time on the fail-safe loses the controller.
- **Road.** A step needs the road samples of k and k+1. Lockstep waits for them; real
  time holds the last height (counted) and loses the road after ``road_timeout_steps``
  holds in a row.

A loss (``lost``) names when the condition began, in sim time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from iwm_core.loop.road_buffer import RoadBuffer, WheelRoads

__all__ = ["APPLIED_TIMING_ENTRIES", "NO_COMMAND", "CommandRefusedError", "PolicyConfig", "Step", "StepPolicy"]

# what a step reports after the dampers on iwm/applied (the graph's contract names them from here)
APPLIED_TIMING_ENTRIES = ("command_age", "fail_safe", "lateness")

NO_COMMAND = 0  # the age recorded while no command has arrived


class CommandRefusedError(ValueError):
    """A command the plant does not apply; the message says why."""


@dataclass(frozen=True)
class PolicyConfig:
    dt_ns: int  # the step (ns of sim time)
    command_timeout_steps: int  # a command this many steps older than fresh still holds
    road_timeout_steps: int  # real time: this many road holds in a row lose the road
    stall_timeout_ns: int  # real time: this long on the fail-safe (wall time) loses the controller
    lockstep: bool


@dataclass(frozen=True)
class Step:
    """What step k -> k+1 is taken with."""

    z0: Any  # m, road height at step k (a float; an array in wheel order for several wheels)
    z1: Any  # m, at step k + 1
    coefficients: NDArray[np.float64]  # N s/m, before the plant's clipping
    age: int  # steps (NO_COMMAND: none yet)
    fail_safe: bool  # the passive coefficients replace the command
    road_hold: bool  # a road sample was missing: the last height is held
    predicted: bool = False  # a late answer covered by the older answer's prediction of this step

    def timing(self, lateness_ns: int) -> tuple[float, ...]:
        """The step's entries on iwm/applied after the dampers, in ``APPLIED_TIMING_ENTRIES``
        order: command age (steps), fail-safe (1/0), lateness (s, the loop's start past the
        deadline). A new entry is a name there and its value here."""
        values = (float(self.age), 1.0 if self.fail_safe else 0.0, max(lateness_ns, 0) * 1e-9)
        assert len(values) == len(APPLIED_TIMING_ENTRIES)
        return values


class StepPolicy:
    """Command acceptance, age, hold, fail-safe and road hold of the plant's loop."""

    def __init__(self, config: PolicyConfig, passive: NDArray[np.float64], wheels: int = 1) -> None:
        self.config = config
        self.passive = np.array(passive, dtype=float)
        self.command = self.passive.copy()
        self.command_step: int | None = None  # the state the command in force answers
        self.following: NDArray[np.float64] | None = None  # its prediction of the step after, if it gave one
        # one wheel's road (the quarter car), or every wheel's, read as one (the full car)
        self.road: Any = RoadBuffer(config.dt_ns) if wheels == 1 else WheelRoads(config.dt_ns, wheels)
        self.last_height: Any = 0.0 if wheels == 1 else np.zeros(wheels)  # m, the height(s) the last step ended on
        self.lost: str | None = None
        self._holds_in_a_row = 0
        self._fail_safe_since: tuple[int, int] | None = None  # (step, wall ns) the current stretch began

    def set_command_timeout(self, steps: int) -> None:
        self.config = PolicyConfig(self.config.dt_ns, steps, self.config.road_timeout_steps,
                                   self.config.stall_timeout_ns, self.config.lockstep)

    def set_timeouts(self, road_timeout_steps: int | None = None, stall_timeout_ns: int | None = None) -> None:
        c = self.config
        self.config = PolicyConfig(c.dt_ns, c.command_timeout_steps,
                                   c.road_timeout_steps if road_timeout_steps is None else road_timeout_steps,
                                   c.stall_timeout_ns if stall_timeout_ns is None else stall_timeout_ns, c.lockstep)

    def accept(self, stamp_ns: int, values: NDArray[np.float64], newest_state: int,
               following: NDArray[np.float64] | None = None) -> bool:
        """Take a command answering the state stamped ``stamp_ns`` (``newest_state``: the
        newest state published, -1 before the first), with its coefficients for the step
        after (``following``, a full-state law's prediction) if it gives them. True when it
        is now the command in force; False for a repeat or an older answer. Raises
        CommandRefusedError."""
        step, off_grid = divmod(stamp_ns, self.config.dt_ns)
        if off_grid:
            raise CommandRefusedError(f"stamp {stamp_ns} ns is not on the {self.config.dt_ns} ns step grid")
        if step > newest_state:
            raise CommandRefusedError(f"stamp of step {step} answers no state published yet (newest {newest_state})")
        if step < newest_state - self.config.command_timeout_steps:
            raise CommandRefusedError(f"stale: answers step {step}, newest state {newest_state}")
        # the method, not np.all: the same answer without numpy's dispatch (5 us a call here)
        if not np.isfinite(values).all() or (following is not None and not np.isfinite(following).all()):
            raise CommandRefusedError("non-finite coefficient")
        if self.command_step is not None and step <= self.command_step:
            return False
        self.command[:] = values
        self.command_step = step
        self.following = None if following is None else np.array(following, dtype=float)
        return True

    def answered(self, k: int) -> bool:
        """The answer to state ``k`` is the command in force."""
        return self.command_step == k

    def age(self, k: int) -> int:
        """Age (steps) of the command in force if applied at step ``k``."""
        return NO_COMMAND if self.command_step is None else k + 1 - self.command_step

    def next_step(self, k: int, now_ns: int) -> Step | None:
        """What step ``k`` -> k+1 is taken with at wall time ``now_ns``; None when it is not
        taken now: lockstep waits for the road, or an input is lost (``lost`` says which)."""
        if self.lost:
            return None
        c = self.config
        if k in self.road and k + 1 in self.road:
            z0, z1, road_hold = self.road[k], self.road[k + 1], False
            self._holds_in_a_row = 0
        elif c.lockstep:
            return None
        else:
            z0 = z1 = self.road.get(k, self.last_height)
            road_hold = True
            self._holds_in_a_row += 1
            if self._holds_in_a_row > c.road_timeout_steps:
                began = (k - self._holds_in_a_row + 1) * c.dt_ns * 1e-9
                self.lost = (f"road lost: no road sample since t = {began:.3f} s of sim time "
                             f"({self._holds_in_a_row * c.dt_ns * 1e-9:.3f} s held)")
                return None
        age = self.age(k)
        fail_safe = age == NO_COMMAND or age - 1 > c.command_timeout_steps
        if not fail_safe:
            self._fail_safe_since = None
        elif self._fail_safe_since is None:
            self._fail_safe_since = (k, now_ns)
        elif not c.lockstep and now_ns - self._fail_safe_since[1] > c.stall_timeout_ns:
            began = self._fail_safe_since[0] * c.dt_ns * 1e-9
            self.lost = (f"controller lost: no fresh command since t = {began:.3f} s of sim time (passive for "
                         f"{(now_ns - self._fail_safe_since[1]) * 1e-9:.1f} s of wall time)")
            return None
        if not fail_safe and age == 2 and self.following is not None:
            return Step(z0, z1, self.following, age, False, road_hold, predicted=True)
        return Step(z0, z1, self.passive if fail_safe else self.command, age, fail_safe, road_hold)

    def taken(self, k: int, z1: Any) -> None:
        """Step ``k`` was taken, ending on height ``z1``."""
        self.road.pop(k)
        self.last_height = z1

    def start_height(self) -> Any:
        """The road height at step 0 (NaN before the first chunk; an array for several wheels)."""
        return self.road.get(0, math.nan)
