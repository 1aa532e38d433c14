"""The XML launch file for a real Jazzy install (no launch wheel here: checked against the
installed executables and the parameters each node declares)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

from iwm_bag.recorder_node import parameter_types_of_node as recorder_types
from iwm_controller.controller_node import parameter_types_of_node as controller_types
from iwm_plant.plant_params import parameter_types_of_node as plant_types
from iwm_road.road_node import parameter_types_of_node as road_types
from iwm_runtime.params import params_file_problem

from .test_installed_graph import exe

TOP = Path(__file__).resolve().parents[1]
LAUNCH = TOP / "ros2_ws" / "src" / "iwm_bringup" / "launch" / "graph.launch.xml"
TYPES = {("iwm_plant", "plant_node"): plant_types, ("iwm_bag", "recorder"): recorder_types,
         ("iwm_road", "road_node"): road_types, ("iwm_controller", "controller_node"): controller_types}


def _resolve(text: str, args: dict[str, str]) -> str:
    text = re.sub(r"\$\(var (\w+)\)", lambda m: args[m.group(1)], text)
    return re.sub(r"\$\(find-pkg-share (\w+)\)", lambda m: str(TOP / "ros2_ws" / "install" / m.group(1) / "share"
                                                                / m.group(1)), text)


def test_the_launch_file_starts_the_four_nodes_with_parameters_they_declare() -> None:
    root = ET.parse(LAUNCH).getroot()
    args = {a.get("name", ""): a.get("default", "") for a in root.iter("arg")}
    assert {"duration", "controller", "mode", "bag", "design"} <= set(args)
    nodes = list(root.iter("node"))
    assert sorted((n.get("pkg"), n.get("exec")) for n in nodes) == sorted(TYPES)  # type: ignore[type-var]
    for node in nodes:
        key = (node.get("pkg", ""), node.get("exec", ""))
        assert Path(exe(*key)).is_file(), key
        types = TYPES[key]()
        for param in node.iter("param"):
            if param.get("from"):
                path = Path(_resolve(param.get("from", ""), args))
                assert path.is_file(), path
                assert params_file_problem(path, types, node.get("name", "")) is None
            else:
                assert param.get("name") in types, (key, param.get("name"))
    plant = next(n for n in nodes if n.get("exec") == "plant_node")
    assert plant.get("on_exit") == "shutdown"  # the run ends with the plant's
    installed = TOP / "ros2_ws" / "install" / "iwm_bringup" / "share" / "iwm_bringup"
    assert (installed / "launch" / "graph.launch.xml").is_file()
