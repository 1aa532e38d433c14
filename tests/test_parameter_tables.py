"""One source per node parameter: the declaration table. The frozen config each node builds
has exactly the table's names and types, the shipped parameter files hold only the table's
parameters with allowed values, and the parameters several nodes share are the same entries."""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import pytest

from iwm_controller import controller_node
from iwm_core.sim.scenario import MAX_SPEED_KMH
from iwm_plant import plant_params
from iwm_road import road_node
from iwm_runtime import shared_params
from iwm_runtime.params import check, parameter_types, params_file_problem

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
NODES = [(plant_params.PARAMETERS, plant_params.PlantNodeConfig, SRC / "iwm_plant/iwm_plant/config/plant.yaml"),
         (road_node.PARAMETERS, road_node.RoadNodeConfig, SRC / "iwm_road/iwm_road/config/road.yaml"),
         (controller_node.PARAMETERS, controller_node.ControllerNodeConfig,
          SRC / "iwm_controller/iwm_controller/config/controller.yaml")]


@pytest.mark.parametrize(("table", "config", "shipped"), NODES, ids=["plant", "road", "controller"])
def test_the_frozen_config_and_the_shipped_file_follow_the_table(table, config, shipped) -> None:  # type: ignore[no-untyped-def]
    hints = typing.get_type_hints(config)
    assert sorted(f.name for f in dataclasses.fields(config)) == sorted(p.name for p in table)
    assert all(hints[p.name] is type(p.default) for p in table), {p.name: (hints[p.name], p.default) for p in table}
    assert all(check(p, p.default) is None for p in table)  # every default within its own range
    assert params_file_problem(shipped, parameter_types(table)) is None


def test_parameters_several_nodes_have_are_one_entry() -> None:
    shared = {p.name: p for p in vars(shared_params).values() if isinstance(p, type(shared_params.MODEL))}
    users = {"plant": plant_params.PARAMETERS, "road": road_node.PARAMETERS, "controller": controller_node.PARAMETERS}
    for name, entry in shared.items():
        holders = [node for node, table in users.items() if any(p.name == name for p in table)]
        assert holders, name
        for node in holders:
            assert next(p for p in users[node] if p.name == name) is entry, (node, name)
    for a, table in users.items():  # no node declares a shared name on its own
        for p in table:
            assert p.name not in shared or p is shared[p.name], (a, p.name)
    assert shared["speed_kmh"].range == (shared_params.MIN_NODE_SPEED_KMH, MAX_SPEED_KMH)


def test_a_config_field_is_declared_once_as_its_parameter() -> None:
    from iwm_runtime.params import param, shared, table

    @dataclasses.dataclass(frozen=True)
    class Good:
        rate: float = param(100.0, "samples a second (Hz)", range=(1.0, 1000.0))
        model: str = shared(shared_params.MODEL)

    rate, model = table(Good)
    assert (rate.name, rate.default, rate.range) == ("rate", 100.0, (1.0, 1000.0)) and model is shared_params.MODEL

    @dataclasses.dataclass(frozen=True)
    class WrongType:
        rate: int = param(100.0, "an int field with a float default")

    with pytest.raises(TypeError, match="annotated int, its default is a float"):
        table(WrongType)

    @dataclasses.dataclass(frozen=True)
    class NotAParameter:
        rate: float = 1.0

    with pytest.raises(TypeError, match="not a parameter"):
        table(NotAParameter)
