"""Node parameters from one declaration table: descriptors, start-up checks, ``--help``.

Each node lists its parameters once, as the fields of its frozen config dataclass, each
``param(default, description, ...)`` or ``shared(ENTRY)``: the field's name, type and default
are the parameter's; ``table`` makes the declaration table of ``Param`` entries (name, default,
description, range or choices, run-time or read-only) from the fields, and ``declare_config``
declares them and returns the config. From that table:

- ``declare`` declares them with ranged descriptors (a ranged float refuses NaN and Inf),
  refuses a value outside its choices, and refuses any override of a parameter the node
  does not have, with one line naming it and its close matches (rclpy ignores those
  silently: a misspelt ``durration:=5.0`` would run the plant until stopped);
- ``check`` validates a run-time change (the set-parameters callback's reason);
- ``help_text`` is what ``--help`` prints: name, type, default, range, description;
- ``params_file_problem`` and ``override_problem`` check a ``--params-file`` and each
  ``-p NAME:=VALUE`` before rcl reads them, with the project's strict YAML rules (no
  aliases, decimal numbers, no key twice) and the table's types.

One parameter file for the whole graph is a ROS habit: a ``/**`` (or ``*``) section may hold
another node's parameters (the road's and plant's ``duration`` beside the controller's gains);
each node ignores those, saying so once. A name no node of the graph has is still refused,
with its close matches, as is one in a section named for this node, or a ``-p`` of another node.

ROS habits are accepted: an integer where a double is declared (``-p duration:=5``, a
file's ``c_sky1: 3000``, a parameter client setting 3000) is that double.
"""

from __future__ import annotations

import difflib
import importlib
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, fields, replace
from functools import cache
from pathlib import Path
from typing import Any, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.node import Node
from rclpy.parameter import Parameter

from iwm_core.errors import ConfigError
from iwm_core.yaml_files import load_yaml, loads_yaml

from .rclpy_private import overrides

__all__ = ["AUTOMATIC", "Param", "ParameterError", "accept_integers", "as_declared", "change_checker", "check",
           "declare", "declare_config", "declare_one", "graph_parameter_names", "help_text", "override_problem",
           "param", "parameter_types", "params_file_problem", "requests_whole", "shared", "table"]

ParamValue = bool | int | float | str
# parameters rclpy declares on every node
AUTOMATIC = ("use_sim_time", "start_type_description_service")
_TYPE_NAMES = {bool: "a bool", int: "an int", float: "a float", str: "a str"}  # with their articles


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



_SPEC = "iwm_runtime.param"  # a config field's metadata key: its Param
Config = TypeVar("Config")


def param(default: ParamValue, description: str, *, range: tuple[float, float] | None = None,
          choices: tuple[str, ...] = (), dynamic: bool = False) -> Any:
    """A field of a node's config that is a node parameter, named as the field.

    Parameters
    ----------
    default : bool, int, float or str
        The parameter's default; its type is the parameter's (and must be the field's).
    description : str
        What ``--help`` and the descriptor say, with the unit.
    range : (float, float), optional
        Inclusive bounds of an int or float.
    choices : tuple of str, optional
        The values a str may take.
    dynamic : bool, optional
        May change while the node runs.

    Returns
    -------
    dataclasses.Field
        The field, its ``Param`` in its metadata.
    """
    return field(default=default, metadata={_SPEC: Param("", default, description, range, choices, dynamic)})


def shared(spec: Param) -> Any:
    """A config field declared from an entry several nodes share (``shared_params``).

    Parameters
    ----------
    spec : Param
        The shared entry; the field must have its name.

    Returns
    -------
    dataclasses.Field
        The field, ``spec`` in its metadata.
    """
    return field(default=spec.default, metadata={_SPEC: spec})


def table(config: type) -> tuple[Param, ...]:
    """The declaration table of a node's config dataclass: one ``Param`` a field, in its order.

    Parameters
    ----------
    config : type
        A dataclass whose every field is ``param(...)`` or ``shared(...)``.

    Returns
    -------
    tuple of Param
        The table ``declare``, ``help_text`` and ``parameter_types`` read.
    """
    specs = []
    for f in fields(config):
        spec = f.metadata.get(_SPEC)
        if not isinstance(spec, Param):
            raise TypeError(f"{config.__name__}.{f.name}: not a parameter (use param() or shared())")
        if spec.name not in ("", f.name):
            raise TypeError(f"{config.__name__}.{f.name}: declared from the shared entry {spec.name!r}")
        if str(f.type) != type(spec.default).__name__:
            raise TypeError(f"{config.__name__}.{f.name}: annotated {f.type}, its default is a {spec.type_name}")
        specs.append(spec if spec.name == f.name else replace(spec, name=f.name))  # a shared entry stays itself
    return tuple(specs)


