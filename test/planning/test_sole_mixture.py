"""The friction under a sole by the sole-mixture rule (DESIGN.md section 4): the (1-η)-quantile of
eq. 1 with the class probabilities averaged over the (grown) sole, against scipy root-finding."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq
from scipy.stats import norm

from friction_walk.cloud import FrictionCloud
from friction_walk.materials import load_materials
from friction_walk.perception.friction import pixel_friction
from friction_walk.planning.start_region import fill_start_region
from friction_walk.planning.terrain import Terrain, TerrainError, TerrainParams
from friction_walk.scenario import FootPose, Stance

SOLE_L, SOLE_W = 0.24, 0.13  # [m]
MATERIALS = load_materials()
K = len(MATERIALS)
WOOD, CERAMIC, PAPER, WATER, CLOTH = (MATERIALS.names.index(n) for n in ("wood", "ceramic", "paper", "water", "cloth"))
ZERO = np.array([not m.traversable for m in MATERIALS])


def floor_cloud(rows_at, side: float = 1.0, spacing: float = 0.01) -> FrictionCloud:
    """A flat floor grid; ``rows_at(xy)`` gives each point's (N, K) class probabilities."""
    g = np.arange(0.0, side, spacing) + spacing / 2
    xy = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    probs = np.asarray(rows_at(xy), np.float32)
    known = probs.sum(1) > 0
    n = len(xy)
    mean, q = np.zeros(n, np.float32), np.zeros(n, np.float32)
    fr = pixel_friction(probs[known].astype(np.float64) / probs[known].sum(1, keepdims=True), 0.95)
    mean[known], q[known] = fr.mean, fr.quantile
    xyz = np.column_stack([xy, np.zeros(n)]).astype(np.float32)
    return FrictionCloud(xyz, np.zeros((n, 3), np.uint8), probs.argmax(1).astype(np.uint8), mean, q,
                         probabilities=probs)


def uniform(row: np.ndarray):
    return lambda xy: np.tile(row, (len(xy), 1))


def one_hot(i: int) -> np.ndarray:
    r = np.zeros(K)
    r[i] = 1.0
    return r


def ref_quantile(w: np.ndarray, eta: float = 0.95) -> float:
    """inf{x : F(x) ≥ 1-η} of the mixture with weights ``w`` (scipy), clipped at 0."""
    w = w / w.sum()
    t = 1.0 - eta
    zero = w[MATERIALS.stds == 0].sum()
    if zero >= t:
        return 0.0
    normal = MATERIALS.stds > 0

    def cdf(x):
        return zero + float((w[normal] * norm.cdf(x, MATERIALS.means[normal], MATERIALS.stds[normal])).sum())
    if cdf(0.0) >= t:
        return 0.0
    return brentq(lambda x: cdf(x) - t, 0.0, 5.0, xtol=1e-13)


def inside(x, y, yaw, pts, half_l, half_w):
    u = math.cos(yaw) * (pts[:, 0] - x) + math.sin(yaw) * (pts[:, 1] - y)
    v = -math.sin(yaw) * (pts[:, 0] - x) + math.cos(yaw) * (pts[:, 1] - y)
    return (np.abs(u) <= half_l) & (np.abs(v) <= half_w)


@pytest.mark.parametrize("material", ["wood", "ceramic", "asphalt", "grass", "carpet"])
def test_one_material_gives_that_materials_quantile(material):
    i = MATERIALS.names.index(material)
    c = Terrain(floor_cloud(uniform(one_hot(i)))).evaluate_foot(0.5, 0.5, 0.4, SOLE_L, SOLE_W)
    own = pixel_friction(one_hot(i)[None], 0.95).quantile[0]
    assert c.valid and c.friction == pytest.approx(own, abs=1e-9)
    assert c.friction == pytest.approx(ref_quantile(one_hot(i)), abs=1e-9)


@pytest.mark.parametrize("zero_class", ["paper", "water", "cloth", "snow"])
@pytest.mark.parametrize("share", [0.05, 0.06, 0.2, 1.0])
def test_a_zero_friction_share_of_at_least_one_minus_eta_gives_zero(zero_class, share):
    row = one_hot(WOOD) * (1 - share) + one_hot(MATERIALS.names.index(zero_class)) * share
    c = Terrain(floor_cloud(uniform(row))).evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W)
    assert c.friction == 0.0


@pytest.mark.parametrize("share", [0.005, 0.02, 0.04, 0.049])
def test_a_thinner_zero_friction_share_lowers_q_but_not_to_zero(share):
    wood = pixel_friction(one_hot(WOOD)[None], 0.95).quantile[0]
    row = one_hot(WOOD) * (1 - share) + one_hot(PAPER) * share
    c = Terrain(floor_cloud(uniform(row))).evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W)
    assert 0.0 < c.friction < wood
    assert c.friction == pytest.approx(ref_quantile(row.astype(np.float32).astype(np.float64)), abs=1e-9)


