"""The closing of friction quantiles: against a brute-force closing, and what it keeps and removes
under a sole."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from friction_walk.cloud import FrictionCloud
from friction_walk.planning.friction_closing import close_friction
from friction_walk.planning.terrain import Terrain, TerrainParams

SPACING = 0.01  # [m]
WOOD = 0.68  # a wood quantile (0.88 - 1.645 * 0.12)
SOLE_L, SOLE_W = 0.22, 0.12  # [m]


def brute_force_closing(points: np.ndarray, q: np.ndarray, radius: float) -> np.ndarray:
    near = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1) <= radius
    dilated = np.where(near, q[None, :], -np.inf).max(axis=1)
    return np.where(near, dilated[None, :], np.inf).min(axis=1)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.integers(5, 120), st.sampled_from([0.008, 0.01, 0.015]))
def test_matches_a_brute_force_closing_on_a_grid(seed, n, spacing):
    # On a grid of spacing radius / 3 (the closing's voxel) every voxel holds one point, so the
    # voxelized closing is the exact one: the ball reaches 3 grid steps (and diagonals within that).
    rng = np.random.default_rng(seed)
    cells = rng.choice(12 * 12 * 2, size=n, replace=False)
    ix, iy, iz = cells % 12, (cells // 12) % 12, cells // 144
    points = (np.column_stack([ix, iy, iz]) + 0.5) * spacing
    radius = 3.0 * spacing * (1.0 + 1e-4)
    q = rng.choice([0.0, 0.3, WOOD, 0.9], size=n) * rng.uniform(0.5, 1.0, n)
    closed = close_friction(points, q, radius)
    np.testing.assert_allclose(closed, brute_force_closing(points, q, radius))
    assert np.all(closed >= q)  # a closing never lowers friction


def test_zero_radius_and_lone_points_are_left_alone():
    q = np.array([0.0, 0.5, 0.9])
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    np.testing.assert_array_equal(close_friction(points, q, 0.0), q)
    np.testing.assert_array_equal(close_friction(points, q, 0.05), q)  # no neighbours within 5 cm


def floor(q_of_xy) -> FrictionCloud:
    g = np.arange(0.0, 1.0, SPACING) + SPACING / 2
    xx, yy = np.meshgrid(g, g)
    xyz = np.stack([xx, yy, np.zeros_like(xx)], -1).reshape(-1, 3)
    q = q_of_xy(xyz[:, 0], xyz[:, 1]).astype(np.float32)
    return FrictionCloud(xyz.astype(np.float32), np.zeros((len(q), 3), np.uint8), np.zeros(len(q), np.uint8), q, q)


def sole_friction(cloud: FrictionCloud, closing: float, x: float = 0.5, y: float = 0.5) -> float:
    return Terrain(cloud, TerrainParams(friction_closing=closing, sole_friction="minimum")).evaluate_foot(x, y, 0.0, SOLE_L, SOLE_W).friction


def test_a_speck_under_the_sole_is_segmentation_noise():
    # 2 x 2 cm of zero-friction pixels inside wood: thinner than twice a 2 cm closing radius
    speck = floor(lambda x, y: np.where((np.abs(x - 0.52) < 0.01) & (np.abs(y - 0.49) < 0.01), 0.0, WOOD))
    assert sole_friction(speck, 0.0) == 0.0  # the plain minimum (DESIGN.md)
    assert sole_friction(speck, 0.02) == np.float32(WOOD)


def test_a_slippery_region_counts_to_its_border():
    # cloth from x = 0.6 m on; the sole (centre 0.5, half-length 0.11) reaches 1 cm into it
    cloth = floor(lambda x, y: np.where(x > 0.6, 0.0, WOOD))
    for closing in (0.0, 0.02, 0.03):
        assert sole_friction(cloth, closing) == 0.0
        assert sole_friction(cloth, closing, x=0.45) == np.float32(WOOD)  # 4 cm clear of it
    # a 5 cm wide strip across the sole: wider than twice 2 cm, so it stays
    strip = floor(lambda x, y: np.where(np.abs(x - 0.5) < 0.025, 0.0, WOOD))
    assert sole_friction(strip, 0.02) == 0.0