def declare_config(node: Node, config: type[Config], specs: tuple[Param, ...] | None = None,
                   extra: tuple[str, ...] = ()) -> Config:
    """Declare a config's parameters on ``node`` (``declare``) and return the config of their values.

    Parameters
    ----------
    node : Node
        The node.
    config : type
        The node's config dataclass (``table``).
    specs : tuple of Param, optional
        Its table as this node declares it (e.g. a default that depends on the model given);
        ``table(config)`` when None.
    extra : tuple of str, optional
        Parameters the node declares itself later.

    Returns
    -------
    Config
        The frozen config.
    """
    values: dict[str, Any] = declare(node, table(config) if specs is None else specs, extra)
    return config(**values)


def parameter_types(*tables: Iterable[Param]) -> dict[str, type]:
    """Name -> Python type of every parameter of ``tables`` and the automatic ones.

    Parameters
    ----------
    *tables : iterable of Param
        The node's tables.

    Returns
    -------
    dict of str to type
        Each parameter's type, by name.
    """
    types: dict[str, type] = dict.fromkeys(AUTOMATIC, bool)
    for table in tables:
        types.update({p.name: type(p.default) for p in table})
    return types


def _hint(name: str, known: Iterable[str]) -> str:
    """"; did you mean ..." with the close matches of ``name``, else the names there are."""
    close = difflib.get_close_matches(name, sorted(known), n=3)
    return f"; did you mean {', '.join(close)}?" if close else f"; parameters are {', '.join(sorted(known))}"


def _type_problem(name: str, value: Any, types: Mapping[str, type], where: str) -> str | None:
    """Why ``value`` cannot be parameter ``name`` (unknown, or of the wrong type)."""
    if name.startswith("qos_overrides."):
        return None
    expected = types.get(name)
    if expected is None:
        return f"{where}: unknown parameter {name!r}{_hint(name, types)}"
    ok = type(value) is expected or (expected is float and type(value) is int)
    if not ok:
        got = "a list" if isinstance(value, list) else "empty" if value is None else \
            _TYPE_NAMES.get(type(value), f"a {type(value).__name__}")
        return f"{where}: {name} must be {_TYPE_NAMES[expected]}, got {got}"
    return None


# where each node of the graph keeps its parameters' types: "module:function" (read only when a
# shared file's section holds a name this node does not have)
GRAPH_TABLES = ("iwm_plant.plant_params:parameter_types_of_node", "iwm_road.road_node:parameter_types_of_node",
                "iwm_controller.controller_node:parameter_types_of_node",
                "iwm_bag.recorder_node:parameter_types_of_node")


@cache  # a process's installed nodes do not change; a file checks each of its names against them
def graph_parameter_names() -> frozenset[str]:
    """Every parameter some node of the graph declares (the nodes installed here)."""
    names: set[str] = set(AUTOMATIC)
    for where in GRAPH_TABLES:
        module, _, function = where.partition(":")
        try:
            names |= set(getattr(importlib.import_module(module), function)())
        except ImportError:  # a node package not installed: its parameters are nobody's here
            continue
    return frozenset(names)


def _wildcard(key: str) -> bool:
    return key.strip("/").split("/")[-1] in ("**", "*")


def _applies(key: str, node_name: str) -> bool:
    """A parameter file's top-level key names this node (wildcards, any namespace)."""
    last = key.strip("/").split("/")[-1]
    return last in ("**", "*", node_name)


