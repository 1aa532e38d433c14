"""Tables 2 and 4 of the paper reproduced (radial force on), within 10 %."""

from __future__ import annotations

import numpy as np
import pytest

from iwm_core import paper
from iwm_core.physics.parameters import apply_overrides, default_parameters
from iwm_core.physics.plant import PlantConfig
from iwm_core.physics.roads import PAPER_DRIVE, drive_profile, iso8608_profile
from iwm_core.physics.spectral import stationary_rms
from iwm_core.physics.srm import SrmParameters
from iwm_core.sim.simulation import run_batch, segments_for

from .conftest import SPEED

SEEDS = range(1, 9)  # 8 seeds x 10 s per road: the seed scatter of one 10 s run is ~5-10 %


def _as_array(row: dict[str, float]) -> np.ndarray:
    return np.array([row[k] for k in paper.OUTPUTS])


@pytest.mark.parametrize("model", ["traditional", "dva"])
def test_table2(model: str, srm: SrmParameters) -> None:
    p = default_parameters(model)
    cfg = PlantConfig(p, srm, SPEED)
    mean_square = np.mean([run_batch(cfg, [p], iso8608_profile("C", 10 * SPEED, seed=s),
                                     duration=10.0).overall[0] ** 2 for s in SEEDS], axis=0)
    expected = _as_array(paper.TABLE2[model])
    np.testing.assert_allclose(np.sqrt(mean_square), expected, rtol=0.10)
    np.testing.assert_allclose(stationary_rms([p], srm, SPEED, "C")[0], expected, rtol=0.10)


@pytest.mark.parametrize("stage", ["before", "after"])
def test_table4(stage: str, srm: SrmParameters) -> None:
    p = default_parameters("dva")
    if stage == "after":
        p = apply_overrides(p, paper.TABLE3)
    cfg = PlantConfig(p, srm, SPEED)
    segs = segments_for(PAPER_DRIVE, cfg.dt)
    runs = np.array([run_batch(cfg, [p], drive_profile(PAPER_DRIVE, SPEED, seed=s), duration=30.0,
                               segments=segs).segment_rms[0] for s in SEEDS])
    rms = np.sqrt(np.mean(runs**2, axis=0))
    for r, road in enumerate("BCD"):
        expected = _as_array(paper.TABLE4[(road, stage)])
        np.testing.assert_allclose(rms[r], expected, rtol=0.10, err_msg=f"road {road}")
        np.testing.assert_allclose(stationary_rms([p], srm, SPEED, road)[0], expected, rtol=0.10)


def test_table4_improvements_have_the_papers_signs(srm: SrmParameters) -> None:
    before = default_parameters("dva")
    after = apply_overrides(before, paper.TABLE3)
    for road in "BCD":
        b, a = stationary_rms([before, after], srm, SPEED, road)
        assert a[0] < b[0] and a[1] < b[1] and a[3] < b[3]  # SMA, TD, MGD down
        assert a[2] > b[2]  # SD up, as in the paper
