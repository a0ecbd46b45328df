"""The friction map: clouds fused per voxel (a range-weighted linear opinion pool of the class
probabilities, or one observation winning under the older policies), bounded per voxel by age
and by a voxel count,
time jumps; clouds without probabilities."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.stats import norm

from friction_walk.cloud import FrictionCloud
from friction_walk.materials import NO_LABEL, load_materials
from friction_walk.perception.friction import pixel_friction
from friction_walk.planning import friction_map as fm
from friction_walk.planning.friction_map import (MIN_RANGE, POLICIES, FrictionMap, FrictionMapError,
                                                 FrictionMapParams, voxel_keys)

VOXEL = 0.1
MAT = load_materials()
K = len(MAT)
WOOD, CERAMIC, PAPER, CLOTH = (MAT.by_name(n).id for n in ("wood", "ceramic", "paper", "cloth"))


def _row(**shares: float) -> np.ndarray:
    """A probability row: the named materials' shares, the rest spread evenly over the others."""
    p = np.zeros(K, np.float64)
    for name, v in shares.items():
        p[MAT.by_name(name).id] = v
    rest = 1.0 - p.sum()
    others = p == 0
    p[others] = rest / others.sum()
    return p.astype(np.float32)


def _cloud(xyz, q, stamp: float, frame: str = "map", material: int = 13, probs=None) -> FrictionCloud:
    xyz = np.asarray(xyz, np.float32).reshape(-1, 3)
    q = np.broadcast_to(np.asarray(q, np.float32), (len(xyz),)).copy()
    p = None if probs is None else np.broadcast_to(np.asarray(probs, np.float32), (len(xyz), K)).copy()
    return FrictionCloud(xyz, np.zeros((len(xyz), 3), np.uint8), np.full(len(xyz), material, np.uint8), q, q,
                         frame, stamp, p)


def _floor(x0: float, x1: float, q: float, stamp: float, material: int = 13, probs=None) -> FrictionCloud:
    """Floor points (z = 0) at the voxel centres of x0..x1 by y -0.2..0.2."""
    xs, ys = np.meshgrid(np.arange(x0, x1 - 1e-9, VOXEL) + VOXEL / 2, np.arange(-0.2, 0.2 - 1e-9, VOXEL) + VOXEL / 2)
    return _cloud(np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], 1), q, stamp, material=material,
                  probs=probs)


def _q_at(cloud: FrictionCloud, x: float, y: float) -> float:
    i = int(np.argmin(np.hypot(cloud.xyz[:, 0] - x, cloud.xyz[:, 1] - y)))
    return float(cloud.friction_quantile[i])


def _map(**kw) -> FrictionMap:
    return FrictionMap(FrictionMapParams(voxel_size=VOXEL, **kw))


def _quantile(p: np.ndarray, eta: float = 0.95) -> float:
    return float(pixel_friction(np.asarray(p, np.float64).reshape(1, -1), eta).quantile[0])


# -- fusion ------------------------------------------------------------------------------------------


def test_fuse_is_the_default_policy_and_first():
    assert POLICIES[0] == "fuse" and FrictionMapParams().policy == "fuse" and FrictionMapParams().eta == 0.95
    assert set(POLICIES) == {"fuse", "nearest", "newest", "lowest"}


def test_views_of_different_ground_are_merged():
    m = _map()
    m.add(_floor(0.0, 0.5, 0.0, 1.0, probs=_row(wood=0.99)), np.array([0.0, 0.0, 1.4]))  # at the feet
    m.add(_floor(0.5, 1.5, 0.0, 2.0, probs=_row(ceramic=0.99)), np.array([0.0, 0.0, 1.4]))  # ahead
    c = m.cloud()
    assert len(c.xyz) == 5 * 4 + 10 * 4 and c.frame_id == "map" and c.stamp == 2.0
    assert c.probabilities is not None and c.probabilities.shape == (60, K)
    assert _q_at(c, 0.25, 0.0) == pytest.approx(_quantile(_row(wood=0.99)), abs=1e-6)
    assert _q_at(c, 1.2, 0.0) == pytest.approx(_quantile(_row(ceramic=0.99)), abs=1e-6)
    assert m.stamps == (1.0, 2.0) and m.cells_per_cloud == (20, 40)


