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


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def _swept_points(points, origin, landing, half, z0, z1, samples=201):
    """Which points a sole (half sizes ``half``) sweeping from ``origin`` to ``landing`` ((x, y, yaw),
    centre along the segment, yaw along the shorter turn) passes through, z0..z1 up, sampled finely."""
    hit = np.zeros(len(points), bool)
    turn = _wrap(landing[2] - origin[2])
    band = (points[:, 2] >= z0) & (points[:, 2] <= z1)
    for t in np.linspace(0.0, 1.0, samples):
        x, y = origin[0] + t * (landing[0] - origin[0]), origin[1] + t * (landing[1] - origin[1])
        yaw = origin[2] + t * turn
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = points[:, 0] - x, points[:, 1] - y
        hit |= band & (np.abs(c * dx + s * dy) <= half[0]) & (np.abs(-s * dx + c * dy) <= half[1])
    return hit


def test_a_swept_box_holds_every_sole_along_the_swing():
    """Random swings (any turn, any length, a sole 0.32 × 0.2 m grown): wherever a sampled sole of
    the swing covers a point, ``sweeps_free`` says blocked; and a sole that only translates along
    its own axis is tested exactly (a point 2 mm past its far end, or beside it, does not block)."""
    rng = np.random.default_rng(21)
    half = (0.16, 0.105)
    blocked = 0
    for _ in range(300):
        points = np.column_stack([rng.uniform(-0.6, 0.6, 40), rng.uniform(-0.6, 0.6, 40), rng.uniform(0.0, 0.1, 40)])
        boxes = ObstacleBoxes(points)
        px, py = rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.3, 0.3, 2)
        pyaw, height = rng.uniform(-math.pi, math.pi, 2), rng.uniform(0.0, 0.02, 2)
        free = boxes.sweeps_free(np.array([0]), np.array([1]), px, py, pyaw, height, half, 0.03, 0.06)[0]
        hit = _swept_points(points, (px[0], py[0], pyaw[0]), (px[1], py[1], pyaw[1]), half,
                            height.min() + 0.03, height.max() + 0.06)
        if hit.any():
            assert not free
            blocked += 1
    assert 30 < blocked < 270
    px, py, pyaw, height = np.array([0.0, 0.3]), np.zeros(2), np.zeros(2), np.zeros(2)
    for point, free in (((0.3 + half[0] + 0.002, 0.0), True), ((0.15, half[1] + 0.002), True),
                        ((0.3 + half[0] - 0.002, 0.0), False), ((0.15, half[1] - 0.002), False)):
        boxes = ObstacleBoxes(np.array([[*point, 0.045]]))
        assert boxes.sweeps_free(np.array([0]), np.array([1]), px, py, pyaw, height, half, 0.03, 0.06)[0] == free


def test_the_landing_region_holds_every_sole_the_reach_region_lands():
    """Random landings of the right sole beside the left one (the mirror of the reach region), in
    the left sole's frame: every corner lies in ``landing_region``; so the box bounding a swing's
    origin sole and the region holds every swing from there (a swing lies in the hull of its ends)."""
    from friction_walk.planning.obstacle_boxes import landing_region
    from friction_walk.planning.oracle import ReachRegion

    reach = ReachRegion((-0.12, 0.20), (0.18, 0.30), (-0.40, 0.40))
    half = (0.16, 0.105)
    x0, x1, y0, y1 = landing_region(reach, half)
    rng = np.random.default_rng(3)
    for _ in range(2000):
        r = _rect(rng.uniform(*reach.x), -rng.uniform(*reach.y), -rng.uniform(*reach.yaw), half)
        assert (r[:, 0] >= x0 - 1e-9).all() and (r[:, 0] <= x1 + 1e-9).all()
        assert (r[:, 1] >= y0 - 1e-9).all() and (r[:, 1] <= y1 + 1e-9).all()
    assert y1 < 0.0  # to the right of the left sole


def test_a_swing_is_blocked_by_a_box_on_its_path_but_not_by_one_ahead_beside_or_above_it():
    """Both placements are free; a box between them (3-6 cm up) blocks the swing, and boxes ahead
    of the landing, on the other side of the stance sole or above the swing do not; the origin's
    hull with the landing region is free only where no box is near."""
    from friction_walk.planning.obstacle_boxes import landing_region
    from friction_walk.planning.oracle import ReachRegion

    reach = ReachRegion((-0.08, 0.20), (0.18, 0.30), (-0.25, 0.25))
    half = (0.14, 0.085)
    # keys: 0 the left stance sole, 1 the right sole's next placement 0.2 m ahead, 2 where it lifted, 0.2 m behind
    px, py, pyaw, height = np.array([0.0, 0.2, -0.2]), np.array([0.0, -0.22, -0.22]), np.zeros(3), np.zeros(3)

    def block(x, y, z=0.045):
        g = np.stack(np.meshgrid(np.linspace(x - 0.04, x + 0.04, 5), np.linspace(y - 0.04, y + 0.04, 5), [z]), -1)
        return ObstacleBoxes(g.reshape(-1, 3))

    def swing(boxes):
        return boxes.sweeps_free(np.array([2]), np.array([1]), px, py, pyaw, height, half, 0.03, 0.06)[0]

    def open_(boxes):
        return boxes.hulls_free(np.array([0]), np.array([2]), px, py, pyaw, landing_region(reach, half), half)[0]

    assert not swing(block(0.0, -0.22)) and not open_(block(0.0, -0.22))  # on the way
    for free in (block(0.6, -0.22), block(0.0, 0.35), block(0.0, -0.22, z=0.3)):  # ahead, other side, above
        assert swing(free)
    assert open_(block(0.0, 0.35)) and not open_(block(0.0, -0.22, z=0.3))  # the region: any height
