"""Pinocchio and PyBullet load the same robot: mass, COM and every link frame agree."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from friction_walk.sim.bullet import pb
import pytest

from friction_walk.sim.bullet_robot import BulletRobot


@pytest.fixture
def bullet(robot):
    client = pb.connect(pb.DIRECT)
    yield BulletRobot(client, robot)
    pb.disconnect(client)


def test_mass_com_and_link_frames_agree_at_20_random_configurations(robot, bullet, rng):
    for _ in range(20):
        q = robot.random_configuration(rng, pin.SE3.Random().homogeneous)
        bullet.reset(q)
        mass, com = bullet.mass_and_com()
        assert mass == pytest.approx(robot.mass, abs=1e-6)
        np.testing.assert_allclose(com, robot.com(q), atol=1e-6)
        pin_frames = robot.link_poses(q)
        pb_frames = bullet.link_poses()
        assert set(pb_frames) == set(pin_frames)
        for name, pose in pin_frames.items():
            np.testing.assert_allclose(pb_frames[name], pose, atol=1e-6, err_msg=name)
        np.testing.assert_allclose(bullet.configuration()[7:], q[7:], atol=1e-12)
