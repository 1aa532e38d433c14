"""SRM model (eqs. 6-18) against its own definitions: derivatives, integrals, limits."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from iwm_core.errors import ConfigError
from iwm_core.physics.srm import (
    SrmParameters,
    check_bearing_margin,
    coenergy,
    flux_linkage,
    negative_stiffness,
    phase_currents,
    phase_inductance,
    phase_torque,
    radial_force_tables,
    stiffness_summary,
    vertical_radial_force,
)


def test_inductance_limits_are_unaligned_and_aligned(srm: SrmParameters) -> None:
    i = np.array([0.0, 5.0, 10.0])
    la = np.polyval(srm.a_n[::-1], i)
    np.testing.assert_allclose(phase_inductance(srm, i, 0.0), srm.L_u)
    np.testing.assert_allclose(phase_inductance(srm, i, np.pi), la)
    lm = np.polyval(srm.b_n[::-1], i)
    np.testing.assert_allclose(phase_inductance(srm, i, np.pi / 2), lm)


def test_flux_is_integral_of_inductance_and_torque_is_coenergy_derivative(srm: SrmParameters) -> None:
    x = np.linspace(0.1, 6.0, 7)
    currents = np.linspace(0.0, 9.0, 2001)
    for angle in x:
        ell = phase_inductance(srm, currents, angle)
        integral = np.concatenate([[0.0], np.cumsum(0.5 * (ell[1:] + ell[:-1]) * np.diff(currents))])
        np.testing.assert_allclose(flux_linkage(srm, currents, angle), integral, rtol=1e-6, atol=1e-9)
    # dW'/dtheta by central differences in the mechanical angle (x = N_r theta)
    h = 1e-6
    i = 8.0
    numeric = (coenergy(srm, i, x + srm.N_r * h) - coenergy(srm, i, x - srm.N_r * h)) / (2 * h)
    np.testing.assert_allclose(phase_torque(srm, i, x), numeric, rtol=1e-6, atol=1e-9)


def test_currents_follow_the_conduction_window(srm: SrmParameters) -> None:
    theta = np.linspace(0, 2 * np.pi / srm.N_r, 400, endpoint=False)
    on = phase_currents(srm, theta) > 0
    # the 90-degree windows of four phases tile the electrical period exactly once
    np.testing.assert_array_equal(on.sum(axis=0), 1)


def test_radial_force_slope_is_the_negative_stiffness(srm: SrmParameters) -> None:
    theta = np.linspace(0, 2 * np.pi / srm.N_r, 50)
    eps = 1e-8
    slope = (vertical_radial_force(srm, theta, eps) - vertical_radial_force(srm, theta, -eps)) / (2 * eps)
    # eq. 20 convention: F_d = -k_neg * eps
    np.testing.assert_allclose(-slope, negative_stiffness(srm, theta), rtol=1e-6, atol=1e-3)
    assert np.all(negative_stiffness(srm, theta) >= 0)


def test_paper_beta_spacing_gives_phases_one_and_three(srm: SrmParameters) -> None:
    paper = replace(srm, beta_spacing=np.pi / 2)
    theta = np.linspace(0, 2 * np.pi / srm.N_r, 30)
    from iwm_core.physics.srm import phase_torques

    t = phase_torques(paper, theta)
    expected = 2 * paper.delta * (t[0] + t[2]) / paper.l_g**2
    np.testing.assert_allclose(negative_stiffness(paper, theta), expected, rtol=1e-12, atol=1e-6)


def test_kernel_tables_reproduce_the_exact_force(srm: SrmParameters) -> None:
    weights, c2 = radial_force_tables(srm, samples=256)
    theta = np.arange(256) * (2 * np.pi / srm.N_r) / 256
    eps = 4e-4  # large enough for the nonlinearity to matter
    pull = (weights * eps / (srm.l_g**2 - eps**2 * c2[:, None])).sum(axis=0)
    np.testing.assert_allclose(pull, -vertical_radial_force(srm, theta, eps), rtol=1e-10)


def test_default_motor_keeps_a_margin_and_strong_motor_is_refused(srm: SrmParameters) -> None:
    summary = check_bearing_margin(srm, 7e6)
    assert 0 < summary.mean < summary.peak < 0.5 * 7e6
    strong = replace(srm, i_ref=30.0)
    with pytest.raises(ConfigError, match="stiffness_margin"):
        check_bearing_margin(strong, 7e6)
    assert stiffness_summary(strong, 7e6).peak_ratio > srm.stiffness_margin


def test_closed_gap_is_refused(srm: SrmParameters) -> None:
    with pytest.raises(ConfigError, match="air gap"):
        vertical_radial_force(srm, 0.0, 1.5 * srm.l_g)


@pytest.mark.parametrize(("field", "value"), [("l_g", 0.0), ("i_ref", -1.0), ("delta", float("nan")),
                                              ("theta_off", 0.1), ("stiffness_margin", 1.5)])
def test_bad_motor_data_names_the_field(srm: SrmParameters, field: str, value: float) -> None:
    with pytest.raises(ConfigError, match=field):
        replace(srm, **{field: value})
