"""The whole-body pipeline's result: a dense joint trajectory from the start posture, with its
ZMP, timings and figures; bad plans and starts are reported in one line."""

from __future__ import annotations

import numpy as np
import pytest

from friction_walk.planning.footsteps import FootstepPlan
from friction_walk.wholebody.pipeline import WholeBodyError
from friction_walk.wholebody.schedule import ScheduleError


def test_dense_trajectory_for_the_simulator(robot, planner, five_stance_plan, five_stance_result, params):
    res = five_stance_result
    n = len(res.times)
    assert res.q.shape == (n, robot.nq) and res.zmp.shape == res.zmp_reference.shape == (n, 2)
    np.testing.assert_allclose(np.diff(res.times), 1.0 / params.stabilization.sample_rate)
    assert res.trajectory.joint_names == tuple(robot.joint_names)
    np.testing.assert_allclose(res.trajectory.positions, res.q[:, 7:])
    # it starts where the robot stands and ends at rest
    start = planner.standing_start(five_stance_plan)
    assert np.abs(res.q[0, 7:] - start[7:]).max() < 0.01
    np.testing.assert_allclose(res.q[-1], res.q[-2], atol=1e-5)  # at rest: < 2 mrad/s
    assert res.duration == pytest.approx(five_stance_plan.duration + params.stabilization.pad_start
                                         + params.stabilization.pad_end, abs=0.01)
    np.testing.assert_allclose(res.waypoint_times[0], params.stabilization.pad_start)


def test_joint_limits_hold_in_the_dense_motion(robot, five_stance_result):
    joints = five_stance_result.q[:, 7:]
    assert np.all(joints >= robot.limits.lower - 1e-6) and np.all(joints <= robot.limits.upper + 1e-6)
    speed = np.abs(np.diff(joints, axis=0)).max(axis=0) / (five_stance_result.times[1] - five_stance_result.times[0])
    assert np.all(speed <= robot.limits.velocity * 1.05)


def test_timings_and_summary(five_stance_result):
    res = five_stance_result
    assert set(res.timings_s) == {"optimization", "interpolation", "stabilization", "evaluation"}
    s = res.summary()
    assert s["sqp_status"] == "converged" and s["cost"] == res.cost and len(s["zmp_errors_m"]) >= 2


def test_start_away_from_the_plan_is_reported(planner, five_stance_plan):
    q = planner.standing_start(five_stance_plan)
    q[0] += 0.3
    with pytest.raises(WholeBodyError, match="first stance"):
        planner.plan(five_stance_plan, q_start=q)


def test_no_plan_is_reported(planner):
    with pytest.raises(ScheduleError, match="no footstep plan"):
        planner.plan(FootstepPlan(False, reason="no path"))
