"""Foot placement on synthetic friction clouds: holes, steps, tilted planes, friction patches, NaNs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from friction_walk.cloud import FrictionCloud
from friction_walk.planning.terrain import FootContact, SoleArrays, Terrain, TerrainError, TerrainParams

SOLE_L, SOLE_W = 0.22, 0.12  # [m]
SPACING = 0.01  # [m] of the synthetic grids
HOLE = ((0.4, 0.6), (0.4, 0.6))  # x, y ranges without data
STEP_X = 1.4  # floor at 0 before, 0.1 m after
PATCH = ((0.8, 0.9), (0.1, 0.3))  # low friction, graded 0.1 → 0.3 along x
PILLAR = ((0.1, 0.2), (0.8, 0.9), 0.3)  # x, y ranges, top height


def make_cloud(xyz: np.ndarray, quantile: np.ndarray) -> FrictionCloud:
    shape = xyz.shape[:-1]
    return FrictionCloud(xyz.astype(np.float32), np.zeros((*shape, 3), np.uint8), np.zeros(shape, np.uint8),
                         quantile.astype(np.float32), quantile.astype(np.float32))


def inside(x, y, yaw, px, py) -> np.ndarray:
    """Brute-force test of points against the rotated sole rectangle."""
    u = math.cos(yaw) * (px - x) + math.sin(yaw) * (py - y)
    v = -math.sin(yaw) * (px - x) + math.cos(yaw) * (py - y)
    return (np.abs(u) <= SOLE_L / 2) & (np.abs(v) <= SOLE_W / 2)


def jittered_grid(rng, side: float) -> np.ndarray:
    """Shuffled (N, 2) xy of a side × side grid at SPACING, each point moved by up to 0.3 SPACING:
    an unorganized cloud whose point spacing stays below the support cells."""
    g = np.arange(0.0, side, SPACING) + SPACING / 2
    xy = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    return rng.permutation(xy + rng.uniform(-0.3, 0.3, xy.shape) * SPACING)


@pytest.fixture(scope="module")
def floor_cloud() -> FrictionCloud:
    """Organized 2 m × 1 m grid: a hole (NaN), a 0.1 m step, a graded low-friction patch, a pillar."""
    xs, ys = np.meshgrid(np.arange(0.0, 2.0, SPACING) + SPACING / 2, np.arange(0.0, 1.0, SPACING) + SPACING / 2)
    z = np.where(xs >= STEP_X, 0.1, 0.0)
    (px0, px1), (py0, py1), top = PILLAR
    z[(xs >= px0) & (xs <= px1) & (ys >= py0) & (ys <= py1)] = top
    xyz = np.stack([xs, ys, z], axis=-1)
    (hx0, hx1), (hy0, hy1) = HOLE
    xyz[(xs > hx0) & (xs < hx1) & (ys > hy0) & (ys < hy1)] = np.nan
    q = np.full(xs.shape, 0.8)
    (fx0, fx1), (fy0, fy1) = PATCH
    patch = (xs >= fx0) & (xs <= fx1) & (ys >= fy0) & (ys <= fy1)
    q[patch] = 0.1 + 2.0 * (xs[patch] - fx0)
    return make_cloud(xyz, q)


@pytest.fixture(scope="module")
def floor(floor_cloud) -> Terrain:
    return Terrain(floor_cloud)


@pytest.mark.parametrize("yaw", [0.0, 0.7, math.pi / 2, -2.5])
def test_flat_foot_is_valid_with_the_right_plane(floor, yaw):
    c = floor.evaluate_foot(0.25, 0.6, yaw, SOLE_L, SOLE_W)
    assert c.valid and c.reason == ""
    assert c.height == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(c.normal, [0, 0, 1], atol=1e-6)
    assert c.support == 1.0 and c.roughness < 1e-6
    assert c.friction == pytest.approx(0.8)
    assert c.n_points == pytest.approx(SOLE_L * SOLE_W / SPACING**2, rel=0.15)
    rot = c.rotation
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rot[:, 2], c.normal)
    assert math.atan2(rot[1, 0], rot[0, 0]) == pytest.approx(math.atan2(math.sin(yaw), math.cos(yaw)))


def test_foot_on_the_upper_level_is_valid(floor):
    c = floor.evaluate_foot(1.7, 0.3, 0.3, SOLE_L, SOLE_W)
    assert c.valid and c.height == pytest.approx(0.1, abs=1e-6) and c.support == 1.0


@pytest.mark.parametrize("x, y, yaw", [(0.5, 0.5, 0.0), (0.35, 0.5, 0.0), (0.5, 0.36, math.pi / 2),
                                       (0.5, 0.5, 0.8)])
def test_foot_over_the_hole_is_rejected(floor, x, y, yaw):
    c = floor.evaluate_foot(x, y, yaw, SOLE_L, SOLE_W)
    assert not c.valid and c.reason
    assert c.support < TerrainParams().min_support


@pytest.mark.parametrize("yaw, offset", [(0.0, 0.0), (0.0, 0.05), (math.pi / 2, 0.0), (0.4, -0.04)])
def test_foot_straddling_the_step_is_rejected(floor, yaw, offset):
    c = floor.evaluate_foot(STEP_X + offset, 0.5, yaw, SOLE_L, SOLE_W)
    assert not c.valid and ("supported" in c.reason or "slopes" in c.reason)


def test_outside_the_map_is_rejected(floor):
    c = floor.evaluate_foot(5.0, 5.0, 0.0, SOLE_L, SOLE_W)
    assert not c.valid and c.n_points == 0 and "no cloud points" in c.reason
    assert math.isnan(c.height) and math.isnan(c.friction) and np.isnan(c.normal).all()


@pytest.mark.parametrize("x, y, yaw", [(0.95, 0.2, 0.0), (0.97, 0.25, 0.5), (0.8, 0.32, 1.2), (0.85, 0.2, 0.0)])
def test_friction_is_the_minimum_quantile_under_the_sole(floor_cloud, floor, x, y, yaw):
    pts = floor_cloud.xyz.reshape(-1, 3)
    q = floor_cloud.friction_quantile.reshape(-1)
    ok = np.isfinite(pts).all(axis=1)
    under = ok & inside(x, y, yaw, pts[:, 0], pts[:, 1])
    expected = q[under].min()
    assert expected < 0.8  # the patch is (partly) under the sole
    c = floor.evaluate_foot(x, y, yaw, SOLE_L, SOLE_W)
    assert c.valid and c.friction == pytest.approx(expected)
    assert c.n_points == under.sum()


@pytest.mark.parametrize("x, y, yaw", [(0.67, 0.2, 0.0), (0.66, 0.25, 0.4), (1.02, 0.2, 2.0)])
def test_friction_margin_grows_only_the_friction_rectangle(floor_cloud, floor, x, y, yaw):
    # soles just beside the low-friction patch: the margin brings it in, nothing else changes
    margin = 0.03
    pts = floor_cloud.xyz.reshape(-1, 3)
    q = floor_cloud.friction_quantile.reshape(-1)
    ok = np.isfinite(pts).all(axis=1)
    u = math.cos(yaw) * (pts[:, 0] - x) + math.sin(yaw) * (pts[:, 1] - y)
    v = -math.sin(yaw) * (pts[:, 0] - x) + math.cos(yaw) * (pts[:, 1] - y)
    grown = ok & (np.abs(u) <= SOLE_L / 2 + margin) & (np.abs(v) <= SOLE_W / 2 + margin)
    plain = floor.sole_arrays(x, y, [yaw], SOLE_L, SOLE_W)
    wide = floor.sole_arrays(x, y, [yaw], SOLE_L, SOLE_W, friction_margin=margin)
    assert wide.friction[0] == pytest.approx(q[grown].min()) and wide.friction[0] < 0.79 < plain.friction[0]
    for field in ("count", "fit", "support", "roughness", "slope", "height", "normal"):
        np.testing.assert_array_equal(getattr(wide, field), getattr(plain, field))
    with pytest.raises(TerrainError, match="friction margin"):
        floor.sole_arrays(x, y, [yaw], SOLE_L, SOLE_W, friction_margin=-0.01)
    with pytest.raises(TerrainError, match="finite"):
        floor.sole_arrays(float("nan"), y, [yaw], SOLE_L, SOLE_W)


def test_batched_yaws_equal_single_evaluations(floor):
    yaws = np.arange(16) * 2 * math.pi / 16
    batch = floor.evaluate_yaws(0.92, 0.25, yaws, SOLE_L, SOLE_W)
    for yaw, c in zip(yaws, batch):
        one = floor.evaluate_foot(0.92, 0.25, yaw, SOLE_L, SOLE_W)
        assert (c.valid, c.friction, c.n_points, c.support) == (one.valid, one.friction, one.n_points, one.support)


@pytest.mark.parametrize("gradient, valid", [((0.2, 0.1), True), ((0.6, 0.1), False)])
def test_tilted_plane_gives_its_height_and_normal(rng, gradient, valid):
    a, b = gradient
    xy = jittered_grid(rng, 1.0)
    z = a * xy[:, 0] + b * xy[:, 1] + 0.05
    cloud = make_cloud(np.column_stack([xy, z]), np.full(len(z), 0.7))  # unorganized
    c = Terrain(cloud).evaluate_foot(0.5, 0.4, 0.3, SOLE_L, SOLE_W)
    assert c.height == pytest.approx(a * 0.5 + b * 0.4 + 0.05, abs=1e-6)
    np.testing.assert_allclose(c.normal, np.array([-a, -b, 1.0]) / math.sqrt(1 + a * a + b * b), atol=1e-6)
    assert c.support == 1.0 and c.roughness < 1e-6
    assert c.valid == valid
    if not valid:
        assert "slopes" in c.reason


def test_nan_points_are_ignored(floor_cloud, floor, rng):
    """Sprinkling NaNs over a tenth of the points changes neither the plane nor the validity."""
    xyz = floor_cloud.xyz.copy()
    xyz[rng.random(xyz.shape[:2]) < 0.1] = np.nan
    sparse = Terrain(make_cloud(xyz, floor_cloud.friction_quantile))
    assert len(sparse.points) < len(floor.points)
    for x, y, yaw in [(0.25, 0.6, 0.3), (1.7, 0.3, 0.0), (0.95, 0.2, 0.0)]:
        a, b = floor.evaluate_foot(x, y, yaw, SOLE_L, SOLE_W), sparse.evaluate_foot(x, y, yaw, SOLE_L, SOLE_W)
        assert b.valid == a.valid and b.height == pytest.approx(a.height, abs=1e-6)
        assert np.isfinite(b.normal).all() and b.support >= 0.95


def test_unknown_friction_counts_as_zero(floor_cloud):
    q = floor_cloud.friction_quantile.copy()
    q[60, 25] = np.nan  # the point at (0.255, 0.605), under the sole
    c = Terrain(make_cloud(floor_cloud.xyz, q)).evaluate_foot(0.25, 0.6, 0.0, SOLE_L, SOLE_W)
    assert c.valid and c.friction == 0.0


def test_height_hint_separates_levels(rng):
    """A floor at 0 and a shelf at 0.7 m over the same xy: the hint picks the level."""
    xy = np.concatenate([jittered_grid(rng, 1.0), jittered_grid(rng, 1.0)])
    z = np.repeat([0.0, 0.7], len(xy) // 2)
    terrain = Terrain(make_cloud(np.column_stack([xy, z]), np.full(len(z), 0.6)))
    assert not terrain.evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W).valid
    for level in (0.0, 0.7):
        c = terrain.evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W, z=level + 0.02)
        assert c.valid and c.height == pytest.approx(level, abs=1e-6)


def test_candidates_are_voxel_downsampled_with_upward_normals(floor):
    voxel = TerrainParams().voxel_size
    n_expected = (2.0 * 1.0 - 0.2 * 0.2) / voxel**2  # the floor's area minus the hole, in voxels
    assert len(floor.candidates) == pytest.approx(n_expected, rel=0.1)
    assert floor.candidate_normals.shape == floor.candidates.shape
    flat = (np.abs(floor.candidates[:, 0] - STEP_X) > 0.15) & (floor.candidates[:, 0] > 0.35)
    flat &= ~((floor.candidates[:, 0] < 0.3) & (floor.candidates[:, 1] > 0.7))  # away from the pillar
    assert np.all(floor.candidate_normals[flat, 2] > 0.99)


def test_candidates_near_is_a_horizontal_range_search(floor):
    idx = floor.candidates_near(1.0, 0.5, 0.3)
    d = np.hypot(floor.candidates[:, 0] - 1.0, floor.candidates[:, 1] - 0.5)
    np.testing.assert_array_equal(idx, np.flatnonzero(d <= 0.3))
    upper = floor.candidates_near(1.5, 0.5, 0.3, z=0.1)
    assert len(upper) and np.all(np.abs(floor.candidates[upper, 2] - 0.1) <= TerrainParams().vertical_window)


def test_points_above_the_support_plane_are_obstacles(floor):
    c = floor.evaluate_foot(0.3, 0.6, 0.0, SOLE_L, SOLE_W)
    above = floor.points_above(0.2, 0.8, 0.3, c.position, c.normal)
    (px0, px1), (py0, py1), top = PILLAR
    assert len(above) == pytest.approx((px1 - px0) * (py1 - py0) / SPACING**2, rel=0.25)
    assert np.all(above[:, 2] == pytest.approx(top))
    assert len(floor.points_above(0.2, 0.8, 0.3, c.position, c.normal, clearance=0.5)) == 0
    # the upper level of the step is an obstacle for a foot on the lower one
    assert len(floor.points_above(STEP_X + 0.1, 0.5, 0.05, (1.2, 0.5, 0.0), (0, 0, 1))) > 0


def test_empty_or_all_nan_cloud_is_a_clear_error():
    with pytest.raises(TerrainError, match="no points with data"):
        Terrain(make_cloud(np.zeros((0, 3)), np.zeros(0)))
    with pytest.raises(TerrainError, match="no points with data"):
        Terrain(make_cloud(np.full((4, 5, 3), np.nan), np.zeros((4, 5))))


def test_bad_parameters_are_clear_errors(floor):
    with pytest.raises(TerrainError, match="voxel_size"):
        TerrainParams(voxel_size=0.0)
    with pytest.raises(TerrainError, match="min_support"):
        TerrainParams(min_support=1.5)
    with pytest.raises(TerrainError, match="sole size"):
        floor.evaluate_foot(0.2, 0.2, 0.0, 0.0, SOLE_W)


def test_contact_is_a_plain_record(floor):
    c = floor.evaluate_foot(0.25, 0.6, 0.0, SOLE_L, SOLE_W)
    assert isinstance(c, FootContact)
    np.testing.assert_allclose(c.position, [0.25, 0.6, 0.0], atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_batched_positions_equal_one_evaluation_each(seed):
    """Terrain.sole_batch (many positions, a yaw group each, one compiled call) gives bit for bit
    what sole_arrays gives position by position, on bumpy unorganized clouds with holes."""
    rng = np.random.default_rng(seed)
    xy = jittered_grid(rng, 0.8)
    z = 0.02 * np.sin(7.0 * xy[:, 0]) + rng.normal(0.0, 0.003, len(xy))
    q = rng.uniform(0.0, 1.0, len(xy))
    keep = np.hypot(xy[:, 0] - 0.4, xy[:, 1] - 0.4) > 0.1  # a hole in the middle
    terrain = Terrain(make_cloud(np.column_stack([xy, z])[keep], q[keep]))
    n = int(rng.integers(1, 8))
    xs, ys = rng.uniform(-0.1, 0.9, n), rng.uniform(-0.1, 0.9, n)
    sizes = rng.integers(1, 5, n)
    start = np.r_[0, np.cumsum(sizes)]
    yaws = rng.uniform(-math.pi, math.pi, start[-1])
    batch = terrain.sole_batch(xs, ys, start, yaws, SOLE_L, SOLE_W, friction_margin=0.02)
    for g in range(n):
        one = terrain.sole_arrays(xs[g], ys[g], yaws[start[g]:start[g + 1]], SOLE_L, SOLE_W, friction_margin=0.02)
        for field in SoleArrays._fields:
            np.testing.assert_array_equal(getattr(batch, field)[start[g]:start[g + 1]], getattr(one, field))
        for k, yaw in zip(range(start[g], start[g + 1]), yaws[start[g]:start[g + 1]]):
            assert batch.count[k] == inside(xs[g], ys[g], yaw, terrain.points[:, 0], terrain.points[:, 1]).sum()


def test_friction_within_counts_and_lowest_quantile(floor, rng):
    xy = rng.uniform(-0.1, 2.1, (200, 2))
    count, lowest, _ = floor.friction_within(xy, 0.06)
    d = np.hypot(floor.points[None, :, 0] - xy[:, None, 0], floor.points[None, :, 1] - xy[:, None, 1])
    near = d <= 0.06
    np.testing.assert_array_equal(count, near.sum(axis=1))
    np.testing.assert_array_equal(lowest, np.where(near, floor.friction[None, :], np.inf).min(axis=1))