def test_two_views_of_a_voxel_fuse_to_their_range_weighted_mean():
    m = _map(recency=0.0)  # the range rule alone (stamps differ)
    pa, pb = _row(wood=0.9, paper=0.06), _row(ceramic=0.7, snow=0.2)
    oa, ob = np.array([0.05, 0.05, 1.0]), np.array([0.05, -2.95, 4.0])  # 1 m and 5 m from the point
    m.add(_cloud([[0.05, 0.05, 0.0]], 0.0, 1.0, probs=pa), oa)
    m.add(_cloud([[0.05, 0.05, 0.0]], 0.0, 2.0, probs=pb), ob)
    c = m.cloud()
    wa, wb = 1.0 / 1.0 ** 2, 1.0 / 5.0 ** 2
    fused = (wa * pa + wb * pb) / (wa + wb)
    np.testing.assert_allclose(c.probabilities[0], fused, atol=1e-6)
    fr = pixel_friction(fused.reshape(1, -1).astype(np.float64))
    assert c.friction_quantile[0] == pytest.approx(fr.quantile[0], abs=1e-6)
    assert c.friction_mean[0] == pytest.approx(fr.mean[0], abs=1e-6)
    assert c.material[0] == WOOD and len(c.xyz) == 1


def test_a_far_view_does_not_override_a_near_view():
    near, far = np.array([0.0, 0.0, 1.0]), np.array([-8.0, 0.0, 6.0])  # ~1 m and ~10 m away
    wood, paper = _row(wood=0.98), _row(paper=0.9)
    m = _map(recency=0.0)  # the range rule alone (stamps differ)
    m.add(_floor(0.0, 1.0, 0.0, 1.0, probs=wood), near)
    m.add(_floor(0.0, 1.0, 0.0, 2.0, probs=paper), far)  # newer but far: outweighed ~100:1
    c = m.cloud()
    assert (c.material == WOOD).all()
    assert (c.probabilities[:, PAPER] < 0.02).all()
    assert (c.friction_quantile > 0.6).all()  # a paper share this low does not zero the wood
    newest = _map(policy="newest")
    newest.add(_floor(0.0, 1.0, 0.0, 1.0, probs=wood), near)
    newest.add(_floor(0.0, 1.0, 0.0, 2.0, probs=paper), far)
    assert np.allclose(newest.cloud().friction_quantile, 0.0)  # what "newest wins" would do


def test_a_cloud_weight_scales_its_observations():
    m = _map(recency=0.0)  # the range rule alone (stamps differ)
    pa, pb = _row(wood=0.95), _row(cloth=0.95)
    o = np.array([0.05, 0.05, 1.0])  # the same range for both
    m.add(_cloud([[0.05, 0.05, 0.0]], 0.0, 1.0, probs=pa), o, weight=1.0)
    m.add(_cloud([[0.05, 0.05, 0.0]], 0.0, 2.0, probs=pb), o, weight=0.25)
    np.testing.assert_allclose(m.cloud().probabilities[0], (pa + 0.25 * pb) / 1.25, atol=1e-6)
    with pytest.raises(FrictionMapError, match="weight"):
        m.add(_cloud([[0.05, 0.05, 0.0]], 0.0, 3.0, probs=pa), o, weight=0.0)
    with pytest.raises(FrictionMapError, match="sensor origin"):
        m.add(_cloud([[0.05, 0.05, 0.0]], 0.0, 3.0, probs=pa), np.array([0.0, np.nan, 1.0]))


def test_ranges_below_the_floor_weigh_as_the_floor():
    m = _map(recency=0.0)  # the range rule alone (stamps differ)
    pa, pb = _row(wood=0.95), _row(cloth=0.95)
    m.add(_cloud([[0.05, 0.05, 0.0]], 0.0, 1.0, probs=pa), np.array([0.05, 0.05, 0.01]))  # 1 cm away
    m.add(_cloud([[0.05, 0.05, 0.0]], 0.0, 2.0, probs=pb), np.array([0.05, 0.05, MIN_RANGE]))
    np.testing.assert_allclose(m.cloud().probabilities[0], (pa + pb) / 2, atol=1e-6)


def test_within_one_cloud_the_points_of_a_voxel_are_averaged():
    m = _map()
    pts = [[0.01, 0.01, 0.0], [0.05, 0.05, 0.0], [0.09, 0.02, 0.0]]
    rows = np.stack([_row(wood=0.9), _row(wood=0.6, paper=0.3), 2.0 * _row(ceramic=0.9)])  # the last unnormalized
    cloud = FrictionCloud(np.asarray(pts, np.float32), np.zeros((3, 3), np.uint8), np.zeros(3, np.uint8),
                          np.zeros(3, np.float32), np.zeros(3, np.float32), "map", 1.0, rows)
    assert m.add(cloud, np.array([0.0, 0.0, 1.0])) == 1
    c = m.cloud()
    expected = (rows / rows.sum(1, keepdims=True)).mean(0)
    np.testing.assert_allclose(c.probabilities[0], expected, atol=1e-6)
    np.testing.assert_allclose(c.xyz[0], np.mean(pts, axis=0), atol=1e-6)
    assert c.friction_quantile[0] == pytest.approx(_quantile(expected), abs=1e-6)


