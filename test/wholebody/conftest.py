"""Shared fixtures of the whole-body tests: the planner, hand-made plans and their results
(computed once per session: the optimization is the slow part)."""

from __future__ import annotations

import pytest

from friction_walk.wholebody.params import load_wholebody_params
from friction_walk.wholebody.pipeline import WholeBodyPlanner
from friction_walk.wholebody.plans import flat_scenario, straight_plan


@pytest.fixture(scope="session")
def params():
    return load_wholebody_params()


@pytest.fixture(scope="session")
def five_stance_plan():
    """DS, SS, DS, SS, DS: two steps of 0.12 m."""
    return straight_plan(2, 0.12)


@pytest.fixture(scope="session")
def planner(robot, params, five_stance_plan):
    return WholeBodyPlanner(robot, params, flat_scenario(five_stance_plan))


@pytest.fixture(scope="session")
def five_stance_result(planner, five_stance_plan):
    return planner.plan(five_stance_plan)
