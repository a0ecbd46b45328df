"""Analytic leg IK: round trips through FK, agreement with Pinocchio, clear errors."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

from friction_walk.model.leg_ik import LegIKError, leg_fk, solve_leg_ik
from friction_walk.model.posture import planar_pose


def _random_pelvis(rng):
    """A pelvis pose as the planners use it: any position and yaw, zero roll (pitch allowed)."""
    yaw, pitch = rng.uniform(-np.pi, np.pi), rng.uniform(-0.3, 0.3)
    t = planar_pose(*rng.uniform(-2, 2, 2), yaw, rng.uniform(0.5, 1.0))
    t[:3, :3] = t[:3, :3] @ pin.utils.rpyToMatrix(0.0, pitch, 0.0)
    return t


def test_round_trip_1000_random_reachable_sole_poses(robot, leg_ik, rng):
    worst_fk = worst_pin = 0.0
    for _ in range(1000):
        q = robot.random_configuration(rng, _random_pelvis(rng))
        pelvis = robot.base_pose(q)
        for side in "lr":
            target = robot.frame_pose(q, f"{side}_sole")  # reachable: made by FK of in-limit joints
            angles = solve_leg_ik(leg_ik.legs[side], pelvis, target)
            worst_fk = max(worst_fk, np.abs(pelvis @ leg_fk(leg_ik.legs[side], angles) - target).max())
            q2 = q.copy()
            q2[robot.leg_q_indices(side)] = angles
            worst_pin = max(worst_pin, np.abs(robot.frame_pose(q2, f"{side}_sole") - target).max())
    assert worst_fk < 1e-9
    assert worst_pin < 1e-9


@given(st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6), st.sampled_from("lr"))
def test_ik_inverts_fk_within_limits(leg_ik, unit, side):
    leg = leg_ik.legs[side]
    q = leg.lower + np.array(unit) * (leg.upper - leg.lower)
    target = leg_fk(leg, q)
    angles = solve_leg_ik(leg, np.eye(4), target)
    np.testing.assert_allclose(leg_fk(leg, angles), target, atol=1e-9)
    if 1e-3 < q[3] and np.all(np.abs(q[[1, 5]]) < np.pi / 2):
        np.testing.assert_allclose(angles, q, atol=1e-7)  # the solution is unique inside the limits


def test_unreachable_poses_raise_clear_errors(leg_ik):
    leg = leg_ik.legs["l"]
    pelvis = planar_pose(0.0, 0.0, 0.0, 0.76)
    with pytest.raises(LegIKError, match="out of reach.*> leg length 0.660 m"):
        solve_leg_ik(leg, pelvis, planar_pose(0.6, 0.1, 0.0))
    with pytest.raises(LegIKError, match="l_hip_yaw = .* outside its limits"):
        solve_leg_ik(leg, pelvis, planar_pose(0.0, 0.1, 1.5))
    with pytest.raises(LegIKError, match="l_knee_pitch = 2.8.* outside its limits"):  # ankle 0.1 m under the hip
        solve_leg_ik(leg, pelvis, planar_pose(0.0, 0.08, 0.0, 0.76 - 0.07 - 0.1 - 0.08))


def test_whole_body_solve_puts_both_soles(robot, leg_ik):
    pelvis = planar_pose(0.3, 0.1, 0.2, 0.75)
    soles = {"l": planar_pose(0.4, 0.25, 0.3), "r": planar_pose(0.25, -0.05, 0.1)}
    q = leg_ik.solve(pelvis, soles)
    np.testing.assert_allclose(robot.base_pose(q), pelvis, atol=1e-12)
    for side, target in soles.items():
        np.testing.assert_allclose(robot.frame_pose(q, f"{side}_sole"), target, atol=1e-9)
