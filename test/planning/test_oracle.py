"""The physical-model oracle: chance-constrained timing, costs, and the heuristic's lower bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from friction_walk.planning.config import load_planner_config
from friction_walk.planning.scenario_planning import default_oracle

CONFIG = load_planner_config()


@pytest.fixture(scope="module")
def oracle():
    return default_oracle(config=CONFIG)


L, R = (0.0, 0.1, 0.0), (0.0, -0.1, 0.0)


def test_less_friction_needs_slower_steps_that_cost_more(oracle):
    fast = oracle.transition(L, R, L, None, 0.9)
    slow = oracle.transition(L, R, L, None, 0.1)
    assert fast is not None and slow is not None
    assert sum(slow.timing) > sum(fast.timing) and slow.cost > fast.cost
    assert fast.rcof <= 0.9 and slow.rcof <= 0.1


def test_zero_friction_or_below_the_rest_ratio_is_infeasible(oracle):
    assert oracle.transition(L, R, L, None, 0.0) is None
    assert oracle.transition(L, R, L, None, CONFIG.oracle.rcof_floor) is None


def test_vectorized_placements_agree_with_single_transitions(oracle):
    rng = np.random.default_rng(3)
    new = np.column_stack([rng.uniform(-0.08, 0.12, 20), -rng.uniform(0.18, 0.3, 20), rng.uniform(-0.25, 0.25, 20)])
    friction = rng.uniform(0.0, 1.0, 20)
    costs = oracle.placement_costs(L, "l", new, friction)
    for row, q, c in zip(new, friction, costs):
        tc = oracle.transition(L, None, L, tuple(row), float(q))
        assert (tc is None and math.isinf(c)) or tc.cost == pytest.approx(c)


def test_heuristic_constants_are_lower_bounds(oracle):
    lift, place = oracle.min_step_costs(CONFIG.stance.reach)
    rng = np.random.default_rng(4)
    for _ in range(50):
        right = (float(rng.uniform(-0.08, 0.12)), -float(rng.uniform(0.18, 0.3)), float(rng.uniform(-0.25, 0.25)))
        tc = oracle.transition(L, right, L, None, 2.0)
        assert tc is None or tc.cost >= lift
        tp = oracle.transition(L, None, L, right, 2.0)
        assert tp is None or tp.cost >= place
