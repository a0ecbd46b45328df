"""The ground hidden by the robot's own body around the start stance."""

from __future__ import annotations

import numpy as np

from friction_walk.cloud import FrictionCloud
from friction_walk.planning.start_region import fill_start_region
from friction_walk.scenario import FootPose, Stance


def _floor(x0: float) -> FrictionCloud:
    """A floor seen only from x0 on: wood (Q 0.68) at y > 0, ceramic (Q 0.89) at y < 0."""
    xs, ys = np.meshgrid(np.arange(x0, 1.0, 0.01), np.arange(-0.5, 0.5, 0.01))
    xyz = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], 1).astype(np.float32)
    q = np.where(xyz[:, 1] > 0, 0.68, 0.89).astype(np.float32)
    mat = np.where(xyz[:, 1] > 0, 13, 8).astype(np.uint8)
    return FrictionCloud(xyz, np.zeros((len(q), 3), np.uint8), mat, q, q)


START = Stance(FootPose(0.0, 0.1, 0.0), FootPose(0.0, -0.1, 0.0))


def test_fills_only_the_unseen_ground_around_the_feet_with_the_nearest_friction():
    cloud = _floor(0.2)
    filled, added = fill_start_region(cloud, START, (0.24, 0.13), margin=0.2)
    assert added > 0 and len(filled.xyz) == len(cloud.xyz) + added
    new = filled.xyz[len(cloud.xyz):]
    assert np.all(new[:, 0] < 0.2 + 0.011) and np.all(new[:, 2] == 0.0)
    q = filled.friction_quantile[len(cloud.xyz):]
    np.testing.assert_allclose(q[new[:, 1] > 0.01], 0.68, rtol=1e-6)  # in front of the left foot: wood
    np.testing.assert_allclose(q[new[:, 1] < -0.01], 0.89, rtol=1e-6)
    assert np.all(np.abs(new[:, 1]) <= 0.1 + 0.065 + 0.2 + 0.01)  # within the margin (one grid cell)


def test_adds_nothing_where_the_camera_sees_the_ground():
    _, added = fill_start_region(_floor(-0.6), START, (0.24, 0.13), margin=0.2)
    assert added == 0
