"""The compiled box tests of the stance graph (planning/obstacle_boxes.py) against the plain
definition over all points: an oriented box is free when no obstacle point lies inside it."""

from __future__ import annotations

import math

import numpy as np

from friction_walk.planning.obstacle_boxes import ObstacleBoxes


def _free(points, cx, cy, yaw, length, width, z0, z1):
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = points[:, 0] - cx, points[:, 1] - cy
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    inside = (np.abs(lx) <= length / 2) & (np.abs(ly) <= width / 2) & (points[:, 2] >= z0) & (points[:, 2] <= z1)
    return not inside.any()


def _placements(rng, n, xs, ys):
    """n random sole placements (x, y, yaw, height) over xs × ys, 0–10 cm high, drawn in that order."""
    px, py = rng.uniform(*xs, n), rng.uniform(*ys, n)
    return px, py, rng.uniform(-math.pi, math.pi, n), rng.uniform(0.0, 0.1, n)


def test_box_tests_match_the_definition():
    rng = np.random.default_rng(11)
    # the surface of two boxes, 1 cm apart, and a few stray points
    pts = [np.column_stack([rng.uniform(0.3, 0.7, 4000), rng.uniform(-0.2, 0.2, 4000), rng.uniform(0.0, 0.4, 4000)]),
           np.column_stack([rng.uniform(1.0, 1.2, 500), rng.uniform(0.4, 0.6, 500), rng.uniform(0.03, 0.1, 500)]),
           rng.uniform(-1, 2, (50, 3))]
    points = np.vstack(pts)
    boxes = ObstacleBoxes(points)
    answers = []
    for _ in range(3000):
        cx, cy, yaw = rng.uniform(-0.5, 1.8), rng.uniform(-1.0, 1.0), rng.uniform(-math.pi, math.pi)
        length, width = rng.uniform(0.05, 0.6), rng.uniform(0.05, 0.6)
        z0 = rng.uniform(-0.1, 0.5)
        z1 = z0 + rng.uniform(0.0, 1.2)
        want = _free(points, cx, cy, yaw, length, width, z0, z1)
        assert boxes.free(cx, cy, yaw, length, width, z0, z1) == want
        answers.append(want)
    assert 0.2 < np.mean(answers) < 0.9  # both answers are exercised


def test_trunk_boxes_match_one_by_one():
    rng = np.random.default_rng(5)
    points = np.column_stack([rng.uniform(0.0, 1.0, 3000), rng.uniform(-0.5, 0.5, 3000), rng.uniform(0.0, 1.0, 3000)])
    boxes = ObstacleBoxes(points)
    n = 200
    px, py, pyaw, height = _placements(rng, n, (-0.5, 1.5), (-1.0, 1.0))
    left, right = rng.integers(0, n, 500), rng.integers(0, n, 500)
    trunk = (0.30, 0.45, 1.20, 0.25)
    got = boxes.trunks_free(left, right, px, py, pyaw, height, trunk)
    for i, (a, b) in enumerate(zip(left, right)):
        yaw = math.atan2(math.sin(pyaw[a]) + math.sin(pyaw[b]), math.cos(pyaw[a]) + math.cos(pyaw[b]))
        z = (height[a] + height[b]) / 2
        want = _free(points, (px[a] + px[b]) / 2, (py[a] + py[b]) / 2, yaw, trunk[0], trunk[1], z + trunk[3],
                     z + trunk[3] + trunk[2])
        assert got[i] == want
    assert 0.1 < got.mean() < 0.95


def test_swing_foot_boxes_match_the_definition_and_are_kept():
    rng = np.random.default_rng(8)
    points = np.column_stack([rng.uniform(0.0, 1.0, 3000), rng.uniform(-0.5, 0.5, 3000), rng.uniform(0.0, 0.2, 3000)])
    boxes = ObstacleBoxes(points)
    n = 400
    px, py, pyaw, height = _placements(rng, n, (-0.3, 1.3), (-0.8, 0.8))
    cache = np.full(n, -1, np.int8)
    keys = rng.integers(0, n, 600)
    got = boxes.feet_free(keys, cache, px, py, pyaw, height, 0.3, 0.16, 0.03, 0.06)
    for k, free in zip(keys, got):
        assert free == _free(points, px[k], py[k], pyaw[k], 0.3, 0.16, height[k] + 0.03, height[k] + 0.06)
        assert cache[k] == int(free)
    assert 0.1 < got.mean() < 0.95
    assert (cache[np.setdiff1d(np.arange(n), keys)] == -1).all()  # only the keys asked about were tested
    assert np.array_equal(boxes.feet_free(keys, cache, px, py, pyaw, height, 0.3, 0.16, 0.03, 0.06), got)


