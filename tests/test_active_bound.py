"""The active H2 bound: its evaluation path against the spectral oracle, and what it says."""

from __future__ import annotations

import numpy as np
import pytest

from iwm_core import paper
from iwm_core.control.bounds import active_model, closest_to, refine_closest, sweep_active
from iwm_core.optimize.tuning import PAPER_TARGET, rule_score
from iwm_core.physics.parameters import DvaParameters, apply_overrides
from iwm_core.physics.spectral import stationary_rms
from iwm_core.physics.srm import SrmParameters

SPEED = 60 / 3.6


@pytest.mark.parametrize("radial", [False, True])
def test_passive_dampers_through_the_active_path_equal_the_spectral_oracle(dva: DvaParameters, srm: SrmParameters,
                                                                           radial: bool) -> None:
    params = apply_overrides(dva, paper.TABLE3)
    model = active_model(params, srm if radial else None, SPEED, "C")
    # u = c * relative velocity is the passive damper: the same RMS as the passive state space
    np.testing.assert_allclose(model.rms(model.passive_gain()[None])[0],
                               stationary_rms([params], srm if radial else None, SPEED, "C")[0], rtol=1e-9)
    # and other coefficients too (a damper with 3x the coefficient)
    c = 3 * model.passive
    np.testing.assert_allclose(model.rms(model.passive_gain(c)[None])[0],
                               stationary_rms([params], srm if radial else None, SPEED, "C",
                                              coefficients=c[None])[0], rtol=1e-9)


def test_a_comfort_weighted_lqr_beats_passive_in_comfort_and_its_cost(dva: DvaParameters, srm: SrmParameters) -> None:
    model = active_model(apply_overrides(dva, paper.TABLE3), srm, SPEED, "C")
    passive = model.rms(model.passive_gain()[None])[0]
    comfort = model.rms(model.lqr(1e-3, 1e-3, 1e-3, 1e-6, passive)[None])[0]
    assert comfort[0] < 0.3 * passive[0]  # nearly free actuators, comfort only
    # the LQR minimises its own weighted cost: no passive damper setting does better on it
    weights = np.array([1.0, 1.0, 0.1, 1.0]) / passive ** 2
    lqr = model.rms(model.lqr(1.0, 0.1, 1.0, 1e-6, passive)[None])[0]
    for factor in (0.5, 1.0, 2.0):
        other = model.rms(model.passive_gain(factor * model.passive)[None])[0]
        assert weights @ lqr ** 2 < weights @ other ** 2


def test_closest_and_the_rule_agree_on_ratios() -> None:
    imp = np.array([[34.79, 6.45, 10.75, 25.81], [40.0, 3.0, 20.0, 30.0], [20.0, 6.0, 8.0, 13.0]])
    assert closest_to(imp, PAPER_TARGET) == (0, pytest.approx(1.0))
    np.testing.assert_allclose(rule_score(imp, "closest"), [1.0, 3.0 / 6.45, 13.0 / 25.81])
    np.testing.assert_allclose(rule_score(imp, "max-min"), [6.45, 3.0, 6.0])


def test_the_paper_point_lies_inside_the_active_bound(dva: DvaParameters, srm: SrmParameters) -> None:
    model = active_model(apply_overrides(dva, paper.TABLE3), srm, SPEED, "C")
    sweep = sweep_active(model, samples=300, seed=1)
    _, improvement, ratio = refine_closest(model, sweep, PAPER_TARGET, starts=3)
    assert ratio > 1.0 and np.all(improvement >= PAPER_TARGET)