def test_unknown_rows_are_no_evidence_and_unknown_voxels_are_not_safe():
    m = _map()
    wood = _row(wood=0.97)
    pts = [[0.05, 0.05, 0.0], [0.55, 0.05, 0.0]]
    m.add(_cloud(pts, 0.0, 1.0, probs=np.stack([np.zeros(K), wood])), np.array([0.0, 0.0, 1.0]))
    m.add(_cloud(pts, 0.0, 2.0, probs=np.stack([np.zeros(K), np.full(K, np.nan)])), np.array([0.0, 0.0, 1.0]))
    m.add(_cloud(pts[1:], 0.0, 3.0, probs=np.zeros((1, K))), np.array([0.0, 0.0, 1.0]))
    c = m.cloud()
    order = np.argsort(c.xyz[:, 0])
    assert c.material[order].tolist() == [NO_LABEL, WOOD]
    assert c.friction_quantile[order[0]] == 0.0 and c.friction_mean[order[0]] == 0.0
    assert (c.probabilities[order[0]] == 0).all()
    np.testing.assert_allclose(c.probabilities[order[1]], wood, atol=1e-6)  # unknown views left out


def test_fused_quantile_is_exact_and_between_the_views(rng=np.random.default_rng(3)):
    """The pool's quantile against scipy on random views: the root of the pooled mixture's cdf,
    and never outside the views' own quantiles (what keeps the fused map calibrated)."""
    means, stds = MAT.means, MAT.stds
    eta = 0.9
    for _ in range(25):
        n = int(rng.integers(2, 6))
        rows = rng.dirichlet(np.full(K, 0.3), n).astype(np.float32)
        rows[:, MAT.stds == 0] *= rng.uniform(0, 0.3)  # keep some views above 0
        rows /= rows.sum(1, keepdims=True)
        origins = rng.uniform(-3, 3, (n, 3)) + np.array([0, 0, 3.5])
        m = _map(eta=eta, recency=0.0)  # the range rule alone
        for i in range(n):
            m.add(_cloud([[0.05, 0.05, 0.0]], 0.0, float(i), probs=rows[i]), origins[i])
        c = m.cloud()
        w = 1.0 / np.maximum(np.linalg.norm(origins - [0.05, 0.05, 0.0], axis=1), MIN_RANGE) ** 2
        pool = (w[:, None] * rows.astype(np.float64)).sum(0) / w.sum()

        def cdf(x, p=pool):
            cont = stds > 0
            return float((p[cont] * norm.cdf((x - means[cont]) / stds[cont])).sum() + p[~cont][means[~cont] <= x].sum())

        t = 1 - eta
        expected = 0.0 if cdf(0.0) >= t else brentq(lambda x: cdf(x) - t, 0.0, 3.0, xtol=1e-12)
        assert c.friction_quantile[0] == pytest.approx(expected, abs=2e-5)
        views = [_quantile(r, eta) for r in rows]
        assert min(views) - 1e-6 <= c.friction_quantile[0] <= max(views) + 1e-6


# -- clouds without probabilities ---------------------------------------------------------------------


def test_clouds_without_probabilities_take_the_lowest_quantile():
    m = _map()
    m.add(_cloud([[0.01, 0.01, 0.0], [0.05, 0.05, 0.0], [0.09, 0.02, 0.0]], [0.7, 0.3, 0.9], 1.0), np.zeros(3))
    c = m.cloud()
    assert len(c.xyz) == 1 and c.friction_quantile[0] == pytest.approx(0.3) and c.probabilities is None
    np.testing.assert_allclose(c.xyz[0], [0.05, 0.08 / 3, 0.0], atol=1e-6)  # the points' mean
    m.add(_floor(0.0, 0.1, 0.5, 2.0), np.array([0.0, 0.0, 1.0]))  # a nearer view, higher quantile: loses
    assert _q_at(m.cloud(), 0.05, 0.05) == pytest.approx(0.3) and _q_at(m.cloud(), 0.05, -0.05) == 0.5
    m.add(_cloud([[0.02, 0.02, 0.0], [0.03, 0.03, 0.0]], [0.9, np.nan], 3.0), np.zeros(3))
    assert np.isnan(_q_at(m.cloud(), 0.05, 0.05))  # unknown is lowest


def test_a_cloud_without_probabilities_among_fused_ones():
    """The fused probabilities count as one observation; the lowest quantile wins; no probabilities."""
    m = _map()
    o = np.array([0.0, 0.0, 1.0])
    m.add(_floor(0.0, 0.2, 0.0, 1.0, probs=_row(wood=0.97)), o)
    m.add(_floor(0.0, 0.2, 0.0, 2.0, probs=_row(wood=0.99)), o)
    fused_q = m.cloud().friction_quantile.copy()
    assert m.cloud().probabilities is not None
    m.add(_floor(0.1, 0.3, 0.2, 3.0), o)  # an old cloud: quantiles only
    c = m.cloud()
    assert c.probabilities is None and len(c.xyz) == 12
    q = {round(float(x), 2): float(v) for x, v in zip(c.xyz[:, 0], c.friction_quantile)}
    assert q[0.05] == pytest.approx(float(fused_q[0]), abs=1e-6) and q[0.15] == pytest.approx(0.2) \
        and q[0.25] == pytest.approx(0.2)


