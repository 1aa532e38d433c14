"""Node parameters from one declaration table: descriptors, start-up checks, ``--help``.

Each node lists its parameters once, as ``Param`` entries (name, default, description,
range or choices, run-time or read-only). From that table:

- ``declare`` declares them with ranged descriptors (a ranged float refuses NaN and Inf),
  refuses a value outside its choices, and refuses any override of a parameter the node
  does not have, with one line naming it and its close matches (rclpy ignores those
  silently: a misspelt ``durration:=5.0`` would run the plant until stopped);
- ``check`` validates a run-time change (the set-parameters callback's reason);
- ``help_text`` is what ``--help`` prints: name, type, default, range, description.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

__all__ = ["AUTOMATIC", "Param", "ParameterError", "change_checker", "check", "declare", "help_text"]

ParamValue = bool | int | float | str
# parameters rclpy declares on every node
AUTOMATIC = ("use_sim_time", "start_type_description_service")


class ParameterError(ValueError):
    """A parameter value or override the node refuses (one line, exit status 2)."""


@dataclass(frozen=True)
class Param:
    name: str
    default: ParamValue
    description: str  # with the unit
    range: tuple[float, float] | None = None  # inclusive, for int and float
    choices: tuple[str, ...] = ()  # for str
    dynamic: bool = False  # may change while the node runs

    @property
    def type_name(self) -> str:
        return type(self.default).__name__

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(description=self.description, read_only=not self.dynamic)
        if self.range is not None:
            lo, hi = self.range
            if isinstance(self.default, bool) or not isinstance(self.default, int | float):
                raise TypeError(f"{self.name}: a range needs an int or float default")
            if isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi))]
        if self.choices:
            d.additional_constraints = f"one of {', '.join(self.choices)}"
        return d

    def allowed(self) -> str:
        if self.range is not None:
            return f"[{self.range[0]:g}, {self.range[1]:g}]"
        if self.choices:
            return "{" + ", ".join(self.choices) + "}"
        return ""



def check(spec: Param, value: Any) -> str | None:
    """Why ``value`` is not allowed for ``spec``, or None when it is."""
    expected = type(spec.default)
    if expected is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if type(value) is not expected:
        return f"{spec.name} = {value!r}: must be a {spec.type_name}"
    if spec.range is not None and isinstance(value, int | float):
        lo, hi = spec.range
        if not (math.isfinite(value) and lo <= value <= hi):
            return f"{spec.name} = {value!r}: must be in [{lo:g}, {hi:g}]"
    if spec.choices and value not in spec.choices:
        return f"{spec.name} = {value!r}: must be one of {', '.join(spec.choices)}"
    return None


def change_checker(specs: Callable[[], Iterable[Param]]) -> Callable[[list[Parameter]], SetParametersResult]:
    """A set-parameters callback refusing, with the reason, any run-time change that
    ``check`` refuses (read-only and undeclared parameters rclpy refuses itself)."""
    def check_change(params: list[Parameter]) -> SetParametersResult:
        table = {p.name: p for p in specs()}
        for param in params:
            spec = table.get(param.name)
            if spec is not None and spec.dynamic:
                reason = check(spec, param.value)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)
    return check_change


def declare(node: Node, table: tuple[Param, ...], extra: tuple[str, ...] = ()) -> dict[str, ParamValue]:
    """Declare every parameter of ``table`` on ``node`` and return their values. Raises
    ParameterError for an override the node does not know (``extra`` names parameters the
    node declares itself later) or a value outside its choices."""
    known = {p.name for p in table} | set(AUTOMATIC) | set(extra)
    # rclpy keeps the node's overrides (command line and parameter files) here; it has no
    # public accessor in Jazzy
    overrides = getattr(node, "_parameter_overrides", {})
    unknown = sorted(name for name in overrides if name not in known and not name.startswith("qos_overrides."))
    if unknown:
        name = unknown[0]
        close = difflib.get_close_matches(name, sorted(known), n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else f"; parameters are {', '.join(sorted(known))}"
        raise ParameterError(f"unknown parameter {name!r} for {node.get_name()}{hint}")
    values: dict[str, ParamValue] = {}
    for spec in table:
        node.declare_parameter(spec.name, spec.default, spec.descriptor())
        value = node.get_parameter(spec.name).value
        reason = check(spec, value)
        if reason:
            raise ParameterError(reason)
        values[spec.name] = value
    return values


def help_text(prog: str, summary: str, table: tuple[Param, ...]) -> str:
    """``--help``: usage and one line per parameter."""
    lines = [f"usage: {prog} [--help] [--ros-args -p NAME:=VALUE ... --params-file FILE ...]", "", summary, "",
             "parameters (run-time ones can be changed while the node runs):"]
    width = max(len(p.name) for p in table)
    for p in table:
        default = repr(p.default) if isinstance(p.default, str) else str(p.default).lower() \
            if isinstance(p.default, bool) else f"{p.default:g}" if isinstance(p.default, float) else str(p.default)
        kind = "run-time" if p.dynamic else "read-only"
        allowed = p.allowed()
        lines.append(f"  {p.name:<{width}}  {p.type_name:<5} {default:>10}  {allowed:<18} {kind:<9}  {p.description}")
    return "\n".join(lines)
