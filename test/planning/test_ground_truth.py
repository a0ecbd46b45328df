"""The friction a perfect perception gives: the scenario cloud and per-pixel true labels agree."""

from __future__ import annotations

import numpy as np

from friction_walk.materials import NO_LABEL, load_materials
from friction_walk.paths import SCENARIO_DIR
from friction_walk.planning.ground_truth import ground_truth_cloud, label_friction
from friction_walk.scenario import load_scenario


def test_label_friction_matches_the_ground_truth_cloud_and_no_label_is_zero():
    cloud = ground_truth_cloud(load_scenario(SCENARIO_DIR / "lab_cloth.yaml"), spacing=0.05)
    labels = np.append(cloud.material, NO_LABEL).reshape(1, -1)
    mean, quantile = label_friction(labels)
    assert mean.shape == quantile.shape == labels.shape and quantile.dtype == np.float32
    np.testing.assert_allclose(quantile[0, :-1], cloud.friction_quantile, rtol=1e-6)
    np.testing.assert_allclose(mean[0, :-1], cloud.friction_mean, rtol=1e-6)
    assert mean[0, -1] == 0.0 and quantile[0, -1] == 0.0
    wood, cloth = load_materials().names.index("wood"), load_materials().names.index("cloth")
    _, q = label_friction(np.array([[wood, cloth]], np.uint8))
    assert q[0, 0] > 0.5 and q[0, 1] == 0.0