# -- the older policies -------------------------------------------------------------------------------


def test_nearest_view_wins_a_voxel_seen_twice_with_its_probabilities():
    m = _map(policy="nearest")
    near, far = np.array([0.0, 0.0, 1.0]), np.array([-2.0, 0.0, 1.0])
    m.add(_floor(0.0, 1.0, 0.0, 1.0, probs=_row(wood=0.99)), near)
    m.add(_floor(0.0, 1.0, 0.0, 2.0, probs=_row(paper=0.99)), far)  # newer but farther: loses
    c = m.cloud()
    assert (c.material == WOOD).all() and np.allclose(c.probabilities, _row(wood=0.99), atol=1e-6)
    m.add(_floor(0.0, 1.0, 0.0, 3.0, probs=_row(ceramic=0.99)), near)  # as near as the first and newer: wins
    assert (m.cloud().material == CERAMIC).all()
    assert len(m.cloud().xyz) == 40  # one point per voxel whatever the number of views


@pytest.mark.parametrize(("policy", "expected"), [("newest", 0.8), ("lowest", 0.2), ("nearest", 0.2)])
def test_other_policies_without_probabilities(policy, expected):
    m = _map(policy=policy)
    m.add(_floor(0.0, 1.0, 0.2, 1.0), np.zeros(3))
    m.add(_floor(0.0, 1.0, 0.8, 2.0), np.array([5.0, 0.0, 0.0]))
    assert np.allclose(m.cloud().friction_quantile, expected) and m.cloud().probabilities is None


def test_lowest_policy_with_probabilities():
    m = _map(policy="lowest")
    m.add(_floor(0.0, 1.0, 0.0, 1.0, probs=_row(wood=0.99)), np.zeros(3))
    m.add(_floor(0.0, 1.0, 0.0, 2.0, probs=_row(grass=0.99)), np.zeros(3))
    c = m.cloud()
    assert (c.material == MAT.by_name("grass").id).all()
    assert np.allclose(c.friction_quantile, _quantile(_row(grass=0.99)), atol=1e-6)


# -- geometry, memory, time ------------------------------------------------------------------------------


@pytest.mark.parametrize("with_probs", [False, True])
def test_floor_points_either_side_of_zero_share_a_voxel_and_obstacles_keep_their_own(with_probs):
    m = _map()
    probs = _row(wood=0.99) if with_probs else None
    m.add(_cloud([[0.05, 0.05, -1e-6], [0.05, 0.05, 1e-6], [0.05, 0.05, 0.3]], [0.5, 0.6, 0.0], 1.0, probs=probs),
          np.zeros(3))
    c = m.cloud()
    assert len(c.xyz) == 2
    np.testing.assert_allclose(np.sort(c.xyz[:, 2]), [0.0, 0.3], atol=1e-6)


def test_organized_clouds_with_nan_points_are_accepted():
    xyz = np.full((2, 3, 3), np.nan, np.float32)
    xyz[0, 0], xyz[1, 2] = (0.05, 0.05, 0.0), (0.55, 0.05, 0.0)
    q = np.full((2, 3), 0.5, np.float32)
    probs = np.broadcast_to(_row(wood=0.9), (2, 3, K)).copy()
    for p in (None, probs):
        cloud = FrictionCloud(xyz, np.zeros((2, 3, 3), np.uint8), np.zeros((2, 3), np.uint8), q, q, "map", 1.0, p)
        m = _map()
        assert m.add(cloud, np.zeros(3)) == 2 and len(m.cloud().xyz) == 2


def test_a_voxel_is_forgotten_once_unobserved_for_max_age():
    m = _map(max_age=10.0)
    for k in range(5):
        m.add(_floor(float(k), k + 1.0, 0.5, float(k), probs=_row(wood=0.9)), np.zeros(3))
    assert m.stamps == (0.0, 1.0, 2.0, 3.0, 4.0) and len(m.cloud().xyz) == 5 * 40 and m.voxels == 200
    m.add(_floor(9.0, 10.0, 0.5, 13.5, probs=_row(wood=0.9)), np.zeros(3))  # 0.0 .. 3.0 are now more than 10 s older
    assert m.stamps == (4.0, 13.5)
    assert len(m) == 2 and len(m.cloud().xyz) == 2 * 40 and m.voxels == 80
    assert set(np.floor(m.cloud().xyz[:, 0]).astype(int).tolist()) == {4, 9}


