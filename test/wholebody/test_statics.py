"""Static torques: the contacts hold the robot up, the double-support split is the minimum norm,
and the analytic Jacobian matches finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings, strategies as st

from friction_walk.config import load_robot_config
from friction_walk.model.posture import standing_configuration
from friction_walk.wholebody.statics import Statics, StaticsError, numeric_jacobian

STANCES = [("l",), ("r",), ("l", "r")]


@pytest.fixture(scope="module")
def statics(robot):
    return Statics(robot)


@pytest.fixture(scope="module")
def q_stand(leg_ik):
    return standing_configuration(leg_ik, load_robot_config().standing)


@settings(max_examples=6)
@given(seed=st.integers(0, 2 ** 31 - 1), stance=st.sampled_from(STANCES))
def test_jacobian_matches_finite_differences(robot, statics, q_stand, seed, stance):
    q = pin.integrate(robot.model, q_stand, np.random.default_rng(seed).normal(0.0, 0.15, robot.nv))
    analytic = statics.compute(q, stance).jacobian
    numeric = numeric_jacobian(lambda x: statics.compute(x, stance, derivatives=False).tau, robot, q)
    np.testing.assert_allclose(analytic, numeric, atol=1e-5 * max(1.0, np.abs(numeric).max()))


@pytest.mark.parametrize("stance", STANCES)
def test_contact_wrenches_balance_gravity(robot, statics, q_stand, rng, stance):
    q = pin.integrate(robot.model, q_stand, rng.normal(0.0, 0.1, robot.nv))
    res = statics.compute(q, stance, derivatives=False)
    # world vertical force of all contacts = the weight
    fz = sum((robot.frame_pose(q, f"{s}_sole")[:3, :3] @ w[:3])[2] for s, w in zip(stance, res.wrenches))
    assert fz == pytest.approx(robot.mass * 9.81, rel=1e-9)
    # base rows of g - Jᵀλ vanish: the joint torques are the whole story
    d = robot.model.createData()
    fext = pin.StdVec_Force()
    for _ in range(robot.model.njoints):
        fext.append(pin.Force.Zero())
    for s, w in zip(stance, res.wrenches):
        fr = robot.model.frames[robot.frame_id(f"{s}_sole")]
        fext[fr.parentJoint] = fext[fr.parentJoint] + fr.placement.act(pin.Force(w[:3], w[3:]))
    tau = pin.computeStaticTorque(robot.model, d, q, fext)
    np.testing.assert_allclose(tau[:6], 0.0, atol=1e-9)
    np.testing.assert_allclose(tau[6:], res.tau, atol=1e-9)


def test_double_support_split_is_minimum_norm(robot, statics, q_stand, rng):
    q = pin.integrate(robot.model, q_stand, rng.normal(0.0, 0.1, robot.nv))
    lam = statics.compute(q, ("l", "r"), derivatives=False).wrenches.ravel()
    pin.computeJointJacobians(robot.model, robot.data, q)
    pin.updateFramePlacements(robot.model, robot.data)
    b = np.hstack([pin.getFrameJacobian(robot.model, robot.data, robot.frame_id(f"{s}_sole"),
                                        pin.ReferenceFrame.LOCAL)[:, :6].T for s in "lr"])
    null = np.linalg.svd(b)[2][6:]  # wrench splits that change nothing at the base
    for v in null:
        assert np.linalg.norm(lam + 1e-2 * v) > np.linalg.norm(lam)
    np.testing.assert_allclose(null @ lam, 0.0, atol=1e-8)


def test_standing_is_symmetric(statics, q_stand):
    w = statics.compute(q_stand, ("l", "r"), derivatives=False).wrenches
    assert w[0, 2] == pytest.approx(w[1, 2], rel=1e-6)


def test_no_contact_is_an_error(statics, q_stand):
    with pytest.raises(StaticsError, match="at least one foot"):
        statics.compute(q_stand, ())
