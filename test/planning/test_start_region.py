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


def test_with_probabilities_a_sole_with_no_floor_seen_near_it_takes_the_nearest_seen_floor():
    """A walking camera looks ahead, and the map lets the views under a halted robot go: with no
    floor seen within the radius, the hidden ground takes the mixture of the floor seen nearest
    (as the minimum rule takes the nearest point's), not "unknown" (friction 0, no plan)."""
    from friction_walk.materials import load_materials

    materials = load_materials()
    k, wood, ceramic = len(materials), materials.by_name("wood").id, materials.by_name("ceramic").id
    cloud = _floor(0.6)  # nothing within 0.25 m of the soles at x = 0
    probs = np.zeros((len(cloud.xyz), k), np.float32)
    probs[:, wood] = np.where(cloud.xyz[:, 1] > 0, 1.0, 0.0)
    probs[:, ceramic] = 1.0 - probs[:, wood]
    cloud = FrictionCloud(cloud.xyz, cloud.rgb, cloud.material, cloud.friction_mean, cloud.friction_quantile,
                          probabilities=probs)
    filled, added = fill_start_region(cloud, START, (0.24, 0.13), margin=0.05, radius=0.25, materials=materials)
    new = slice(len(cloud.xyz), None)
    assert added > 0
    y = filled.xyz[new][:, 1]
    assert np.all(filled.probabilities[new][y > 0.02, wood] > 0.5)  # the left sole's nearest seen floor: wood
    assert np.all(filled.probabilities[new][y < -0.02, ceramic] > 0.5)
    assert np.all(filled.friction_quantile[new] > 0.5)