def test_speckle_spread_over_the_sole_is_averaged_not_taken_at_its_worst():
    """Every 40th point reads paper for sure (the pixel minimum would be 0): 2.5 % of the sole."""
    def rows(xy):
        r = np.tile(one_hot(CERAMIC), (len(xy), 1))
        r[::40] = one_hot(PAPER)
        return r
    cloud = floor_cloud(rows)
    mixture = Terrain(cloud, TerrainParams(zero_veto=1.1)).evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W)
    minimum = Terrain(cloud, TerrainParams(sole_friction="minimum")).evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W)
    assert minimum.friction == 0.0 and mixture.friction > 0.5


def test_a_strip_of_water_under_the_sole_still_forbids_it():
    """Water under 10 % of the sole: Q = 0 whether or not the veto is on."""
    def rows(xy):
        return np.where((xy[:, 0] > 0.5 + SOLE_L / 2 - 0.025)[:, None], one_hot(WATER), one_hot(WOOD))
    for veto in (1.0, 1.1):
        c = Terrain(floor_cloud(rows), TerrainParams(zero_veto=veto)).evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W)
        assert c.friction == 0.0


def test_the_veto_zeroes_a_sole_touching_ground_known_to_be_cloth():
    """A corner on certain cloth (1 % of the sole): the veto (default 1.0) forbids it, off it does not."""
    def rows(xy):
        corner = (xy[:, 0] > 0.5 + SOLE_L / 2 - 0.02) & (xy[:, 1] > 0.5 + SOLE_W / 2 - 0.02)
        return np.where(corner[:, None], one_hot(CLOTH), one_hot(WOOD))
    cloud = floor_cloud(rows)
    on = Terrain(cloud).evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W)
    off = Terrain(cloud, TerrainParams(zero_veto=1.1)).evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W)
    assert on.friction == 0.0 and 0.3 < off.friction < pixel_friction(one_hot(WOOD)[None], 0.95).quantile[0]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), yaw=st.floats(-math.pi, math.pi), zero_scale=st.floats(0.0, 0.2),
       margin=st.sampled_from([0.0, 0.015]))
def test_sole_mixture_is_exact_against_scipy_on_random_mixtures(seed, yaw, zero_scale, margin):
    """Random rows per point (a random thin zero-friction share); the terrain's Q equals scipy's
    quantile of the mean row over the points inside the grown sole."""
    rng = np.random.default_rng(seed)

    def rows(xy):
        r = rng.dirichlet(np.full(K, 0.3), len(xy))
        r[:, ZERO] *= zero_scale
        return r / r.sum(1, keepdims=True)
    cloud = floor_cloud(rows)
    terrain = Terrain(cloud, TerrainParams(zero_veto=1.1))
    x, y = rng.uniform(0.35, 0.65, 2)
    got = terrain.sole_arrays(x, y, [yaw], SOLE_L, SOLE_W, friction_margin=margin).friction[0]
    pts = cloud.xyz.astype(np.float64)
    m = inside(x, y, yaw, pts, SOLE_L / 2 + margin, SOLE_W / 2 + margin)
    p = cloud.probabilities.astype(np.float64)
    mean = (p[m] / p[m].sum(1, keepdims=True)).mean(0)
    assert got == pytest.approx(ref_quantile(mean), abs=1e-8)


def test_unknown_points_count_as_zero_friction():
    """Rows of zeros (no probabilities) are a point mass at 0: 10 % of them under the sole give 0."""
    def rows(xy):
        r = np.tile(one_hot(CERAMIC), (len(xy), 1))
        r[::10] = 0.0
        return r
    c = Terrain(floor_cloud(rows), TerrainParams(zero_veto=1.1)).evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W)
    assert c.friction == 0.0


def test_clouds_without_probabilities_fall_back_to_the_minimum():
    cloud = floor_cloud(uniform(one_hot(WOOD)))
    q = cloud.friction_quantile.copy()
    q[::50] = 0.0
    bare = FrictionCloud(cloud.xyz, cloud.rgb, cloud.material, cloud.friction_mean, q)
    t = Terrain(bare)
    assert t.sole_friction == "minimum" and t.evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W).friction == 0.0


def test_bad_rule_parameters_are_clear_errors():
    with pytest.raises(TerrainError, match="sole_friction"):
        TerrainParams(sole_friction="mean")
    with pytest.raises(TerrainError, match="friction_closing"):
        TerrainParams(friction_closing=0.02)
    with pytest.raises(TerrainError, match="eta"):
        TerrainParams(eta=1.0)
    with pytest.raises(TerrainError, match="materials"):
        Terrain(FrictionCloud(np.zeros((3, 3), np.float32), np.zeros((3, 3), np.uint8), np.zeros(3, np.uint8),
                              np.zeros(3, np.float32), np.zeros(3, np.float32),
                              probabilities=np.full((3, 5), 0.2, np.float32)))