def test_the_ground_a_walking_robot_left_keeps_every_view_of_it():
    """Memory is per voxel, not per cloud: the ground under a robot that walked on (seen by a few
    views long ago, never since: the body hides it) keeps its fused reading while the robot's
    camera adds hundreds of views of other ground, and a voxel seen again pools all its views."""
    m = _map(recency=0.0)
    o = np.array([0.0, 0.0, 1.0])
    m.add(_floor(0.0, 0.2, 0.0, 0.0, probs=_row(wood=0.9)), o)
    m.add(_floor(0.0, 0.2, 0.0, 0.5, probs=_row(wood=0.7, paper=0.2)), o)
    for k in range(200):  # 100 s of views ahead at 2 Hz, none of the first ground
        m.add(_floor(0.3 + 0.1 * (k % 20), 0.4 + 0.1 * (k % 20), 0.0, 0.5 * k, probs=_row(ceramic=0.9)), o)
        if k % 50 == 49:  # the first ground seen again now and then (within max_age)
            m.add(_floor(0.0, 0.2, 0.0, 0.5 * k, probs=_row(wood=0.8)), o)
    c = m.cloud()
    first = c.xyz[:, 0] < 0.2
    assert first.sum() == 8
    expected = (_row(wood=0.9) + _row(wood=0.7, paper=0.2) + 4 * _row(wood=0.8)) / 6
    np.testing.assert_allclose(c.probabilities[first], np.broadcast_to(expected, (8, K)), atol=1e-6)


def test_memory_is_bounded_by_max_voxels_the_longest_unseen_going_first():
    m = _map(max_voxels=80)
    for k in range(3):
        m.add(_floor(float(k), k + 1.0, 0.5, float(k), probs=_row(wood=0.9)), np.zeros(3))
        assert m.voxels == min(40 * (k + 1), 80)
    assert set(np.floor(m.cloud().xyz[:, 0]).astype(int).tolist()) == {1, 2}
    m.add(_floor(1.0, 2.0, 0.5, 3.0, probs=_row(cloth=0.9)), np.zeros(3))  # seen again: now the newest
    m.add(_floor(5.0, 6.0, 0.5, 4.0, probs=_row(wood=0.9)), np.zeros(3))
    assert set(np.floor(m.cloud().xyz[:, 0]).astype(int).tolist()) == {1, 5}


@pytest.mark.parametrize("compact", [False, True])
def test_a_forgotten_voxel_seen_again_starts_afresh(compact):
    m = _map(max_age=10.0, recency=0.0)
    o = np.array([0.0, 0.0, 1.0])
    m.add(_floor(0.0, 0.2, 0.0, 1.0, probs=_row(cloth=0.99)), o)
    # other ground: few voxels (the cloth's slots are only skipped) or many (they are dropped)
    m.add(_floor(1.0, 1.1 if not compact else 3.0, 0.0, 12.0, probs=_row(wood=0.99)), o)
    assert m.voxels == (4 if not compact else 80)
    m.add(_floor(0.0, 0.2, 0.0, 13.0, probs=_row(wood=0.99)), o)
    c = m.cloud()
    here = c.xyz[:, 0] < 0.2
    np.testing.assert_allclose(c.probabilities[here], np.broadcast_to(_row(wood=0.99), (8, K)), atol=1e-6)


def _mean(members) -> np.ndarray:
    w = np.array([x[0] for x in members])
    return (w[:, None] * np.array([x[2] for x in members])).sum(0) / w.sum()


def _after_changes(o: list, change_views: int, change_distance: float) -> list:
    """The observations of one voxel (arrival order) that its pool holds once the change rule has
    run: a run of ``change_views`` consecutive rows farther than ``change_distance`` (total
    variation) from the pool's mean, each as near the run's own mean, replaces the pool. Means are
    taken with the final weights: the recency factor common to a voxel's sums cancels in them."""
    if not change_views:
        return o
    members: list = []
    run: list = []
    for x in o:
        if members and 0.5 * np.abs(x[2] - _mean(members)).sum() > change_distance:
            if run and 0.5 * np.abs(x[2] - _mean(run)).sum() > change_distance:
                run = []
            run.append(x)
            if len(run) >= change_views:
                members, run = run, []
                continue
        else:
            run = []
        members.append(x)
    return members


