"""The Pinocchio model: loads without ROS, Jacobians agree with finite differences."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from friction_walk.model.robot import RobotModel, RobotModelError

SRC = Path(__file__).resolve().parents[2] / "src" / "friction_walk"


def test_core_library_imports_no_ros():
    modules = sorted(
        "friction_walk." + ".".join(p.relative_to(SRC).with_suffix("").parts)
        for p in SRC.rglob("*.py")
        if "ros" not in p.relative_to(SRC).parts and p.name not in ("__main__.py",)
    )
    modules = [m.removesuffix(".__init__") for m in modules]
    code = ("import importlib, sys\n"
            f"for m in {modules!r}: importlib.import_module(m)\n"
            "bad = sorted(k for k in sys.modules if k.split('.')[0] in "
            "('rospy', 'rosbag', 'roslib', 'genpy', 'sensor_msgs', 'std_msgs', 'tf2_ros'))\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_model_shape(robot):
    assert robot.nq == 7 + 24 and robot.nv == 6 + 24
    assert robot.joint_names[:6] == ["l_hip_yaw", "l_hip_roll", "l_hip_pitch", "l_knee_pitch", "l_ankle_pitch",
                                     "l_ankle_roll"]
    assert robot.mass == pytest.approx(63.9)


def test_unknown_names_are_reported(robot):
    with pytest.raises(RobotModelError, match="unknown frame 'l_toe'"):
        robot.frame_id("l_toe")
    with pytest.raises(RobotModelError, match="unknown joint 'l_wrist'"):
        robot.q_index("l_wrist")
    with pytest.raises(RobotModelError, match="does not contain a valid URDF"):
        RobotModel(urdf_xml="<robot")


def _integrate(robot, q, dv):
    return pin.integrate(robot.model, q, dv)


@pytest.mark.parametrize("frame", ["l_sole", "r_sole", "head", "multisense/left_camera_optical_frame"])
def test_frame_jacobian_matches_finite_differences(robot, rng, frame):
    for _ in range(5):
        base = pin.SE3.Random().homogeneous
        q = robot.random_configuration(rng, base)
        jac = robot.frame_jacobian(q, frame)  # LOCAL_WORLD_ALIGNED
        t0 = robot.frame_pose(q, frame)
        eps = 1e-7
        num = np.zeros((6, robot.nv))
        for k in range(robot.nv):
            dv = np.zeros(robot.nv)
            dv[k] = eps
            t1 = robot.frame_pose(_integrate(robot, q, dv), frame)
            num[:3, k] = (t1[:3, 3] - t0[:3, 3]) / eps
            num[3:, k] = pin.log3(t1[:3, :3] @ t0[:3, :3].T) / eps
        np.testing.assert_allclose(jac, num, atol=2e-6)


def test_com_jacobian_matches_finite_differences(robot, rng):
    q = robot.random_configuration(rng, pin.SE3.Random().homogeneous)
    jac = robot.com_jacobian(q)
    c0 = robot.com(q)
    eps = 1e-7
    num = np.stack([(robot.com(_integrate(robot, q, eps * np.eye(robot.nv)[k])) - c0) / eps for k in range(robot.nv)],
                   axis=1)
    np.testing.assert_allclose(jac, num, atol=2e-6)
