"""Eq. (6) linearized: every cost and constraint Jacobian matches finite differences at random
waypoints, bounds encode the joint limits and the fixed parts, the correction step is exact."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from friction_walk.scenario import Obstacle
from friction_walk.wholebody.collision import CollisionModel
from friction_walk.wholebody.initial_guess import initial_guess
from friction_walk.wholebody.problem import WholeBodyProblem
from friction_walk.wholebody.schedule import build_schedule

EPS = 1e-6


class _Box:
    """A low box next to the swing foot's path, so collision terms (discrete and swept) are active."""
    obstacles = (Obstacle((0.06, -0.21, 0.03), (0.1, 0.04, 0.06)),)


@pytest.fixture(scope="module")
def setup(robot, leg_ik, params, five_stance_plan, planner):
    schedule = build_schedule(five_stance_plan)
    q0 = planner.standing_start(five_stance_plan)
    coll = CollisionModel.from_scenario(robot, _Box, params.collision, q0)
    problem = WholeBodyProblem(robot, schedule, params, coll, fixed_waypoints=(0,))
    Q0 = initial_guess(robot, leg_ik, schedule, q0, params.cost.pelvis_height, params.initial_guess)
    return problem, Q0


def _hinges(lin):
    return dict(zip(lin.hinge_keys, lin.a))


@settings(max_examples=4)
@given(seed=st.integers(0, 2 ** 31 - 1))
def test_jacobians_match_finite_differences(setup, seed):
    problem, Q0 = setup
    rng = np.random.default_rng(seed)
    Q = problem.retract(Q0, rng.normal(0.0, 0.02, problem.n))
    lin = problem.linearize(Q)
    assert len(lin.a) > 0, "the test needs active collision terms"
    kinds = {k[1] for k in lin.hinge_keys}
    assert "floor" in kinds and "obstacle_0" in kinds
    assert any(len(k[2]) == 2 for k in lin.hinge_keys), "and swept-volume terms"
    assert any(k[1] not in ("floor", "obstacle_0") for k in lin.hinge_keys), "and link-link terms"
    for _ in range(3):
        d = rng.normal(0.0, 1.0, problem.n)
        plus = problem.linearize(problem.retract(Q, EPS * d), derivatives=False)
        minus = problem.linearize(problem.retract(Q, -EPS * d), derivatives=False)
        for name, jac in (("r", lin.R), ("u", lin.U), ("h", lin.H), ("g", lin.G)):
            fd = (getattr(plus, name) - getattr(minus, name)) / (2 * EPS)
            np.testing.assert_allclose(jac @ d, fd, atol=1e-5 * max(1.0, np.abs(fd).max()), err_msg=name)
        hp, hm, h0 = _hinges(plus), _hinges(minus), lin.A @ d
        for i, key in enumerate(lin.hinge_keys):
            if key in hp and key in hm:
                assert h0[i] == pytest.approx((hp[key] - hm[key]) / (2 * EPS), abs=1e-4), key


def test_f_cost_is_the_time_weighted_torque_sum(setup, robot):
    problem, Q0 = setup
    lin = problem.linearize(Q0, derivatives=False)
    expected = sum(w.weight * float(np.sum(problem.statics.compute(q, tuple(w.contacts), False).tau ** 2))
                   for w, q in zip(problem.schedule.waypoints, Q0))
    assert lin.f_cost == pytest.approx(expected)


def test_bounds_hold_joint_limits_fixed_joints_and_the_first_waypoint(setup, robot, params):
    problem, Q0 = setup
    lo, hi = (b.reshape(problem.T, problem.nv) for b in problem.bounds(Q0))
    assert np.all(lo[0] == 0) and np.all(hi[0] == 0)
    neck = robot.q_index("neck_pitch") - 1  # tangent index of a fixed joint
    assert np.all(lo[:, neck] == 0) and np.all(hi[:, neck] == 0)
    knee = robot.q_index("l_knee_pitch")
    np.testing.assert_allclose(lo[1:, knee - 1], robot.limits.lower[knee - 7] - Q0[1:, knee])
    assert np.all(np.isinf(lo[1:, :6]))


def test_initial_guess_is_nearly_feasible(setup):
    problem, Q0 = setup
    lin = problem.linearize(Q0, derivatives=False)
    assert np.abs(lin.h).max() < 1e-9  # feet, hover targets and roll by IK
    assert lin.g.max() < 0.03  # COM iteration converged to within the margin


def test_correction_step_puts_feet_back_exactly(setup):
    problem, Q0 = setup
    step = np.random.default_rng(3).normal(0.0, 0.01, (problem.T, problem.nv))
    step[0] = 0.0  # the first waypoint is fixed: the optimizer never moves it
    Q = problem.retract(Q0, step.ravel())
    assert np.abs(problem.linearize(Q, derivatives=False).h).max() > 1e-3
    assert np.abs(problem.linearize(problem.project(Q), derivatives=False).h).max() < 1e-9
