"""The support test of planning/support_bound.py and what the planner builds on it: a key it marks
never has a sole with enough support (brute force over random floors with holes, and the stance
graph's own evaluation beside the map's edge), it marks soles well over an edge, and a scene the
relaxed graph could only cross with its soles off the floor is refused without a search."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from friction_walk.model.dimensions import sole_size
from friction_walk.planning.config import load_planner_config
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.planner import FootstepPlanner
from friction_walk.planning.scenario_planning import default_oracle, plan_on_cloud
from friction_walk.planning.stance_graph import Placement, StanceGraph
from friction_walk.planning.support_bound import key_unsupported, support_cells, support_geometry
from friction_walk.planning.terrain import _point_grid
from friction_walk.scenario import parse_scenario

CONFIG = load_planner_config()
HALF_L, HALF_W = (v / 2.0 for v in sole_size())
SUPPORT_CELL, MIN_SUPPORT = CONFIG.terrain.support_cell, CONFIG.terrain.min_support


def _occupied_share(points, x, y, yaw):
    """The share of the sole's support cells holding any point (terrain.py's cells, no plane): an
    upper bound of its support."""
    n_l, n_w = support_cells(HALF_L, HALF_W, SUPPORT_CELL)
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = points[:, 0] - x, points[:, 1] - y
    u, v = c * dx + s * dy, -s * dx + c * dy
    inside = (np.abs(u) <= HALF_L) & (np.abs(v) <= HALF_W)
    i = np.minimum(((u[inside] + HALF_L) * n_l / (2 * HALF_L)).astype(int), n_l - 1)
    j = np.minimum(((v[inside] + HALF_W) * n_w / (2 * HALF_W)).astype(int), n_w - 1)
    return len(set(zip(i.tolist(), j.tolist()))) / (n_l * n_w)


def _test_of(points):
    """key_unsupported over 2-D ``points`` (given a height of 0), as the graph runs it."""
    pts = np.column_stack([points, np.zeros(len(points))]).astype(np.float64)
    grid = _point_grid(pts[:, :2])
    geometry = support_geometry(HALF_L, HALF_W, SUPPORT_CELL, MIN_SUPPORT)

    def unsupported(x, y, yaw):
        return key_unsupported(x, y, math.cos(yaw), math.sin(yaw), geometry, pts, grid)
    return unsupported


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10**6), spacing=st.sampled_from([0.01, 0.017, 0.025]), holes=st.integers(0, 4))
def test_a_sole_ruled_out_never_has_enough_cells_with_points(seed, spacing, holes):
    """Random floors (a rectangle of points at ``spacing``, jittered, with rectangular holes) and
    random soles over and around them: every sole ruled out has less than min_support of its
    support cells holding a point, the sole turned half a turn gets the same answer, and a sole
    with enough cells held is never ruled out (the test is exact but for cell-edge rounding)."""
    rng = np.random.default_rng(seed)
    g = np.arange(-0.4, 0.4, spacing)
    pts = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    pts += rng.uniform(-0.3, 0.3, pts.shape) * spacing
    for _ in range(holes):
        cx, cy = rng.uniform(-0.4, 0.4, 2)
        hx, hy = rng.uniform(0.02, 0.15, 2)
        pts = pts[~((np.abs(pts[:, 0] - cx) < hx) & (np.abs(pts[:, 1] - cy) < hy))]
    unsupported = _test_of(pts)
    n = 300
    px, py = rng.uniform(-0.55, 0.55, n), rng.uniform(-0.55, 0.55, n)
    pyaw = rng.uniform(-math.pi, math.pi, n)
    marked = np.array([unsupported(px[k], py[k], pyaw[k]) for k in range(n)])
    turned = np.array([unsupported(px[k], py[k], pyaw[k] + math.pi) for k in range(n)])
    share = np.array([_occupied_share(pts, px[k], py[k], pyaw[k]) for k in range(n)])
    assert (share[marked] < MIN_SUPPORT).all(), share[marked].max()
    assert (marked == (share < MIN_SUPPORT - 1e-9)).all()
    assert (marked == turned).all()
    # a sole whose centre lies beyond the floor's edge (over half of it off) is always caught
    off = (np.abs(px) > 0.42) | (np.abs(py) > 0.42)
    assert marked[off].all()


def test_no_points_near_support_nothing():
    assert _test_of(np.array([[5.0, 5.0]]))(0.0, 0.0, 0.3)


@pytest.fixture(scope="module")
def oracle():
    return default_oracle(config=CONFIG)


def test_the_graph_evaluates_every_marked_key_invalid(oracle):
    """Beside the floor's edge and a gap in it (two floor patches 10 cm apart), the stance graph's
    own sole evaluation finds every key the mask marks invalid, the mask catches most keys whose
    sole hangs well off the floor, and it leaves the keys inside the floor alone."""
    cfg = replace(CONFIG, terrain=replace(CONFIG.terrain, voxel_size=0.04), stance=replace(CONFIG.stance, yaw_count=16))
    data = {"name": "gap", "floor": [{"material": "wood", "x": [-0.3, 0.5], "y": [-0.6, 0.6]},
                                     {"material": "wood", "x": [0.6, 1.3], "y": [-0.6, 0.6]}],
            "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
            "goal": {"left": [1.1, 0.1, 0.0], "right": [1.1, -0.1, 0.0]}}
    scenario = parse_scenario(data)
    planner = FootstepPlanner(ground_truth_cloud(scenario, cfg.cloud_spacing, cfg.eta), oracle, cfg, sole_size())
    extra = [Placement(*f.as_tuple()) for f in (scenario.start.left, scenario.start.right, scenario.goal.left,
                                                scenario.goal.right)]
    graph = StanceGraph(planner.terrain, oracle, cfg.stance, planner.sole, extra)
    marked = graph.surely_unsupported()
    assert not marked[graph.extra_keys].any()
    keys = np.flatnonzero(marked)
    assert len(keys) > 500
    graph._evaluate(keys)
    assert (graph._valid[keys] == 0).all()
    assert (graph._diagnosis[keys, 2] < cfg.terrain.min_support).all()  # for want of support
    every = np.arange(graph.n_grid)
    graph._evaluate(every)
    short = (graph._valid[every] == 0) & (graph._diagnosis[every, 2] < cfg.terrain.min_support)
    assert marked[every][short].mean() > 0.95  # the keys near an edge are tested exactly
    x, y = graph.px[every], graph.py[every]
    inside = (np.abs(y) < 0.45) & (((x > -0.15) & (x < 0.35)) | ((x > 0.75) & (x < 1.15)))
    assert not marked[every][inside].any()


def test_a_walk_only_the_floor_edge_would_allow_is_refused_without_a_search(oracle):
    """A water strip across the floor leaves 18 cm of it at either end: too narrow for a biped,
    whose soles keep 18 cm apart sideways, but the relaxed graph crossed there with its soles off
    the floor, and the search expanded 384 k states (34 s) before refusing. With the support
    test the bound proves the goal out of reach at once (the blind plan words the reason)."""
    data = {"name": "suite_11_0",
            "floor": [{"material": "wood", "x": [-0.6, 1.857], "y": [-1.0, 1.0]},
                      {"material": "asphalt", "x": [0.831, 1.195], "y": [-0.08, 0.441]},
                      {"material": "ceramic", "x": [0.452, 1.084], "y": [-0.771, 0.398]},
                      {"material": "water", "x": [0.5625, 0.987], "y": [-0.815, 0.824]}],
            "obstacles": [{"center": [0.459, -0.053, 0.18], "size": [0.209, 0.351, 0.36], "yaw": -0.223},
                          {"center": [0.468, 0.277, 0.114], "size": [0.171, 0.374, 0.229], "yaw": -0.298}],
            "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
            "goal": {"left": [1.257, 0.099, 0.0], "right": [1.257, -0.101, 0.0]}}
    scenario = parse_scenario(data)
    result = plan_on_cloud(ground_truth_cloud(scenario, CONFIG.cloud_spacing, CONFIG.eta), scenario, config=CONFIG,
                           oracle=oracle)
    assert not result.plan.plan_found
    assert result.plan.expansions <= 10, result.plan.expansions
    assert "more friction" in result.plan.reason