def _reference(views, policy: str, tau: float, eta: float = 0.95, change_views: int = 2,
               change_distance: float = 0.5) -> dict[int, tuple]:
    """Voxel key -> (xyz, probabilities, quantile) by the rule written out over every observation
    at once (the map keeps it incrementally): views are (cloud, origin, weight), in arrival order."""
    newest = max(c.stamp for c, _, _ in views)
    obs: dict[int, list] = {}
    for seq, (c, origin, weight) in enumerate(views):
        keys = voxel_keys(c.xyz.astype(np.float64), VOXEL)
        for key in np.unique(keys):
            sel = keys == key
            rows = c.probabilities[sel].astype(np.float64)
            p = (rows / rows.sum(1, keepdims=True)).mean(0)
            xyz = c.xyz[sel].astype(np.float64).mean(0)
            d = float(np.linalg.norm(xyz - origin))
            w = weight / max(d, MIN_RANGE) ** 2 * (np.exp(-(newest - c.stamp) / tau) if tau else 1.0)
            obs.setdefault(int(key), []).append((w, xyz, p, d, c.stamp, seq, _quantile(p, eta)))
    out = {}
    for key, o in obs.items():
        if policy == "fuse":
            o = _after_changes(o, change_views, change_distance)
            w = np.array([x[0] for x in o])
            p = (w[:, None] * np.array([x[2] for x in o])).sum(0) / w.sum()
            out[key] = ((w[:, None] * np.array([x[1] for x in o])).sum(0) / w.sum(), p, _quantile(p, eta))
        else:
            score = {"nearest": lambda x: (x[3], -x[4], -x[5]), "newest": lambda x: (-x[4], -x[5]),
                     "lowest": lambda x: (x[6], -x[4], -x[5])}[policy]
            best = min(o, key=score)
            out[key] = (best[1], best[2], best[6])
    return out


def test_a_towel_replaces_the_tiles_after_two_views_of_it():
    """The change rule: a towel dropped on tiles that ten views saw reads as the towel alone once
    two views of it agree (its quantile the cloth's, the plan's check sees all of it at once);
    after one view it is only pooled (recency's share), as any single view is."""
    cloth, ceramic = _row(cloth=0.9), _row(ceramic=0.95)
    m = _map(change_views=2)
    o = np.array([0.0, 0.0, 1.0])
    for t in range(10):
        m.add(_floor(0.0, 0.3, 0.5, 0.5 * t, probs=ceramic), o)
    m.add(_floor(0.0, 0.3, 0.0, 5.0, probs=cloth), o)
    one = m.cloud()
    assert m.changes == 0 and 0.1 < one.probabilities[:, CLOTH].mean() < 0.6
    m.add(_floor(0.0, 0.3, 0.0, 5.5, probs=_row(cloth=0.85)), o)
    two = m.cloud()
    assert m.changes == len(two.xyz) == 12
    w = np.exp(-0.5 / FrictionMapParams().recency)  # the first towel view, 0.5 s older than the second
    np.testing.assert_allclose(two.probabilities, np.broadcast_to((w * cloth + _row(cloth=0.85)) / (w + 1), (12, K)),
                               atol=1e-6)  # the two towel views alone
    assert (two.material == CLOTH).all()


def test_a_towel_picked_up_is_tiles_again_after_two_views_with_the_rule():
    """Friction coming back: pooled, the towel's views keep the voxel at Q = 0 until their
    recency-decayed share falls under 1 - η (~6 s of views of the tiles); with the rule, two views."""
    cloth, ceramic = _row(cloth=1.0), _row(ceramic=1.0)
    o = np.array([0.0, 0.0, 1.0])

    def seconds_to_tiles(**kw):
        m = _map(**kw)
        for t in np.arange(0.0, 5.0, 0.2):  # the towel seen at 5 Hz
            m.add(_floor(0.0, 0.1, 0.0, float(t), probs=cloth), o)
        for i, t in enumerate(np.arange(5.0, 20.0, 0.2)):  # picked up: the tiles
            m.add(_floor(0.0, 0.1, 0.0, float(t), probs=ceramic), o)
            if m.cloud().friction_quantile.min() > 0.0:
                return 0.2 * (i + 1)
        return np.inf

    assert seconds_to_tiles(change_views=2) == pytest.approx(0.4)
    assert 5.0 < seconds_to_tiles() < 7.0


def test_flicker_that_never_says_the_same_twice_is_pooled():
    """Views that contradict the pool but not one another are noise: the pool keeps every view."""
    wood = _row(wood=0.95)
    flicker = [_row(paper=0.8), _row(snow=0.8), _row(paper=0.8), _row(metal=0.8)]
    m = _map(recency=0.0, change_views=2)
    o = np.array([0.0, 0.0, 1.0])
    for t in range(6):
        m.add(_floor(0.0, 0.1, 0.5, float(t), probs=wood), o)
    for i, p in enumerate(flicker):  # paper, snow, paper, metal: each unlike the one before
        m.add(_floor(0.0, 0.1, 0.0, 6.0 + i, probs=p), o)
    assert m.changes == 0
    np.testing.assert_allclose(m.cloud().probabilities[0], (6 * wood + sum(flicker)) / 10, atol=1e-6)