def test_no_obstacles_is_free_everywhere():
    boxes = ObstacleBoxes(np.zeros((0, 3)))
    assert len(boxes) == 0 and boxes.free(0, 0, 0, 1, 1, -1, 1)
    assert boxes.trunks_free(np.array([0]), np.array([0]), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1),
                             (0.3, 0.45, 1.2, 0.25)).all()


def _rect(x, y, yaw, half):
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[sx * half[0], sy * half[1]] for sx in (-1, 1) for sy in (-1, 1)])
    return local @ np.array([[c, s], [-s, c]]) + (x, y)


def test_every_swing_beside_a_stance_sole_meets_its_passing_zone():
    """Random lift-offs (a right sole the left one was placed from) and landings (in the mirrored
    reach region), in the left sole's frame: the segment between them holds a sole pose whose
    rectangle lies inside the zone, so hull(lift ∪ zone) ∪ hull(zone ∪ landing) covers the sweep."""
    from friction_walk.planning.obstacle_boxes import swing_passing_zone
    from friction_walk.planning.oracle import ReachRegion

    reach = ReachRegion((-0.08, 0.20), (0.18, 0.30), (-0.25, 0.25))
    half = (0.14, 0.085)
    x0, x1, y0, y1 = swing_passing_zone(reach, half)
    rng = np.random.default_rng(3)
    for _ in range(2000):
        dx, dy, dyaw = rng.uniform(*reach.x), rng.uniform(*reach.y), rng.uniform(*reach.yaw)
        c, s = math.cos(dyaw), math.sin(dyaw)
        lift = np.array([-(c * dx + s * dy), -(-s * dx + c * dy), -dyaw])  # inverse of the left sole's pose
        land = np.array([rng.uniform(*reach.x), -rng.uniform(*reach.y), -rng.uniform(*reach.yaw)])
        inside = []
        for t in np.linspace(0.0, 1.0, 201):
            x, y, yaw = (1 - t) * lift + t * land
            r = _rect(x, y, yaw, half)
            inside.append((r[:, 0] >= x0 - 1e-9).all() and (r[:, 0] <= x1 + 1e-9).all()
                          and (r[:, 1] >= y0 - 1e-9).all() and (r[:, 1] <= y1 + 1e-9).all())
        assert any(inside), (lift, land)
    assert y1 < 0.0 and x1 - x0 < 0.6  # to the right of the left sole; a sole (0.28 m) and the lift-to-landing overlap


def test_a_swing_is_blocked_by_a_box_beside_its_path_but_not_by_one_ahead_or_above_it():
    """Both placements are free; a box on the path between them (3-6 cm up) blocks the landing
    half, a box behind the stance sole blocks the lift-off half of a swing from there, and boxes
    ahead of the landing, on the other side of the stance sole or above the swing block neither."""
    from friction_walk.planning.obstacle_boxes import swing_passing_zone
    from friction_walk.planning.oracle import ReachRegion

    reach = ReachRegion((-0.08, 0.20), (0.18, 0.30), (-0.25, 0.25))
    half = (0.14, 0.085)
    zone = swing_passing_zone(reach, half)
    # keys: 0 the left stance sole, 1 the right sole's next placement 0.2 m ahead, 2 where it lifted, 0.2 m behind
    px, py, pyaw, height = np.array([0.0, 0.2, -0.2]), np.array([0.0, -0.22, -0.22]), np.zeros(3), np.zeros(3)

    def block(x, y, z=0.045):
        g = np.stack(np.meshgrid(np.linspace(x - 0.04, x + 0.04, 5), np.linspace(y - 0.04, y + 0.04, 5), [z]), -1)
        return ObstacleBoxes(g.reshape(-1, 3))

    def landing(boxes):
        return boxes.hulls_free(np.array([0]), np.array([1]), px, py, pyaw, height, zone, half, 0.03, 0.06)[0]

    def lifting(boxes):
        return boxes.hulls_free(np.array([0]), np.array([2]), px, py, pyaw, height, zone, half, 0.03, 0.06)[0]

    assert not landing(block(0.05, -0.22)) and not lifting(block(-0.05, -0.22))  # beside the stance sole
    assert not lifting(block(-0.3, -0.22)) and landing(block(-0.3, -0.22))  # behind: only the swing from there
    for free in (block(0.6, -0.22), block(0.0, 0.35), block(0.05, -0.22, z=0.3)):  # ahead, other side, above
        assert landing(free) and lifting(free)
