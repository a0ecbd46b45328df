"""The physical-model oracle: chance-constrained timing, costs, and the heuristic's lower bounds."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from friction_walk.model.leg_ik import LegIKError
from friction_walk.model.posture import planar_pose
from friction_walk.model.statics import static_torques
from friction_walk.planning.config import load_planner_config
from friction_walk.planning.oracle import PhysicalModelOracle
from friction_walk.planning.scenario_planning import default_oracle

CONFIG = load_planner_config()


@pytest.fixture(scope="module")
def oracle():
    oracle = default_oracle(config=replace(CONFIG, oracle_kind="physical"))
    assert isinstance(oracle, PhysicalModelOracle)
    return oracle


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


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.sampled_from(["l", "r"]), st.booleans())
def test_step_costs_are_placement_then_lift_bit_for_bit(oracle, seed, stance_side, on_grid):
    # poses on a 5 mm grid make relative poses land exactly on the table's rounding ties (-0.225 ...)
    rng = np.random.default_rng(seed)
    stance = (float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(-math.pi, math.pi)))
    if on_grid:
        stance = (round(stance[0] / 0.005) * 0.005, round(stance[1] / 0.005) * 0.005, 0.0)
    c, s = math.cos(stance[2]), math.sin(stance[2])
    side = 1.0 if stance_side == "r" else -1.0  # the new sole is left of a right stance sole
    fx, fy = rng.uniform(-0.12, 0.12, 30), side * rng.uniform(0.15, 0.32, 30)
    if on_grid:
        fx, fy = np.round(fx / 0.005) * 0.005, np.round(fy / 0.005) * 0.005
    new = np.column_stack([stance[0] + c * fx - s * fy, stance[1] + s * fx + c * fy,
                           stance[2] + (0.0 if on_grid else 1.0) * rng.uniform(-0.3, 0.3, 30)])
    friction = rng.choice([0.0, 0.04, 0.08, 0.2, 0.5, 0.9], 30) * rng.uniform(0.9, 1.0, 30)
    place, lift = oracle.step_costs(stance, stance_side, new, friction)
    np.testing.assert_array_equal(place, oracle.placement_costs(stance, stance_side, new, friction))
    for row, q, p, got in zip(new.tolist(), friction.tolist(), place.tolist(), lift.tolist()):
        left, right = (stance, tuple(row)) if stance_side == "l" else (tuple(row), stance)
        on_left, on_right = oracle.lift_costs(left, right, q)
        want = on_right if stance_side == "l" else on_left  # standing on the new sole
        assert got == want or (math.isinf(p) and math.isinf(got)), (row, q, got, want)


def test_heuristic_constants_are_lower_bounds(oracle):
    lift, place = oracle.min_step_costs(CONFIG.stance.reach)
    rng = np.random.default_rng(4)
    for _ in range(50):
        right = (float(rng.uniform(-0.08, 0.12)), -float(rng.uniform(0.18, 0.3)), float(rng.uniform(-0.25, 0.25)))
        tc = oracle.transition(L, right, L, None, 2.0)
        assert tc is None or tc.cost >= lift
        tp = oracle.transition(L, None, L, right, 2.0)
        assert tp is None or tp.cost >= place


def test_batched_double_supports_equal_the_scalar_ik_and_statics(oracle):
    """The vectorized IK of many double supports against LegIK.solve + static_torques pose by
    pose (what the oracle computed before), an unreachable pose (feet 0.9 m apart) included."""
    rng = np.random.default_rng(5)
    poses = np.column_stack([rng.uniform(-0.15, 0.15, 12), rng.uniform(-0.32, -0.16, 12), rng.uniform(-0.3, 0.3, 12)])
    poses[4] = (0.0, -0.9, 0.0)
    got = oracle._double_many(poses[:, 0], poses[:, 1], poses[:, 2])
    for (dx, dy, dyaw), value in zip(poses.tolist(), got.tolist()):
        pelvis = planar_pose(dx / 2.0, dy / 2.0, dyaw / 2.0, oracle.standing.pelvis_height)
        try:
            q = oracle.ik.solve(pelvis, {"l": planar_pose(0.0, 0.0, 0.0), "r": planar_pose(dx, dy, dyaw)},
                                oracle.q_upper)
        except LegIKError:
            assert value == math.inf
            continue
        tau, _ = static_torques(oracle.robot, q, ["l_sole", "r_sole"])
        assert value == pytest.approx(float(tau @ tau), rel=1e-12)
    assert math.isinf(got[4]) and np.isfinite(np.delete(got, 4)).all()
    assert oracle._double(*poses[0]) == got[0]  # one pose takes the same path
