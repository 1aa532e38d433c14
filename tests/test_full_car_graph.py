"""The full car in the node graph (issue 36): one plant, one controller, one road node for the car.

Lockstep equals the offline ``run_car`` (the same kernel and law, one message a step each
way); the bag holds every corner, and ``score`` reads it per corner with the seat's comfort.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rclpy.context import Context

from iwm_bag.cli import score
from iwm_bag.scoring import score_bag
from iwm_bringup.harness import InProcessGraph
from iwm_core.sim.car_simulation import car_output_names
from iwm_runtime.params import ParameterError


@pytest.mark.parametrize("law", ["modal-skyhook", "passive"])
def test_a_lockstep_car_graph_equals_its_offline_run(law: str) -> None:
    with InProcessGraph(duration=1.0, model="full_car", controller=law, seed=3) as graph:
        result = graph.run(timeout=60.0)
        offline = graph.offline_outputs()
    assert result.finished and result.steps == 1000 and result.fresh_fraction == 1.0
    assert tuple(result.outputs) == car_output_names()
    np.testing.assert_allclose(np.array(list(result.outputs.values())), offline, rtol=1e-9)


def test_a_car_bag_is_scored_per_corner_with_the_seats_comfort(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    bags = []
    for law in ("passive", "hybrid"):
        with capsys.disabled(), InProcessGraph(duration=1.5, model="full_car", controller=law,
                                               record=tmp_path / law) as graph:  # (rclpy's faulthandler wants fds)
            result = graph.run(timeout=60.0)
        assert result.finished
        bag = score_bag(tmp_path / law)
        assert bag.complete and bag.run is not None and bag.run.full_car
        np.testing.assert_allclose([bag.outputs[n] for n in car_output_names()], list(result.outputs.values()),
                                   rtol=1e-12)
        bags.append(str(tmp_path / law))
    assert score.main([*bags, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    car = data["bags"][1]["car"]
    assert set(car["corners"]) == {"fl", "fr", "rl", "rr"} and car["comfort"]["a_v"] > 0
    assert car["comfort"]["comfort"]  # a class named
    assert data["bags"][1]["car_improvement_percent"]["body"]["heave_acc"] > 5  # hybrid over passive
    assert score.main(bags) == 0
    text = capsys.readouterr().out
    assert "ISO 2631-1 seat" in text and "rr " in text and "against the first bag" in text


def test_a_law_the_model_does_not_run_is_refused_naming_it() -> None:
    with pytest.raises(ParameterError, match="the full car runs passive, skyhook"), \
            InProcessGraph(duration=0.2, model="full_car", controller="clipped-optimal"):
        pass
    with pytest.raises(ParameterError, match="a law of the full car"), \
            InProcessGraph(duration=0.2, controller="modal-skyhook"):
        pass


def test_a_plant_of_the_car_refuses_a_road_node_of_one_wheel() -> None:
    with InProcessGraph(duration=0.5, model="full_car", controller="hybrid", road_params={"model": "dva"}) as graph:
        result = graph.run(timeout=30.0)
        assert graph.plant is not None
        refused = graph.plant.refused_to_start
    assert not result.finished and result.steps == 0
    assert refused is not None and "road.wheels = 1, the plant fl, fr, rl, rr" in refused


def test_a_car_bags_states_replayed_into_a_fresh_car_controller_give_its_commands(context: Context,
                                                                                   tmp_path: Path) -> None:
    from iwm_bag.decode import read_bag

    from .test_bags import _commands, _rerun

    with InProcessGraph(duration=0.5, model="full_car", controller="modal-skyhook", record=tmp_path / "run") as graph:
        assert graph.run(timeout=60.0).finished
    replay = _rerun(context, tmp_path / "run", tmp_path / "again", {}, controller="modal-skyhook", model="full_car",
                    design="table3")
    recorded_states = read_bag(tmp_path / "run").messages["/iwm/state"]  # 500, more when one was re-offered
    assert replay.published["/iwm/state"] == recorded_states == replay.answers >= 500
    original, again = _commands(tmp_path / "run"), _commands(tmp_path / "again")
    assert len(original) == 500 and again == original  # eight dampers a step, bit for bit
    assert len(next(iter(again.values()))) == 8
