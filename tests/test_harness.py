"""The public in-process harness (iwm_bringup.harness) as a user's test would use it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from iwm_bag.scoring import score_bag
from iwm_bringup.harness import InProcessGraph
from iwm_core.errors import ConfigError


def test_a_lockstep_graph_equals_its_offline_run_and_records_its_bag(tmp_path: Path) -> None:
    with InProcessGraph(duration=1.0, controller="hybrid", seed=7, record=tmp_path / "run") as graph:
        result = graph.run(timeout=60.0)
        offline = graph.offline_rms()
        passive = graph.offline_rms("passive")
    assert result.finished and result.failure is None and result.lost is None
    assert result.steps == 1000 and result.fresh_fraction == 1.0 and result.failsafe_steps == 0
    assert result.rms is not None
    np.testing.assert_allclose(result.rms.as_array(), offline.as_array(), rtol=1e-9)
    assert result.rms.SMA < passive.SMA  # the law does something
    bag = score_bag(tmp_path / "run")
    assert bag.complete and bag.overall is not None
    np.testing.assert_allclose(bag.overall.as_array(), result.rms.as_array(), rtol=1e-12)


def test_the_preview_law_in_the_harness_reads_the_road_nodes_sensor() -> None:
    with InProcessGraph(duration=0.5, controller="preview", design="table3") as graph:
        result = graph.run(timeout=60.0)
        offline = graph.offline_rms()
        assert graph.controller_node is not None and graph.controller_node.road_ahead.short_preview == 0
    assert result.finished and result.rms is not None
    np.testing.assert_allclose(result.rms.as_array(), offline.as_array(), rtol=1e-9)


def test_the_paper_drive_in_the_harness_is_the_whole_drive_in_its_duration(tmp_path: Path) -> None:
    # road="drive": B, C, D a third of the duration each, the plant to the drive's end, offline the same
    with InProcessGraph(duration=0.9, road="drive", record=tmp_path / "drive") as graph:
        result = graph.run(timeout=60.0)
        offline = graph.offline_rms()
    assert result.finished and result.steps == 900 and result.rms is not None
    np.testing.assert_allclose(result.rms.as_array(), offline.as_array(), rtol=1e-9)
    bag = score_bag(tmp_path / "drive", segment_seconds=0.3)
    assert bag.complete and [round(b - a, 6) for a, b, _ in bag.segments] == [0.3, 0.3, 0.3]
    with pytest.raises(ConfigError, match=r"road = 'Q': must be one of A, .*, drive"):
        InProcessGraph(road="Q")


def test_a_nodes_parameters_pass_through_and_bad_ones_are_refused() -> None:
    with InProcessGraph(duration=0.2, controller="hybrid", controller_params={"c_sky1": 100.0}) as graph:
        assert graph.controller_node is not None
        assert graph.controller_node.get_parameter("c_sky1").value == 100.0
    with pytest.raises(ConfigError, match=r"duration = 0 s: must be in \(0, 3600\]"):
        InProcessGraph(duration=0)
    with pytest.raises(ConfigError, match="lockstep steps on the controller"):
        InProcessGraph(controller=None)
    with pytest.raises(RuntimeError, match="inside its `with` block"):
        InProcessGraph().run()
    with pytest.raises(Exception, match="c_sky1"), InProcessGraph(controller_params={"c_sky1": -5.0}):
        pass
