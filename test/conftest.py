"""Shared pytest fixtures. Hypothesis runs derandomized so every run checks the same cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("friction_walk", derandomize=True, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("friction_walk")


@pytest.fixture(scope="session")
def robot():
    from friction_walk.model.robot import RobotModel

    return RobotModel()


@pytest.fixture(scope="session")
def leg_ik(robot):
    from friction_walk.model.leg_ik import LegIK

    return LegIK(robot)


@pytest.fixture
def rng():
    return np.random.default_rng(20161209)
