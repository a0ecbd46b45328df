"""The conservative rectangle test of planning/cell_boxes.py and what the relaxed stance graph
builds on it: "holds a point" is never wrong (a point lies inside), a point well inside is always
found, and a key StanceGraph.surely_frictionless marks is one the stance graph itself evaluates to
a friction at or below the oracle's floor."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from friction_walk.model.dimensions import sole_size
from friction_walk.planning.cell_boxes import CellCounts, box_holds_a_cell
from friction_walk.planning.config import load_planner_config
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.planner import FootstepPlanner
from friction_walk.planning.scenario_planning import default_oracle
from friction_walk.planning.stance_graph import Placement, StanceGraph
from friction_walk.scenario import parse_scenario

CELL = 0.005


def _inside(points, mx, my, yaw, hl, hw, shrink=0.0):
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = points[:, 0] - mx, points[:, 1] - my
    return (np.abs(c * dx + s * dy) <= hl - shrink) & (np.abs(-s * dx + c * dy) <= hw - shrink)


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 10**6), yaw=st.floats(-math.pi, math.pi), hl=st.floats(0.02, 0.3),
       hw=st.floats(0.02, 0.3), n=st.integers(1, 40))
def test_a_rectangle_holds_a_cell_only_when_a_point_lies_inside_and_always_when_one_lies_well_inside(
        seed, yaw, hl, hw, n):
    rng = np.random.default_rng(seed)
    points = rng.uniform(-0.4, 0.4, (n, 2))
    counts = CellCounts.of(points, CELL, pad=0.5)
    mx, my = rng.uniform(-0.3, 0.3, 2)
    holds = box_holds_a_cell(mx, my, math.cos(yaw), math.sin(yaw), hl, hw, counts.prefix, counts.grid)
    if holds:
        assert _inside(points, mx, my, yaw, hl, hw).any()
    if _inside(points, mx, my, yaw, hl, hw, shrink=math.sqrt(2.0) * CELL + 1e-9).any():
        assert holds


def test_no_points_hold_nothing():
    counts = CellCounts.of(np.zeros((0, 2)), CELL)
    assert not counts.keys_hold(np.zeros(3), np.zeros(3), np.zeros(3), np.arange(3), 0.1, 0.1).any()


@pytest.fixture(scope="module")
def water_graph():
    config = load_planner_config()
    config = replace(config, terrain=replace(config.terrain, voxel_size=0.04), stance=replace(config.stance,
                                                                                             yaw_count=16))
    data = {"name": "beside_water", "floor": [{"material": "wood", "x": [-0.3, 1.3], "y": [-0.6, 0.6]},
                                              {"material": "water", "x": [0.4, 0.8], "y": [-0.25, 0.25]}],
            "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
            "goal": {"left": [1.1, 0.1, 0.0], "right": [1.1, -0.1, 0.0]}}
    scenario = parse_scenario(data)
    oracle = default_oracle(config=config)
    planner = FootstepPlanner(ground_truth_cloud(scenario, config.cloud_spacing, config.eta), oracle, config,
                              sole_size())
    extra = [Placement(*f.as_tuple()) for f in (scenario.start.left, scenario.start.right, scenario.goal.left,
                                                scenario.goal.right)]
    return StanceGraph(planner.terrain, oracle, config.stance, planner.sole, extra), oracle.friction_floor()


def test_a_key_marked_frictionless_reads_no_more_than_the_floor(water_graph):
    graph, floor = water_graph
    marked = graph.surely_frictionless(floor)
    keys = np.flatnonzero(marked)
    assert len(keys) > 200 and not marked[graph.extra_keys].any()
    graph._evaluate(keys)
    assert (graph._friction[keys] <= floor).all()
    # the mask is per yaw: beside the water a node holds keys marked and keys that can be stood on
    n_yaw = graph.params.yaw_count
    nodes = np.unique(keys // n_yaw)
    all_keys = (nodes[:, None] * n_yaw + np.arange(n_yaw)).ravel()
    graph._evaluate(all_keys)
    usable = (graph._valid[all_keys] == 1) & (graph._friction[all_keys] > floor)
    mixed = usable.reshape(-1, n_yaw).any(axis=1) & marked[all_keys].reshape(-1, n_yaw).any(axis=1)
    assert mixed.sum() > 10
    assert not (usable & marked[all_keys]).any()


def test_the_blind_planner_marks_nothing(water_graph):
    graph, floor = water_graph
    blind = StanceGraph(graph.terrain, graph.oracle, graph.params, graph.sole,
                        [Placement(*graph.placement(k)) for k in graph.extra_keys], blind_friction=0.5)
    assert not blind.surely_frictionless(floor).any()