def test_region_friction_is_the_mixture_of_the_ground_around():
    """Wood with 3 % paper everywhere: every point's own Q is > 0 and so is the region's; with 6 %, 0."""
    for share, positive in ((0.03, True), (0.06, False)):
        row = one_hot(WOOD) * (1 - share) + one_hot(PAPER) * share
        n, q = Terrain(floor_cloud(uniform(row))).region_friction(0.5, 0.5, 0.25)
        assert n > 1000 and (q > 0.3) == positive
        assert q == pytest.approx(ref_quantile(row.astype(np.float32).astype(np.float64)), abs=1e-9)


def test_hidden_start_ground_takes_the_mixture_seen_nearest_to_it():
    """The floor is seen from x = 0.25 on. Noisy wood on the left, ceramic on the right; each
    hidden point takes the mean probabilities seen within the radius of the seen point nearest to
    it, not one seen pixel's row: the 2 % speckle is averaged (20 seeds: no sole under 0.59)."""
    rng = np.random.default_rng(3)

    def rows(xy):
        base = np.where((xy[:, 1] > 0.5)[:, None], one_hot(WOOD), one_hot(CERAMIC))
        noisy = rng.random(len(xy)) < 0.02
        base[noisy] = one_hot(PAPER)  # 2 % speckle: some pixels read paper for sure
        return base
    full = floor_cloud(rows)
    seen = full.select(full.xyz[:, 0] >= 0.25)
    start = Stance(FootPose(0.1, 0.6, 0.0), FootPose(0.1, 0.4, 0.0))
    filled, added = fill_start_region(seen, start, (SOLE_L, SOLE_W), margin=0.2)  # radius 0.10 m
    assert added > 0
    new = filled.select(np.arange(len(seen.xyz), len(filled.xyz)))
    left, right = new.xyz[:, 1] > 0.51, new.xyz[:, 1] < 0.49  # (points midway belong to either)
    assert np.all(new.material[left] == WOOD) and np.all(new.material[right] == CERAMIC)
    assert np.mean(new.friction_quantile > 0.3) > 0.95  # the speckle is averaged: 2 % paper (a sole averages again)
    terrain = Terrain(filled)
    for foot in (start.left, start.right):
        c = terrain.evaluate_foot(foot.x, foot.y, foot.yaw, SOLE_L, SOLE_W)
        assert c.valid and c.friction > 0.3


def test_hidden_start_ground_continues_what_is_seen_next_to_it_not_a_disc_around_the_sole():
    """Wood, the body hiding 2 cm around each start sole, a cloth seen 11 cm beside the right
    sole's hidden edge. A 25 cm disc around that sole holds > 5 % cloth (a sole mixture of it
    reads Q = 0: the robot would be told it stands on no friction); the ground next to the sole
    is wood, and so is every hidden point and the sole read over them."""
    start = Stance(FootPose(0.5, 0.6, 0.0), FootPose(0.5, 0.4, 0.0))
    edge = 0.4 - SOLE_W / 2 - 0.02  # the right sole's hidden band ends here
    cloth_from = edge - 0.11

    def rows(xy):
        return np.where((xy[:, 1] < cloth_from)[:, None], one_hot(CLOTH), one_hot(WOOD))
    full = floor_cloud(rows)
    xy = full.xyz[:, :2].astype(np.float64)
    hidden = np.zeros(len(xy), bool)
    for f in (start.left, start.right):
        hidden |= (np.abs(xy[:, 0] - f.x) <= SOLE_L / 2 + 0.02) & (np.abs(xy[:, 1] - f.y) <= SOLE_W / 2 + 0.02)
    seen = full.select(~hidden)
    disc = np.hypot(seen.xyz[:, 0] - 0.5, seen.xyz[:, 1] - 0.4) <= 0.25
    assert (seen.material[disc] == CLOTH).mean() > 0.05
    filled, added = fill_start_region(seen, start, (SOLE_L, SOLE_W), margin=0.02)
    new = filled.select(np.arange(len(seen.xyz), len(filled.xyz)))
    assert added > 0 and np.all(new.material == WOOD)
    terrain = Terrain(filled)
    for foot in (start.left, start.right):
        c = terrain.evaluate_foot(foot.x, foot.y, foot.yaw, SOLE_L, SOLE_W)
        assert c.valid and c.friction == pytest.approx(ref_quantile(one_hot(WOOD).astype(np.float64)), abs=1e-6)


