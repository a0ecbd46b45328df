"""f_cost and f_RCOF of dense trajectories: the vectorized statics agree with Pinocchio, the wrench
split adds up, slower steps cost more, and walking on a flat floor needs little friction."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import dblquad

from friction_walk.config import load_robot_config
from friction_walk.model.dimensions import rectangle_torsion_lever, sole_size, sole_torsion_lever
from friction_walk.model.posture import standing_configuration
from friction_walk.wholebody.evaluation import distribute_wrench, evaluate, friction_demand, static_torques
from friction_walk.wholebody.kinematics import BatchKinematics
from friction_walk.wholebody.plans import straight_plan
from friction_walk.wholebody.statics import Statics
from friction_walk.wholebody.zmp import multibody_dynamics


@pytest.fixture(scope="module")
def kin(robot):
    return BatchKinematics(robot)


@pytest.mark.parametrize("stance", [("l",), ("r",), ("l", "r")])
def test_vectorized_static_torques_match_pinocchio(robot, leg_ik, kin, rng, stance):
    q0 = standing_configuration(leg_ik, load_robot_config().standing)
    Q = np.stack([pin.integrate(robot.model, q0, rng.normal(0.0, 0.1, robot.nv)) for _ in range(8)])
    poses = kin.joint_poses(Q)
    soles = {s: kin.frame_poses(poses, f"{s}_sole") for s in "lr"}
    batch = static_torques(kin, poses, soles, [stance] * len(Q))
    statics = Statics(robot)
    for i, q in enumerate(Q):
        np.testing.assert_allclose(batch[i], statics.compute(q, stance, derivatives=False).tau, atol=1e-9)


def test_wrench_split_adds_up(rng):
    soles = {s: np.tile(np.eye(4), (3, 1, 1)) for s in "lr"}
    soles["l"][:, 1, 3], soles["r"][:, 1, 3] = 0.1, -0.1
    force, moment = rng.normal(0, 50, (3, 3)), rng.normal(0, 10, (3, 3))
    force[:, 2] += 600.0
    w = distribute_wrench(force, moment, soles, [("l",), ("r",), ("l", "r")])
    assert np.all(w["r"][0] == 0) and np.all(w["l"][1] == 0)
    for i in range(3):
        f = w["l"][i, :3] + w["r"][i, :3]
        m = sum(np.cross(soles[s][i, :3, 3], w[s][i, :3]) + w[s][i, 3:] for s in "lr")
        np.testing.assert_allclose(f, force[i], atol=1e-9)
        np.testing.assert_allclose(m, moment[i], atol=1e-9)


def test_standing_still_costs_its_duration_times_the_torques(robot, leg_ik, kin):
    q0 = standing_configuration(leg_ik, load_robot_config().standing)
    Q = np.repeat(q0[None], 201, axis=0)
    poses = kin.joint_poses(Q)
    soles = {s: kin.frame_poses(poses, f"{s}_sole") for s in "lr"}
    contacts = [("l", "r")] * len(Q)
    costs = evaluate(kin, poses, multibody_dynamics(kin, poses, 0.005), soles, contacts, 0.005)
    tau = Statics(robot).compute(q0, ("l", "r"), derivatives=False).tau
    assert costs.f_cost == pytest.approx(1.0 * float(tau @ tau), rel=1e-9)
    assert costs.rcof < 1e-6  # no tangential force at rest on a flat floor


def test_walking_result_costs(five_stance_result, planner):
    res = five_stance_result
    assert res.cost > 0
    # two 0.12 m steps at the default timing: measured 0.218, of which sliding alone 0.163 (the rest
    # is the swing leg's spin moment on the stance sole); regression bounds tight enough that a wrong
    # force distribution, a lost contact or a lost spin term would leave them
    assert res.rcof == pytest.approx(0.218, abs=0.02) and set(res.rcof_per_side) == {"l", "r"}
    assert res.rcof == max(res.rcof_per_side.values()) and min(res.rcof_per_side.values()) > 0.1
    kin = planner.stabilizer.kin
    poses = kin.joint_poses(res.q)
    dt = float(res.times[1] - res.times[0])
    sliding = evaluate(kin, poses, multibody_dynamics(kin, poses, dt), res.soles, list(res.contacts), dt)
    assert sliding.rcof == pytest.approx(0.163, abs=0.02) and sliding.rcof < res.rcof - 0.03
    assert sliding.f_cost == pytest.approx(res.cost, rel=1e-9)  # the spin counts for friction, not for cost


def test_slower_steps_cost_more(planner):
    fast = planner.plan(straight_plan(2, 0.12, double_support=(0.4, 0.2), single_support=(0.25, 0.25)))
    slow = planner.plan(straight_plan(2, 0.12, double_support=(0.6, 0.3), single_support=(0.4, 0.4)))
    assert slow.cost > fast.cost
    assert slow.rcof < fast.rcof  # gentler accelerations need less friction


def test_friction_demand_is_the_ellipsoidal_limit_surface():
    e = 0.1
    w = np.array([[30.0, 40.0, 500.0, 0.0, 0.0, 0.0],  # sliding only: ‖f_t‖ / f_n
                  [0.0, 0.0, 500.0, 3.0, -2.0, 20.0],  # spinning only: |m_z| / (e f_n); tilting moments do not count
                  [30.0, 40.0, 500.0, 0.0, 0.0, -5.0],  # both: the ellipse's radius
                  [10.0, 0.0, -1.0, 0.0, 0.0, 0.0]])  # a sole that would have to pull
    d = friction_demand(w, e)
    np.testing.assert_allclose(d[:3], [0.1, 0.4, np.hypot(0.1, 0.1)])
    assert d[3] == np.inf
    np.testing.assert_allclose(friction_demand(w[:3], 0.0), [0.1, 0.0, 0.1])  # lever 0: tangential force only


@given(st.floats(0.05, 2.0), st.floats(0.05, 2.0))
@settings(max_examples=30, deadline=None)
def test_rectangle_torsion_lever_is_the_mean_point_distance(length, width):
    exact = dblquad(lambda y, x: np.hypot(x, y), -length / 2, length / 2, -width / 2, width / 2)[0] / (length * width)
    assert rectangle_torsion_lever(length, width) == pytest.approx(exact, rel=1e-4)


def test_sole_levers():
    length, width = sole_size()
    assert sole_torsion_lever("corners") == pytest.approx(np.hypot(length, width) / 2)
    assert 0.4 * sole_torsion_lever("corners") < sole_torsion_lever("uniform") < 0.6 * sole_torsion_lever("corners")
    with pytest.raises(ValueError, match="unknown sole pressure"):
        sole_torsion_lever("soft")

