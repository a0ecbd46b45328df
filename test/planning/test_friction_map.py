"""The friction map: clouds fused per voxel by policy, bounded by count and age, time jumps."""

from __future__ import annotations

import numpy as np
import pytest

from friction_walk.cloud import FrictionCloud
from friction_walk.planning.friction_map import FrictionMap, FrictionMapError, FrictionMapParams, voxel_keys

VOXEL = 0.1


def _cloud(xyz, q, stamp: float, frame: str = "map", material: int = 13) -> FrictionCloud:
    xyz = np.asarray(xyz, np.float32).reshape(-1, 3)
    q = np.broadcast_to(np.asarray(q, np.float32), (len(xyz),)).copy()
    return FrictionCloud(xyz, np.zeros((len(xyz), 3), np.uint8), np.full(len(xyz), material, np.uint8), q, q,
                         frame, stamp)


def _floor(x0: float, x1: float, q: float, stamp: float, material: int = 13) -> FrictionCloud:
    """Floor points (z = 0) at the voxel centres of x0..x1 by y -0.2..0.2."""
    xs, ys = np.meshgrid(np.arange(x0, x1 - 1e-9, VOXEL) + VOXEL / 2, np.arange(-0.2, 0.2 - 1e-9, VOXEL) + VOXEL / 2)
    return _cloud(np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], 1), q, stamp, material=material)


def _q_at(cloud: FrictionCloud, x: float, y: float) -> float:
    i = int(np.argmin(np.hypot(cloud.xyz[:, 0] - x, cloud.xyz[:, 1] - y)))
    return float(cloud.friction_quantile[i])


def _map(**kw) -> FrictionMap:
    return FrictionMap(FrictionMapParams(voxel_size=VOXEL, **kw))


def test_views_of_different_ground_are_merged():
    m = _map()
    m.add(_floor(0.0, 0.5, 0.6, 1.0), np.array([0.0, 0.0, 1.4]))  # at the feet
    m.add(_floor(0.5, 1.5, 0.7, 2.0), np.array([0.0, 0.0, 1.4]))  # ahead
    c = m.cloud()
    assert len(c.xyz) == 5 * 4 + 10 * 4 and c.frame_id == "map" and c.stamp == 2.0
    assert _q_at(c, 0.25, 0.0) == pytest.approx(0.6) and _q_at(c, 1.2, 0.0) == pytest.approx(0.7)
    assert m.stamps == (1.0, 2.0) and m.cells_per_cloud == (20, 40)


def test_nearest_view_wins_a_voxel_seen_twice():
    m = _map()
    near, far = np.array([0.0, 0.0, 1.0]), np.array([-2.0, 0.0, 1.0])
    m.add(_floor(0.0, 1.0, 0.2, 1.0), near)
    m.add(_floor(0.0, 1.0, 0.8, 2.0), far)  # newer but farther: loses
    assert np.allclose(m.cloud().friction_quantile, 0.2)
    m.add(_floor(0.0, 1.0, 0.5, 3.0), near)  # as near as the first and newer: wins
    assert np.allclose(m.cloud().friction_quantile, 0.5)
    assert len(m.cloud().xyz) == 40  # one point per voxel whatever the number of views


@pytest.mark.parametrize(("policy", "expected"), [("newest", 0.8), ("lowest", 0.2)])
def test_other_policies(policy, expected):
    m = _map(policy=policy)
    m.add(_floor(0.0, 1.0, 0.2, 1.0), np.zeros(3))
    m.add(_floor(0.0, 1.0, 0.8, 2.0), np.array([5.0, 0.0, 0.0]))
    assert np.allclose(m.cloud().friction_quantile, expected)


