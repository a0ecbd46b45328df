"""Multibody ZMP (vectorized) against Pinocchio's RNEA, the cart-table solve, batch kinematics and IK
against Pinocchio and LegIK, and the stabilized motion's ZMP inside the support polygon."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings, strategies as st

from friction_walk.model.leg_ik import solve_leg_ik
from friction_walk.model.posture import planar_pose
from friction_walk.model.robot import LEG_JOINTS
from friction_walk.sim.physics import GRAVITY
from friction_walk.wholebody.kinematics import BatchKinematics, batch_leg_ik, pinocchio_joint_poses
from friction_walk.wholebody.plot import plot_zmp, support_polygons
from friction_walk.wholebody.schedule import convex_polygon
from friction_walk.wholebody.zmp import cart_table_correction, multibody_dynamics, rnea_zmp, seam_continuation


def test_batch_kinematics_match_pinocchio(robot, rng):
    kin = BatchKinematics(robot)
    Q = np.stack([robot.random_configuration(rng, pin.SE3.Random().homogeneous) for _ in range(10)])
    poses = kin.joint_poses(Q)
    for i in range(10):
        np.testing.assert_allclose(poses[i], pinocchio_joint_poses(robot, Q[i]), atol=1e-12)
        np.testing.assert_allclose(kin.com(poses)[i], robot.com(Q[i]), atol=1e-12)
        np.testing.assert_allclose(kin.frame_poses(poses, "r_sole")[i], robot.frame_pose(Q[i], "r_sole"), atol=1e-12)


def test_recomputing_some_joints_matches_recomputing_all(robot, rng):
    """Stabilization moves the base and recomputes only the legs: the same poses as from scratch."""
    kin = BatchKinematics(robot)
    Q = np.stack([robot.random_configuration(rng, pin.SE3.Random().homogeneous) for _ in range(6)])
    poses = kin.joint_poses(Q)
    moved = Q.copy()
    moved[:, :2] += 0.05
    rng.shuffle(moved[:, 7:].T)  # other joint angles too: only the recomputed joints may follow them
    m = robot.model
    legs = sorted(m.getJointId(f"{s}_{j}") for s in ("l", "r") for j in LEG_JOINTS)
    given = poses.copy()
    given[:, 1, :3, 3] += [0.05, 0.05, 0.0]
    partial = kin.joint_poses(moved, legs, given.copy())
    np.testing.assert_allclose(partial[:, legs], kin.joint_poses(moved)[:, legs], atol=1e-12)
    others = [j for j in range(m.njoints) if j not in legs]
    assert np.array_equal(partial[:, others], given[:, others])  # taken as they are
    with pytest.raises(ValueError, match="joint ids"):
        kin.joint_poses(moved, [m.njoints], partial)


def test_batch_leg_ik_matches_leg_ik(leg_ik, rng):
    n = 40
    pelvis = np.stack([planar_pose(*rng.uniform(-0.05, 0.05, 2), rng.uniform(-0.3, 0.3), 0.74) for _ in range(n)])
    soles = np.stack([planar_pose(rng.uniform(-0.12, 0.12), 0.1 + rng.uniform(-0.04, 0.04), rng.uniform(-0.3, 0.3),
                                  rng.uniform(0.0, 0.06)) for _ in range(n)])
    batch = batch_leg_ik(leg_ik.legs["l"], pelvis, soles)
    for i in range(n):
        np.testing.assert_allclose(batch[i], solve_leg_ik(leg_ik.legs["l"], pelvis[i], soles[i]), atol=1e-12)


def test_multibody_zmp_matches_rnea(robot, five_stance_result):
    """On the dense stabilized motion, with v and a by finite differences of q."""
    res = five_stance_result
    dt = res.times[1] - res.times[0]
    kin = BatchKinematics(robot)
    zmp = multibody_dynamics(kin, kin.joint_poses(res.q), dt).zmp
    for i in range(250, len(res.q) - 1, 97):
        qm, q, qp = res.q[i - 1], res.q[i], res.q[i + 1]
        vm, vp = pin.difference(robot.model, qm, q) / dt, pin.difference(robot.model, q, qp) / dt
        # v at q: the mean of the two one-sided rates transported to q; a: their difference
        v, a = 0.5 * (vm + vp), (vp - vm) / dt
        np.testing.assert_allclose(zmp[i], rnea_zmp(robot, q, v, a), atol=3e-3, err_msg=f"sample {i}")


def test_static_zmp_is_under_the_com(robot, leg_ik, five_stance_result):
    kin = BatchKinematics(robot)
    Q = np.repeat(five_stance_result.q[:1], 50, axis=0)
    dyn = multibody_dynamics(kin, kin.joint_poses(Q), 0.005)
    np.testing.assert_allclose(dyn.zmp, dyn.com[:, :2], atol=1e-9)
    np.testing.assert_allclose(dyn.force[:, 2], robot.mass * GRAVITY)


def test_cart_table_correction_solves_the_ode():
    dt, zc = 0.005, 0.7
    t = np.arange(2000) * dt
    e = np.stack([np.exp(-((t - 5) / 0.4) ** 2), 0.02 * np.sin(2 * np.pi * t / 10)], axis=1)
    dx = cart_table_correction(e, zc, dt)
    ddx = (dx[2:] - 2 * dx[1:-1] + dx[:-2]) / dt ** 2
    np.testing.assert_allclose(dx[1:-1] - zc / GRAVITY * ddx, e[1:-1], atol=1e-4)
    # no wrap-around: a pulse in the middle leaves both ends (far from it) untouched
    assert np.abs(dx[[0, -1], 0]).max() < 1e-6


@settings(max_examples=30, deadline=None)
@given(st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05)), st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)),
       st.integers(350, 850))
def test_a_seam_continuation_meets_the_running_state_and_moves_the_zmp_as_the_cart_table_says(offset, velocity, i):
    """c(seam) = the offset, ċ(seam) = the velocity, c dies out both ways, and after the seam
    c − T² c̈ is the transient it returns (the ZMP it costs), zero before the seam."""
    dt, T, n = 0.005, 0.27, 1200
    offset, velocity = np.array(offset), np.array(velocity)
    c, moved = seam_continuation(n, i, offset, velocity, T, dt)
    np.testing.assert_allclose(c[i], offset, atol=1e-12)
    # C1 through the seam: both one-sided differences tend to the velocity (their error is O(dt c̈),
    # c̈ ~ 2 (|v| + |Δ|/T) / T, and c̈ jumps at the seam)
    slack = 2.0 * dt * (np.abs(velocity).max() + np.abs(offset).max() / T) / T + 1e-12
    for side in ((c[i + 1] - c[i]) / dt, (c[i] - c[i - 1]) / dt):
        np.testing.assert_allclose(side, velocity, atol=slack)
    ddc = (c[2:] - 2 * c[1:-1] + c[:-2]) / dt ** 2
    zmp = c[1:-1] - T ** 2 * ddc
    after = np.arange(1, n - 1) > i
    scale = 1e-3 + np.abs(offset).max() + T * np.abs(velocity).max()
    np.testing.assert_allclose(zmp[after], moved[1:-1][after], atol=2e-3 * scale)
    assert np.all(moved[:i] == 0.0)
    assert np.abs(c[[0, -1]]).max() < 0.02 * scale + 1e-9  # dies out: 1.5 s on either side is ~6 T


def test_stabilized_zmp_stays_in_the_support_polygon(five_stance_result, params):
    res = five_stance_result
    assert res.stabilized
    errs = res.stabilization_errors
    assert errs[-1] < params.stabilization.zmp_tolerance and errs[0] > errs[-1]
    assert all(b < a for a, b in zip(errs, errs[1:]))  # the error falls every iteration
    for idx, corners in support_polygons(res):
        inside = convex_polygon(corners).signed_distance(res.zmp[idx])
        assert inside.max() < 0.0, f"ZMP {inside.max():.4f} m outside at sample {idx[np.argmax(inside)]}"


def test_stabilization_keeps_feet_and_waist_roll(robot, five_stance_result):
    res = five_stance_result
    kin = BatchKinematics(robot)
    poses = kin.joint_poses(res.q)
    for side in "lr":
        np.testing.assert_allclose(kin.frame_poses(poses, f"{side}_sole"), res.soles[side], atol=1e-9)
    base = poses[:, 1, :3, :3]
    assert np.abs(np.arctan2(base[:, 2, 1], base[:, 2, 2])).max() < 1e-3


def test_zmp_plot_is_written(five_stance_result, tmp_path):
    path = tmp_path / "zmp.png"
    plot_zmp(five_stance_result, path)
    assert path.stat().st_size > 10_000
