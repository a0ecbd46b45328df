"""The whole sole polygon against a scenario's true materials (what tests judge plans by)."""

from __future__ import annotations

import numpy as np
import pytest

from friction_walk.model.dimensions import sole_size
from friction_walk.paths import SCENARIO_DIR
from friction_walk.planning.sole_polygon import sole_points, zero_friction_materials, zero_friction_share
from friction_walk.scenario import FootPose, load_scenario


@pytest.fixture(scope="module")
def lab_cloth():
    return load_scenario(SCENARIO_DIR / "lab_cloth.yaml")  # cloth x 0.35..0.75, y -0.45..-0.05


def test_the_grid_covers_the_rectangle_with_its_corners_and_is_dense(rng):
    for _ in range(5):
        foot = FootPose(*rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi))
        p = sole_points(foot)
        corners = foot.corners(sole_size())
        for c in corners:  # every corner is a sample
            assert np.min(np.linalg.norm(p - c, axis=1)) < 1e-12
        length, width = sole_size()
        local = (p - [foot.x, foot.y]) @ np.array([[np.cos(foot.yaw), -np.sin(foot.yaw)],
                                                   [np.sin(foot.yaw), np.cos(foot.yaw)]])
        assert np.all(np.abs(local[:, 0]) <= length / 2 + 1e-9) and np.all(np.abs(local[:, 1]) <= width / 2 + 1e-9)
        # any point of the sole is within half a grid diagonal (spacing 1 cm) of a sample
        q = rng.uniform(-0.5, 0.5, (200, 2)) * [length, width]
        world = q @ np.array([[np.cos(foot.yaw), np.sin(foot.yaw)], [-np.sin(foot.yaw), np.cos(foot.yaw)]]) + \
            [foot.x, foot.y]
        d = np.min(np.linalg.norm(world[:, None] - p[None], axis=2), axis=1)
        assert d.max() <= 0.01 * np.sqrt(2) / 2 + 1e-9
    with pytest.raises(ValueError, match="spacing"):
        sole_points(FootPose(0, 0, 0), spacing=0.0)


def test_a_toe_on_the_cloth_counts_though_the_centre_is_clear(lab_cloth):
    cloth = 9
    foot = FootPose(0.25, -0.25, 0.0)  # centre 10 cm before the cloth; the toe (half length 0.12) 2 cm on it
    assert lab_cloth.material_at(foot.x, foot.y) != cloth  # what a centre check sees
    share = zero_friction_share(lab_cloth, foot)
    assert share == pytest.approx(3 / 25, abs=1e-9)  # the grid's 3 toe-most columns of 25 lie at x >= 0.35
    assert zero_friction_materials(lab_cloth, foot) == ["cloth"]
    assert zero_friction_share(lab_cloth, FootPose(0.2, -0.25, 0.0)) == 0.0  # 3 cm clear of it
    assert zero_friction_materials(lab_cloth, FootPose(0.2, -0.25, 0.0)) == []
    assert zero_friction_share(lab_cloth, FootPose(0.55, -0.25, 0.3)) == 1.0  # wholly on it
    # a yawed sole beside the cloth whose corner reaches in
    yawed = FootPose(0.55, 0.04, 0.5)
    assert lab_cloth.material_at(yawed.x, yawed.y) == 13 and 0.0 < zero_friction_share(lab_cloth, yawed) < 0.1


def test_off_the_floor_is_not_zero_friction_material(lab_cloth):
    assert zero_friction_share(lab_cloth, FootPose(1.65, 0.5, 0.0)) == 0.0  # half off the floor, on wood
    water = load_scenario(SCENARIO_DIR / "outdoor_puddle.yaml")
    puddle = next(p for p in water.floor if p.material == "water")
    centre = FootPose(float(np.mean(puddle.x)), float(np.mean(puddle.y)), 0.0)
    assert zero_friction_share(water, centre) > 0.0 and "water" in zero_friction_materials(water, centre)