class _StripCaps:
    """Caps from a test: ``value`` on the strip x in [x0, x1] (a wet place a memory learned)."""

    def __init__(self, x0: float, x1: float, value: float) -> None:
        self.x0, self.x1, self.value = x0, x1, value

    def friction_caps(self, xy, probabilities, eta):
        assert probabilities is None or probabilities.shape == (len(xy), K)
        return np.where((xy[:, 0] >= self.x0) & (xy[:, 0] <= self.x1), self.value, np.inf)


@settings(max_examples=25, deadline=None)
@given(x=st.floats(0.3, 0.7), yaw=st.floats(-math.pi, math.pi), margin=st.sampled_from([0.0, 0.02]))
def test_a_sole_reads_no_more_than_the_least_cap_under_it(x, yaw, margin):
    """Ceramic with a capped strip (0.15) at x 0.48-0.52: a sole whose grown rectangle holds a strip
    point reads min(mixture Q, 0.15), any other sole its mixture Q; region friction likewise."""
    cloud = floor_cloud(uniform(one_hot(CERAMIC)))
    caps = _StripCaps(0.48, 0.52, 0.15)
    plain, capped = Terrain(cloud), Terrain(cloud, caps=caps)
    got = capped.sole_arrays(x, 0.5, [yaw], SOLE_L, SOLE_W, friction_margin=margin).friction[0]
    free = plain.sole_arrays(x, 0.5, [yaw], SOLE_L, SOLE_W, friction_margin=margin).friction[0]
    pts = cloud.xyz.astype(np.float64)
    m = inside(x, 0.5, yaw, pts, SOLE_L / 2 + margin, SOLE_W / 2 + margin)
    on_strip = bool(((pts[m, 0] >= 0.48) & (pts[m, 0] <= 0.52)).any())
    assert got == pytest.approx(min(free, 0.15) if on_strip else free, abs=1e-12)
    assert free == pytest.approx(ref_quantile(one_hot(CERAMIC)), abs=1e-9)
    assert capped.region_friction(0.5, 0.5, 0.1)[1] == pytest.approx(0.15)
    assert capped.region_friction(0.2, 0.5, 0.1)[1] == pytest.approx(free, abs=1e-9)


def test_caps_lower_the_minimum_rule_too_and_bad_caps_are_clear_errors():
    cloud = floor_cloud(uniform(one_hot(CERAMIC)))
    bare = FrictionCloud(cloud.xyz, cloud.rgb, cloud.material, cloud.friction_mean, cloud.friction_quantile)
    t = Terrain(bare, caps=_StripCaps(0.4, 0.6, 0.1))
    assert t.sole_friction == "minimum"
    assert t.evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W).friction == pytest.approx(0.1)
    assert t.evaluate_foot(0.5, 0.5, 0.0, SOLE_L, SOLE_W).friction < Terrain(bare).evaluate_foot(
        0.5, 0.5, 0.0, SOLE_L, SOLE_W).friction

    class Broken:
        def friction_caps(self, xy, probabilities, eta):
            return np.full(len(xy) - 1, 0.5)
    with pytest.raises(TerrainError, match="one number per point"):
        Terrain(cloud, caps=Broken())


def test_point_weights_and_quantiles_match_the_row_by_row_rule():
    """The terrain's per-point rows (normalized, one-class rows solved once per class, bad rows as
    unknown ground) equal normalizing each row and solving its own quantile."""
    from friction_walk.perception.friction import FrictionMixture
    from friction_walk.planning.terrain import _mixture_weights, _with_unknown

    rng = np.random.default_rng(3)
    materials = load_materials()
    k = len(materials)
    p = rng.dirichlet(np.full(k, 0.3), 3000)
    p[:1000] = np.eye(k)[rng.integers(0, k, 1000)]  # one class: ground truth, saturated pixels
    p = np.round(p * 255) / 255  # quantized as clouds carry them
    p[5], p[6, 2], p[7, 1], p[8, 0] = 0.0, np.nan, -0.1, np.inf  # no distribution: unknown ground
    w, q = _mixture_weights(p.astype(np.float32), 0.95, materials)
    bad = np.zeros(len(p), bool)
    bad[5:9] = True
    expected = np.zeros((len(p), k + 1))
    expected[~bad, :k] = p[~bad].astype(np.float32) / p[~bad].astype(np.float32).astype(np.float64).sum(axis=1)[:, None]
    expected[bad, k] = 1.0
    np.testing.assert_allclose(w, expected, rtol=1e-12, atol=0)
    rows = pixel_friction(w, 0.95, _with_unknown(FrictionMixture.from_materials(materials))).quantile
    np.testing.assert_allclose(q, rows, rtol=1e-12, atol=0)
    assert np.all(q[bad] == 0.0)