def test_a_view_that_agrees_ends_a_run_of_contradictions():
    wood, paper = _row(wood=0.95), _row(paper=0.9)
    m = _map(recency=0.0, change_views=2)
    o = np.array([0.0, 0.0, 1.0])
    for t, p in enumerate([wood, wood, wood, wood, paper, wood, paper]):
        m.add(_floor(0.0, 0.1, 0.0, float(t), probs=p), o)
    assert m.changes == 0
    np.testing.assert_allclose(m.cloud().probabilities[0], (5 * wood + 2 * paper) / 7, atol=1e-6)
    m.add(_floor(0.0, 0.1, 0.0, 7.0, probs=paper), o)  # the second paper in a row: a change
    assert m.changes == 4
    np.testing.assert_allclose(m.cloud().probabilities[0], paper, atol=1e-6)


def test_the_change_rule_off_is_the_plain_pool():
    assert FrictionMapParams().change_views == 0  # off by default (friction_map.py says why)
    m, off = _map(change_views=2), _map()
    o = np.array([0.0, 0.0, 1.0])
    for t, p in enumerate([_row(wood=0.95)] * 3 + [_row(cloth=0.9)] * 3):
        for mm in (m, off):
            mm.add(_floor(0.0, 0.2, 0.0, float(t), probs=p), o)
    assert m.changes == 8 and off.changes == 0
    assert (m.cloud().material == CLOTH).all()
    assert off.cloud().probabilities[:, CLOTH].mean() < m.cloud().probabilities[:, CLOTH].mean()


@pytest.mark.parametrize("policy", POLICIES)
@pytest.mark.parametrize("tau", [0.0, 1.5])
def test_the_incremental_map_equals_the_rule_over_all_views(policy, tau):
    """Random views (overlapping, out of stamp order, several points per voxel, random origins and
    weights): every voxel of the map matches the rule applied to all of its observations at once."""
    _check_against_reference(dict(policy=policy, recency=tau), np.random.default_rng(11))


@pytest.mark.parametrize("change", [dict(change_views=2), dict(change_views=3),
                                    dict(change_views=2, change_distance=0.3), dict(change_views=1, change_distance=0.7)])
@pytest.mark.parametrize("tau", [0.0, 1.5])
def test_the_change_rule_equals_its_reference(change, tau):
    """The change rule on (the default, off, is in the test above)."""
    _check_against_reference(dict(recency=tau, **change), np.random.default_rng(12))


def _check_against_reference(params: dict, rng) -> None:
    changes = 0
    palette = rng.dirichlet(np.full(K, 0.3), 3)
    for trial in range(6):
        views = []
        for _ in range(int(rng.integers(3, 14))):
            n = int(rng.integers(5, 60))
            xyz = np.column_stack([rng.uniform(0, 0.5, n), rng.uniform(0, 0.3, n), rng.choice([0.0, 0.3], n)])
            # rows near one of a few "materials" (views agree and disagree, so change runs occur), unnormalized
            probs = 0.85 * palette[rng.integers(0, len(palette), n)] + 0.15 * rng.dirichlet(np.full(K, 0.5), n)
            probs *= rng.uniform(0.5, 2.0, (n, 1))
            c = FrictionCloud(xyz.astype(np.float32), np.zeros((n, 3), np.uint8), np.zeros(n, np.uint8),
                              np.zeros(n, np.float32), np.zeros(n, np.float32), "map", float(rng.uniform(0, 5)),
                              probs.astype(np.float32))
            views.append((c, rng.uniform(-2, 2, 3) + [0, 0, 2], float(rng.uniform(0.5, 2))))
        m = _map(**params)
        for c, origin, weight in views:
            m.add(c, origin, weight)
        changes += m.changes
        p = m.params
        got = m.cloud()
        ref = _reference(views, p.policy, p.recency, change_views=p.change_views, change_distance=p.change_distance)
        keys = voxel_keys(got.xyz.astype(np.float64), VOXEL)
        assert sorted(keys.tolist()) == keys.tolist() == sorted(ref)  # one point per voxel, in key order
        for i, key in enumerate(keys):
            xyz, prob, q = ref[int(key)]
            np.testing.assert_allclose(got.xyz[i], xyz, atol=1e-5)
            np.testing.assert_allclose(got.probabilities[i], prob, atol=1e-5)
            assert got.friction_quantile[i] == pytest.approx(q, abs=1e-4)
    if p.policy == "fuse" and p.change_views:
        assert changes > 0  # the random views exercised the rule
    else:
        assert changes == 0


