"""The parameters several nodes have, defined once: the plant, the road node and the
controller must run the same model, design, speed and step (the plant checks their latched
configurations before its first step), so they are declared from the same entries, with the
core's ranges."""

from __future__ import annotations

from dataclasses import replace

from rclpy.node import Node

from iwm_core.sim.scenario import DEFAULT_DESIGN, DESIGNS, MAX_SPEED_KMH, NODE_MODELS

from .params import Param
from .rclpy_private import overrides

__all__ = ["CPU", "DESIGN", "DT", "MODEL", "PARAMS_FILE", "RADIAL_FORCE", "RT_PRIORITY", "SPEED_KMH", "design_param",
           "with_model_design"]

MIN_NODE_SPEED_KMH = 1.0  # below walking pace a road of 10 s is a few metres: refused

MODEL = Param("model", "dva", "suspension model: traditional 3-DOF (eq. 19), dva 5-DOF (eq. 20), or full_car: the "
                               "whole vehicle, heave, pitch and roll on four dva corners (beyond the paper)",
              choices=NODE_MODELS)
DESIGN = Param("design", "table3", "the passive design params_file starts from: table3 (the paper's Table 3 optimum, "
                                   "the design of its Table 5 and of the main job; dva and full_car) or table1 (its "
                                   "Table 1; the traditional model's only design, its default)", choices=DESIGNS)


def design_param(node: Node) -> Param:
    """``DESIGN`` with the default of the model the node is given (``-p model:=...``): Table 3,
    or for the traditional model, which has no Table 3 design, Table 1.

    Parameters
    ----------
    node : Node
        The node (its ``model`` override, if any).

    Returns
    -------
    Param
        The design entry to declare.
    """
    model = overrides(node).get("model")
    value = getattr(model, "value", model)
    return replace(DESIGN, default=DEFAULT_DESIGN.get(str(value), DESIGN.default)) if value is not None else DESIGN
PARAMS_FILE = Param("params_file", "", "flat YAML of parameter overrides on the design (e.g. optimize's "
                                       "best_params.yaml); empty: the design as it is")
RADIAL_FORCE = Param("radial_force", True, "SRM unbalanced radial force between rotor and stator")
SPEED_KMH = Param("speed_kmh", 60.0, "vehicle speed (km/h)", range=(MIN_NODE_SPEED_KMH, MAX_SPEED_KMH))
DT = Param("dt", 0.001, "the plant's fixed step (s)", range=(1e-4, 0.01))
RT_PRIORITY = Param("rt_priority", 50, "SCHED_FIFO priority of the process when the system allows "
                                       "(0: normal scheduling)", range=(0, 99))
CPU = Param("cpu", -1, "CPU to pin the process to (-1: any)", range=(-1, 1023))


def with_model_design(node: Node, table: tuple[Param, ...]) -> tuple[Param, ...]:
    """``table`` with its ``DESIGN`` entry defaulting to the given model's design (``design_param``).

    Parameters
    ----------
    node : Node
        The node.
    table : tuple of Param
        Its parameters.

    Returns
    -------
    tuple of Param
        The table to declare.
    """
    return tuple(design_param(node) if p is DESIGN else p for p in table)