def test_within_one_cloud_the_lowest_quantile_represents_a_voxel_and_unknown_is_lowest():
    m = _map()
    m.add(_cloud([[0.01, 0.01, 0.0], [0.05, 0.05, 0.0], [0.09, 0.02, 0.0]], [0.7, 0.3, 0.9], 1.0), np.zeros(3))
    c = m.cloud()
    assert len(c.xyz) == 1 and c.friction_quantile[0] == pytest.approx(0.3)
    np.testing.assert_allclose(c.xyz[0], [0.05, 0.05, 0.0])  # a real point, not a voxel centre
    m.add(_cloud([[0.02, 0.02, 0.0], [0.03, 0.03, 0.0]], [0.9, np.nan], 2.0), np.zeros(3))
    assert np.isnan(m.cloud().friction_quantile[0])


def test_floor_points_either_side_of_zero_share_a_voxel_and_obstacles_keep_their_own():
    m = _map()
    m.add(_cloud([[0.05, 0.05, -1e-6], [0.05, 0.05, 1e-6], [0.05, 0.05, 0.3]], [0.5, 0.6, 0.0], 1.0), np.zeros(3))
    c = m.cloud()
    assert len(c.xyz) == 2
    np.testing.assert_allclose(np.sort(c.xyz[:, 2]), [-1e-6, 0.3], atol=1e-6)
    assert sorted(c.friction_quantile.tolist()) == [0.0, 0.5]  # the floor voxel: the lower of its two points


def test_organized_clouds_with_nan_points_are_accepted():
    xyz = np.full((2, 3, 3), np.nan, np.float32)
    xyz[0, 0], xyz[1, 2] = (0.05, 0.05, 0.0), (0.55, 0.05, 0.0)
    q = np.full((2, 3), 0.5, np.float32)
    cloud = FrictionCloud(xyz, np.zeros((2, 3, 3), np.uint8), np.zeros((2, 3), np.uint8), q, q, "map", 1.0)
    m = _map()
    assert m.add(cloud, np.zeros(3)) == 2 and len(m.cloud().xyz) == 2


def test_memory_is_bounded_by_cloud_count_and_age():
    m = _map(max_clouds=3, max_age=10.0)
    for k in range(5):
        m.add(_floor(float(k), k + 1.0, 0.5, float(k)), np.zeros(3))
    assert m.stamps == (2.0, 3.0, 4.0) and len(m.cloud().xyz) == 3 * 40
    m.add(_floor(9.0, 10.0, 0.5, 13.5), np.zeros(3))  # 2.0 and 3.0 are now more than 10 s older
    assert m.stamps == (4.0, 13.5)
    assert len(m) == 2


def test_time_going_backwards_restarts_the_map():
    m = _map(max_age=10.0)
    m.add(_floor(0.0, 1.0, 0.5, 100.0), np.zeros(3))
    m.add(_floor(2.0, 3.0, 0.5, 95.0), np.zeros(3))  # a little out of order: kept, in stamp order
    assert m.stamps == (95.0, 100.0)
    m.add(_floor(4.0, 5.0, 0.5, 1.0), np.zeros(3))  # the sim restarted
    assert m.stamps == (1.0,) and len(m.cloud().xyz) == 40


def test_empty_map_and_wrong_frame():
    m = _map()
    assert len(m.cloud().xyz) == 0 and len(m) == 0
    with pytest.raises(FrictionMapError, match="must be transformed"):
        m.add(_cloud([[0, 0, 0]], 0.5, 1.0, frame="camera"), np.zeros(3))
    m.add(_floor(0.0, 1.0, 0.5, 1.0), np.zeros(3))
    m.clear()
    assert len(m.cloud().xyz) == 0


@pytest.mark.parametrize("bad", [dict(voxel_size=0.0), dict(max_clouds=0), dict(max_age=-1.0),
                                 dict(policy="mean")])
def test_bad_parameters_are_named(bad):
    with pytest.raises(FrictionMapError, match=next(iter(bad))):
        FrictionMapParams(**bad)


def test_voxel_keys_are_unique_per_voxel_and_mark_unpackable_points():
    pts = np.array([[0.0, 0.0, 0.0], [0.009, 0.009, 0.004], [0.011, 0.0, 0.0], [0.0, 0.0, 0.006], [1e5, 0, 0]])
    k = voxel_keys(pts, 0.01)
    assert k[0] == k[1] and len({k[0], k[2], k[3]}) == 3 and k[4] == -1
