"""The shipped URDF is the generated one, and describes a WABIAN-2-class humanoid."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from friction_walk.model.urdf_gen import UrdfGenerationError, generate_urdf
from friction_walk.paths import ROBOT_URDF

ROOT = ET.parse(ROBOT_URDF).getroot()


def test_committed_urdf_is_generated_from_the_dimensions():
    assert ROBOT_URDF.read_text() == generate_urdf(), "run `friction_walk generate-urdf`"


def test_mass_and_height_are_wabian2_class(robot, leg_ik):
    from friction_walk.config import StandingConfig
    from friction_walk.model.posture import standing_configuration

    assert 60.0 <= robot.mass <= 68.0
    # straight legs, feet flat on the floor: the top of the head is about 1.5 m up
    q = standing_configuration(leg_ik, StandingConfig(pelvis_height=0.81, feet_y=0.08))
    head = robot.frame_pose(q, "head")
    geom = ROOT.find("link[@name='head']/collision")
    size = [float(v) for v in geom.find("geometry/box").get("size").split()]
    centre_z = float(geom.find("origin").get("xyz").split()[2])
    top = head[2, 3] + centre_z + size[2] / 2.0
    assert 1.45 <= top <= 1.55


def test_collision_shapes_are_primitives_and_inertias_physical():
    for link in ROOT.iter("link"):
        for geom in link.iter("geometry"):
            assert [c.tag for c in geom] in (["box"], ["cylinder"], ["sphere"]), link.get("name")
        inertial = link.find("inertial")
        assert inertial is not None, f"{link.get('name')} has no inertial (PyBullet would invent 1 kg)"
        m = float(inertial.find("mass").get("value"))
        i = inertial.find("inertia")
        d = np.array([float(i.get(k)) for k in ("ixx", "iyy", "izz")])
        if m > 0:
            assert np.all(d > 0)
            assert d[0] + d[1] >= d[2] and d[1] + d[2] >= d[0] and d[0] + d[2] >= d[1]  # triangle inequality


def test_joints_have_limits_and_the_expected_structure():
    joints = {j.get("name"): j for j in ROOT.iter("joint")}
    revolute = [n for n, j in joints.items() if j.get("type") == "revolute"]
    assert len(revolute) == 24
    for n in revolute:
        lim = joints[n].find("limit")
        assert float(lim.get("lower")) < float(lim.get("upper")), n
        assert float(lim.get("velocity")) > 0 and float(lim.get("effort")) > 0, n
    for side in "lr":
        for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch", "ankle_roll"):
            assert f"{side}_{j}" in revolute
        for j in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow_pitch"):
            assert f"{side}_{j}" in revolute
    assert {"trunk_yaw", "trunk_roll", "neck_yaw", "neck_pitch"} <= set(revolute)


def test_stereo_head_frames(robot):
    q = robot.neutral()
    left = robot.frame_pose(q, "multisense/left_camera_optical_frame")
    right = robot.frame_pose(q, "multisense/right_camera_optical_frame")
    assert np.linalg.norm(left[:3, 3] - right[:3, 3]) == pytest.approx(0.07, abs=1e-12)
    # optical frame: z forward (+x of the robot), x right (-y), y down (-z)
    np.testing.assert_allclose(left[:3, 2], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(left[:3, 0], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(left[:3, 1], [0, 0, -1], atol=1e-12)


def test_malformed_dimensions_give_a_clear_error(tmp_path):
    bad = tmp_path / "dims.yaml"
    bad.write_text("base: {mass: 9}\n")
    with pytest.raises(UrdfGenerationError, match="malformed robot dimensions"):
        generate_urdf(bad)
    bad.write_text("- just\n- a list\n")
    with pytest.raises(UrdfGenerationError, match="expected a mapping"):
        generate_urdf(bad)