def test_time_going_backwards_restarts_the_map():
    m = _map(max_age=10.0)
    m.add(_floor(0.0, 1.0, 0.5, 100.0, probs=_row(wood=0.9)), np.zeros(3))
    m.add(_floor(2.0, 3.0, 0.5, 95.0, probs=_row(wood=0.9)), np.zeros(3))  # a little out of order: kept, in stamp order
    assert m.stamps == (95.0, 100.0)
    m.add(_floor(0.0, 1.0, 0.5, 1.0, probs=_row(cloth=0.9)), np.zeros(3))  # the sim restarted
    assert m.stamps == (1.0,) and len(m.cloud().xyz) == 40
    assert (m.cloud().material == CLOTH).all()  # nothing of the old wood is left


def test_empty_map_and_wrong_frame():
    m = _map()
    assert len(m.cloud().xyz) == 0 and len(m) == 0
    with pytest.raises(FrictionMapError, match="must be transformed"):
        m.add(_cloud([[0, 0, 0]], 0.5, 1.0, frame="camera"), np.zeros(3))
    m.add(_floor(0.0, 1.0, 0.5, 1.0), np.zeros(3))
    m.clear()
    assert len(m.cloud().xyz) == 0
    m.add(_cloud(np.full((2, 3), np.nan), 0.5, 1.0, probs=_row(wood=0.9)), np.zeros(3))  # no point: empty map
    assert len(m.cloud().xyz) == 0 and m.cells_per_cloud == (0,)


@pytest.mark.parametrize("bad", [dict(voxel_size=0.0), dict(max_voxels=0), dict(max_age=-1.0),
                                 dict(policy="mean"), dict(eta=1.0), dict(recency=-1.0),
                                 dict(recency=float("nan")), dict(recency=float("inf")), dict(change_views=-1),
                                 dict(change_views=1.5), dict(change_views=True), dict(change_views=float("nan")), dict(change_distance=0.0),
                                 dict(change_distance=1.0), dict(change_distance=float("nan"))])
def test_bad_parameters_are_named(bad):
    with pytest.raises(FrictionMapError, match=next(iter(bad))):
        FrictionMapParams(**bad)


def test_voxel_keys_are_unique_per_voxel_and_mark_unpackable_points():
    pts = np.array([[0.0, 0.0, 0.0], [0.009, 0.009, 0.004], [0.011, 0.0, 0.0], [0.0, 0.0, 0.006], [1e5, 0, 0]])
    k = voxel_keys(pts, 0.01)
    assert k[0] == k[1] and len({k[0], k[2], k[3]}) == 3 and k[4] == -1


def test_the_compiled_voxel_grouping_uses_voxel_keys():
    rng = np.random.default_rng(0)
    pts = np.concatenate([rng.uniform(-2, 2, (5000, 3)), np.round(rng.uniform(-1, 1, (2000, 3)), 2),  # on boundaries
                          [[1e5, 0, 0], [np.nan, 0, 0], [-1e5, 0, 0], [0, 0, np.inf]]]).astype(np.float32)
    expected = voxel_keys(pts.astype(np.float64), 0.01)
    expected[~np.isfinite(pts).all(1)] = -1
    keys, mean, _, _, rep = fm._voxelize_kernel(pts, np.zeros((0, 1), np.float32), np.zeros(len(pts), np.float32),
                                                0.01, fm._BITS, False)
    assert sorted(keys.tolist()) == sorted(set(expected[expected >= 0].tolist()))
    assert (voxel_keys(pts[rep].astype(np.float64), 0.01) == keys).all()


def test_newer_views_outweigh_older_ones_where_the_world_changed():
    """``recency``: a cloud weighs exp(-age / recency) behind the newest, so a towel dropped on
    tiles that ten earlier views saw shows in the pool after two views of it, instead of being
    averaged away with every view equal (1/6: a sole half on the towel would read 8 %, near
    1 - η)."""
    cloth, ceramic = _row(cloth=1.0), _row(ceramic=1.0)

    def share(**kw):
        m = _map(**kw)
        for t in range(10):  # tiles seen at 2 Hz, all from the same range
            m.add(_floor(0.0, 0.1, 0.5, 0.5 * t, probs=ceramic), np.array([0.0, 0.0, 1.0]))
        for t in (5.0, 5.5):  # the towel, seen twice
            m.add(_floor(0.0, 0.1, 0.0, t, probs=cloth), np.array([0.0, 0.0, 1.0]))
        return float(m.cloud().probabilities[:, CLOTH].mean())

    assert share(recency=0.0) == pytest.approx(2 / 12)
    ages = np.array([5.5 - 0.5 * t for t in range(10)] + [0.5, 0.0])
    w = np.exp(-ages / 3.0)
    assert share(recency=3.0) == pytest.approx(w[10:].sum() / w.sum(), rel=1e-5)
    assert share() > 2.0 * share(recency=0.0)  # the default (2 s): 0.41 against 1/6
