"""What the relaxed stance graph knows of obstacles (planning/node_heights.py): every placement the
stance graph accepts lies within its node's height bounds, a node ruled out holds none, a trunk
the relaxation calls blocked is blocked for the stance graph too, and a sole on the floor never
gets onto a box's top. The bound built on them stays admissible: test_goal_bound.py's exhaustive
test runs on scenes with tall boxes beside the walk."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from friction_walk.planning.config import load_planner_config
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.node_heights import NodeHeights, TrunkClearance
from friction_walk.model.dimensions import sole_size
from friction_walk.planning.planner import FootstepPlanner
from friction_walk.planning.scenario_planning import default_oracle
from friction_walk.planning.stance_bound import _trunk_blocked
from friction_walk.planning.stance_graph import Placement, StanceGraph
from friction_walk.scenario import parse_scenario

CONFIG = replace(load_planner_config(), terrain=replace(load_planner_config().terrain, voxel_size=0.05))
CONFIG = replace(CONFIG, stance=replace(CONFIG.stance, yaw_count=16))


@pytest.fixture(scope="module")
def oracle():
    return default_oracle(config=CONFIG)


def _box_graph(oracle, centre, size, name: str, hide_floor_under: bool = False):
    """A wood floor with one box, its planner and stance graph; ``hide_floor_under``: the cloud
    without the floor under the box (as a camera sees it; the ground-truth cloud keeps it)."""
    data = {"name": name, "floor": [{"material": "wood", "x": [-0.3, 1.1], "y": [-0.7, 0.7]}],
            "obstacles": [{"center": centre, "size": size}],
            "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
            "goal": {"left": [0.9, 0.1, 0.0], "right": [0.9, -0.1, 0.0]}}
    scenario = parse_scenario(data)
    cloud = ground_truth_cloud(scenario, CONFIG.cloud_spacing, CONFIG.eta)
    if hide_floor_under:
        xyz = cloud.xyz.reshape(-1, 3)
        under = ((np.abs(xyz[:, 0] - centre[0]) < size[0] / 2) & (np.abs(xyz[:, 1] - centre[1]) < size[1] / 2)
                 & (xyz[:, 2] < size[2] - 0.01))
        cloud = cloud.select(np.flatnonzero(~under))
    planner = FootstepPlanner(cloud, oracle, CONFIG, sole_size())
    extra = [Placement(*f.as_tuple()) for f in (scenario.start.left, scenario.start.right, scenario.goal.left,
                                                scenario.goal.right)]
    return planner, StanceGraph(planner.terrain, oracle, CONFIG.stance, planner.sole, extra), extra


def _scene(seed: int, oracle):
    """A box of random size and height (some a sole fits on top of): the planner, the stance graph
    and the box."""
    rng = np.random.default_rng(seed)
    size = [rng.uniform(0.1, 0.5), rng.uniform(0.1, 0.5), rng.uniform(0.05, 0.5)]
    centre = [rng.uniform(0.2, 0.6), rng.uniform(-0.3, 0.3), size[2] / 2.0]
    planner, graph, _ = _box_graph(oracle, centre, size, f"box_{seed}")
    return planner, graph, (centre, size)


@pytest.mark.parametrize("seed", range(6))
def test_every_valid_placement_lies_within_its_nodes_heights(oracle, seed):
    planner, graph, _ = _scene(seed, oracle)
    n_yaw = graph.params.yaw_count
    nodes = graph.terrain.candidates[:, :2]
    p = graph.params
    disc = NodeHeights.of(nodes, graph.terrain, planner.sole, p.obstacle_height)
    exact = NodeHeights.of(nodes, graph.terrain, planner.sole, p.obstacle_height, graph)
    keys = np.arange(graph.n_grid)
    graph._evaluate(keys)
    valid = (graph._valid[keys] == 1).reshape(-1, n_yaw)
    h = graph._height[keys].reshape(-1, n_yaw)
    clear = p.foot_clearance
    free = graph.obstacle_boxes.feet_free(keys, np.full(len(graph.px), -1, np.int8), graph.px, graph.py, graph.pyaw,
                                          graph._height, planner.sole[0] + 2 * clear, planner.sole[1] + 2 * clear,
                                          p.obstacle_height, p.swing_height).reshape(-1, n_yaw)
    for bounds, accepted in ((disc, valid), (exact, valid & free)):
        for i, j in zip(*np.nonzero(accepted)):
            assert bounds.feasible[i], (i, j, h[i, j], bounds.low[i], bounds.high[i])
            assert bounds.low[i] - 1e-9 <= h[i, j] <= bounds.high[i] + 1e-9, (i, j, h[i, j], bounds.low[i],
                                                                              bounds.high[i])
    # judged exactly, a node is feasible where some yaw is valid with its swing foot's box free
    near = exact.low != disc.low
    assert near.any()
    assert np.array_equal(exact.feasible[near], (valid & free).any(axis=1)[near])
    assert (~disc.feasible).sum() > 0 or (~exact.feasible).sum() > 0  # the box's edges rule nodes out


@pytest.mark.parametrize("seed", range(6))
def test_a_trunk_the_relaxation_calls_blocked_is_blocked_for_the_stance_graph(oracle, seed):
    planner, graph, (centre, size) = _scene(seed, oracle)
    p = graph.params
    nodes = graph.terrain.candidates[:, :2]
    heights = NodeHeights.of(nodes, graph.terrain, planner.sole, p.obstacle_height, graph)
    usable = heights.feasible
    trunk = TrunkClearance.of(graph.obstacle_boxes.points, float(heights.low[usable].min()),
                              float(heights.high[usable].max()), p.trunk_box)
    rng = np.random.default_rng(100 + seed)
    n_yaw = graph.params.yaw_count
    near = np.flatnonzero(np.hypot(nodes[:, 0] - centre[0], nodes[:, 1] - centre[1]) < 0.6)
    keys = (near[:, None] * n_yaw + np.arange(n_yaw)).ravel()
    graph._evaluate(keys)
    keys = keys[graph._valid[keys] == 1]
    discs = trunk.grid()
    discs[6] = -1.0  # the discs alone, without the exact box test
    blocked = by_discs = 0
    for _ in range(3000):
        a, b = rng.choice(keys, 2)
        ca, sa, cb, sb = (f(graph.pyaw[k]) for k in (a, b) for f in (math.cos, math.sin))
        args = (graph.px[a], graph.py[a], ca, sa, graph.px[b], graph.py[b], cb, sb, trunk.distance)
        if _trunk_blocked(*args, trunk.grid(), trunk.prefix):
            blocked += 1
            assert not graph._trunks_free(np.array([a]), np.array([b]))[0], (a, b)
        if _trunk_blocked(*args, discs, trunk.prefix):
            by_discs += 1
            assert _trunk_blocked(*args, trunk.grid(), trunk.prefix)  # the box holds its discs
    if size[2] > p.trunk_box[3] + 0.1:  # a box tall enough to meet a trunk: the box test sees more
        assert blocked > by_discs > 0


def test_a_sole_on_the_floor_never_gets_onto_a_box_top(oracle):
    """A 0.3 m tall box with room for a sole on top: the top's nodes are feasible placements (a
    sole could stand there), but no sole starting on the floor can land there."""
    planner, graph, extra = _box_graph(oracle, [0.5, 0.0, 0.15], [0.5, 0.5, 0.3], "box_top", hide_floor_under=True)
    xy = np.vstack([graph.terrain.candidates[:, :2], [[f.x, f.y] for f in extra]])
    p = graph.params
    heights = NodeHeights.of(xy, graph.terrain, planner.sole, p.obstacle_height, graph)
    n = len(xy)
    top = (np.abs(xy[:, 0] - 0.5) < 0.1) & (np.abs(xy[:, 1]) < 0.1)
    assert top.any() and heights.feasible[top].all() and (heights.low[top] > 0.25).all()
    for side in range(2):
        reached = heights.reachable(xy, np.ones(n, bool), n - 4 + side, planner.max_step, p.obstacle_height,
                                    p.swing_height)
        assert not reached[top].any()
        assert reached[n - 2 + side]  # its goal, past the box