def _flatten(values: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for k, v in values.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            flat.update(_flatten(v, f"{name}."))
        else:
            flat[name] = v
    return flat


def params_file_problem(path: Path, types: Mapping[str, type] | None, node_name: str = "") -> str | None:
    """What is wrong with a ``--params-file`` (strict YAML; with ``types``: every parameter
    given to this node known and of its type), or None.

    Parameters
    ----------
    path : Path
        The ``--params-file``.
    types : mapping of str to type, optional
        This node's parameters' types (None: check the YAML only).
    node_name : str, optional
        The node's name: which sections of the file apply to it.

    Returns
    -------
    str or None
        One line naming the file, the field and what is allowed; None when the file is fine.
    """
    where = f"--params-file {path}"
    try:
        document = load_yaml(path, "--params-file")
    except ConfigError as exc:
        return str(exc)
    if document is None or document == {}:
        return f"{where}: empty (no node's ros__parameters); give the parameters, or no file"
    if not isinstance(document, dict):
        return f"{where}: must map node names to ros__parameters"
    for key, section in document.items():
        if not isinstance(section, dict) or not isinstance(section.get("ros__parameters", {}), dict):
            return f"{where}: {str(key)[:40]!r} must hold a ros__parameters mapping"
        if types is None or not _applies(str(key), node_name):
            continue
        for name, value in _flatten(section.get("ros__parameters") or {}).items():
            if name not in types and _wildcard(str(key)) and not name.startswith("qos_overrides."):
                graph = graph_parameter_names()
                if name in graph:
                    continue  # another node's, in a file shared by the graph
                close = difflib.get_close_matches(name, sorted(graph), n=3)
                return (f"{where}: unknown parameter {name!r}: no node of the graph has it"
                        + (f"; did you mean {', '.join(close)}?" if close else ""))
            problem = _type_problem(name, value, types, where)
            if problem:
                return problem
    return None


def override_problem(argv: list[str], types: Mapping[str, type] | None) -> str | None:
    """What is wrong with a ``-p NAME:=VALUE`` of the ROS arguments (strict YAML value of the
    declared type), or None.

    Parameters
    ----------
    argv : list of str
        The process's arguments (``--ros-args`` and what follows).
    types : mapping of str to type, optional
        This node's parameters' types (None: check the YAML only).

    Returns
    -------
    str or None
        One line naming the override and what is allowed; None when all are fine.
    """
    ros = argv[argv.index("--ros-args") + 1:] if "--ros-args" in argv else []
    for i, arg in enumerate(ros):
        if arg not in ("-p", "--param"):
            continue
        if i + 1 >= len(ros) or ":=" not in ros[i + 1]:
            return f"{arg} needs NAME:=VALUE"
        name, _, text = ros[i + 1].partition(":=")
        try:
            value = loads_yaml(text, f"-p {name}")
        except ConfigError as exc:
            return str(exc)
        if types is not None:
            problem = _type_problem(name, value, types, f"-p {name}:={text[:40]}")
            if problem:
                return problem
    return None


def as_declared(spec: Param, value: Any) -> Any:
    """``value`` as ``spec``'s type where a ROS user means the same: an integer for a double.

    Parameters
    ----------
    spec : Param
        The parameter.
    value : object
        A value given for it.

    Returns
    -------
    object
        ``value``, a float where ``spec`` is a float and ``value`` an int.
    """
    if isinstance(spec.default, float) and type(value) is int:
        return float(value)
    return value


def check(spec: Param, value: Any) -> str | None:
    """Why ``value`` is not allowed for ``spec``, or None when it is.

    Parameters
    ----------
    spec : Param
        The parameter.
    value : object
        A value for it.

    Returns
    -------
    str or None
        The reason, naming the parameter and its allowed range or choices.
    """
    expected = type(spec.default)
    value = as_declared(spec, value)
    if type(value) is not expected:
        return f"{spec.name} = {value!r}: must be {_TYPE_NAMES.get(expected, f'a {spec.type_name}')}"
    if spec.range is not None and isinstance(value, int | float):
        lo, hi = spec.range
        if not (math.isfinite(value) and lo <= value <= hi):
            return f"{spec.name} = {value!r}: must be in [{lo:g}, {hi:g}]"
    if spec.choices and value not in spec.choices:
        return f"{spec.name} = {value!r}: must be one of {', '.join(spec.choices)}"
    return None


def change_checker(specs: Callable[[], Iterable[Param]]) -> Callable[[list[Parameter]], SetParametersResult]:
    """A set-parameters callback refusing, with the reason, any run-time change that
    ``check`` refuses (read-only and undeclared parameters rclpy refuses itself).

    Parameters
    ----------
    specs : callable
        The node's table (called at each change: a table that depends on the node's state).

    Returns
    -------
    callable
        The callback for ``add_on_set_parameters_callback``.
    """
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
    node declares itself later) or a value outside its choices.

    Parameters
    ----------
    node : Node
        The node.
    table : tuple of Param
        Its parameters.
    extra : tuple of str, optional
        Parameters the node declares itself later (e.g. one per gain).

    Returns
    -------
    dict of str to value
        Each parameter's value, by name.
    """
    known = {p.name for p in table} | set(AUTOMATIC) | set(extra)
    given = overrides(node)
    unknown = sorted(name for name in given if name not in known and not name.startswith("qos_overrides."))
    if unknown:  # other nodes' parameters (only a shared file gets them here: a -p is refused before)
        graph = graph_parameter_names()
        others = [name for name in unknown if name in graph]
        unknown = [name for name in unknown if name not in graph]
        if others and not unknown:
            node.get_logger().info(f"ignoring {', '.join(others)}: parameters of other nodes of the graph")
    if unknown:
        name = unknown[0]
        raise ParameterError(f"unknown parameter {name!r} for {node.get_name()}{_hint(name, known)}")
    return {spec.name: declare_one(node, spec) for spec in table}


def declare_one(node: Node, spec: Param) -> ParamValue:
    """Declare ``spec`` on ``node`` (an integer override of a double taken as that double)
    and return its value; ParameterError when the value is not allowed.

    Parameters
    ----------
    node : Node
        The node.
    spec : Param
        The parameter.

    Returns
    -------
    bool, int, float or str
        Its value.
    """
    table = overrides(node)
    given = table.get(spec.name)
    if given is not None and as_declared(spec, given.value) is not given.value:
        table[spec.name] = Parameter(spec.name, Parameter.Type.DOUBLE, float(given.value))
    node.declare_parameter(spec.name, spec.default, spec.descriptor())
    value = node.get_parameter(spec.name).value
    reason = check(spec, value)
    if reason:
        raise ParameterError(reason)
    return value  # type: ignore[no-any-return]


def accept_integers(node: Node, specs: Callable[[], Iterable[Param]]) -> None:
    """Run-time changes through the parameter service: an integer for a declared double is
    that double (rclpy would refuse it as 'expected Type.DOUBLE'), and one ``set_parameters``
    request is applied whole or not at all (``requests_whole``).

    Parameters
    ----------
    node : Node
        The node.
    specs : callable
        The node's table.
    """
    def convert(params: list[Parameter]) -> list[Parameter]:
        table = {p.name: p for p in specs()}
        return [Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
                if p.name in table and as_declared(table[p.name], p.value) is not p.value else p for p in params]
    node.add_pre_set_parameters_callback(convert)
    requests_whole(node)


def requests_whole(node: Node) -> None:
    """The node's ``set_parameters`` service applies a request whole or not at all: rclpy (as
    rclcpp) sets each parameter of a request on its own, so ``c_sp=1000, c_dp=nan`` took c_sp
    and refused c_dp. Here the request is checked and set as one (the callbacks see all its
    parameters together, one change); a refusal is every parameter's result, with the reason.

    Parameters
    ----------
    node : Node
        The node (its parameter services started).
    """
    service = next((s for s in node.services if s.srv_type is SetParameters), None)
    if service is None:
        return

    def whole(request: SetParameters.Request, response: SetParameters.Response) -> SetParameters.Response:
        params = [Parameter.from_parameter_msg(p) for p in request.parameters]
        try:
            result = node.set_parameters_atomically(params)
        except ParameterNotDeclaredException as exc:
            result = SetParametersResult(successful=False, reason=str(exc))
        if not result.successful and len(params) > 1:
            result.reason = f"{result.reason} (the request's {len(params)} parameters refused together)"
        response.results = [result for _ in params]
        return response
    service.callback = whole


def help_text(prog: str, summary: str, table: tuple[Param, ...]) -> str:
    """``--help``: usage and one line per parameter.

    Parameters
    ----------
    prog : str
        The executable's name.
    summary : str
        What the node does, one paragraph.
    table : tuple of Param
        Its parameters.

    Returns
    -------
    str
        The text.
    """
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
