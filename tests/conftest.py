"""Shared fixtures: the paper's default parameter sets and scenarios; the test process's own
ROS environment (discovery on this machine, a domain of its own unless the user gave one)."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

from iwm_runtime.environment import graph_environment

os.environ.update(graph_environment(offset=0))  # the in-process graphs' contexts read it at init

from iwm_core.physics.parameters import DvaParameters, apply_overrides, default_parameters
from iwm_core.physics.srm import SrmParameters, load_srm_parameters

SPEED = 60.0 / 3.6  # m/s, the paper's speed
TABLE3 = {"k_s": 23192.0, "c_s": 1680.0, "k_d": 43179.0, "c_d": 1440.0}  # paper Table 3


@pytest.fixture(scope="session")
def dva() -> DvaParameters:
    params = default_parameters("dva")
    assert isinstance(params, DvaParameters)
    return params


@pytest.fixture(scope="session")
def dva_table3(dva: DvaParameters) -> DvaParameters:
    return apply_overrides(dva, TABLE3)


@pytest.fixture(scope="session")
def srm() -> SrmParameters:
    return load_srm_parameters()


@pytest.fixture
def context() -> Iterator[object]:
    """A private rclpy context per test, shut down after it (rclpy's own tests do this)."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)
