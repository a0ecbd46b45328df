"""The footstep planner on the paper's lab scenarios and on impossible requests."""

from __future__ import annotations

import heapq
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from friction_walk.planning.config import StanceParams, load_planner_config
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.scenario_planning import default_oracle, plan_on_cloud, plan_scenario
from friction_walk.planning.stance_graph import NONE, Placement, StanceGraph
from friction_walk.scenario import load_scenario, parse_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
CONFIG = load_planner_config()


@pytest.fixture(scope="module")
def oracle():
    return default_oracle(config=CONFIG)


@pytest.fixture(scope="module")
def lab_plans(oracle):
    return {name: plan_scenario(load_scenario(SCENARIOS / f"{name}.yaml"), config=CONFIG, oracle=oracle)
            for name in ("lab_wood_ceramic", "lab_cloth")}


def _check_plan_shape(plan, scenario):
    assert plan.plan_found, plan.reason
    first, last = plan.stances[0], plan.stances[-1]
    assert (first.left.x, first.left.y, first.right.x, first.right.y) == (
        scenario.start.left.x, scenario.start.left.y, scenario.start.right.x, scenario.start.right.y)
    assert last.double_support
    tol = CONFIG.goal_position_tolerance
    assert math.hypot(last.left.x - scenario.goal.left.x, last.left.y - scenario.goal.left.y) <= tol
    assert math.hypot(last.right.x - scenario.goal.right.x, last.right.y - scenario.goal.right.y) <= tol
    for a, b in zip(plan.stances, plan.stances[1:]):
        assert a.double_support != b.double_support  # DS -> SS -> DS ...
        assert min(a.timing) > 0
    assert plan.epsilon == 1.0  # optimal within the budget


def test_lab_wood_ceramic_plan(lab_plans):
    scenario = load_scenario(SCENARIOS / "lab_wood_ceramic.yaml")
    _check_plan_shape(lab_plans["lab_wood_ceramic"].plan, scenario)


def test_lab_cloth_plan_goes_around_the_cloth_and_costs_more(lab_plans, oracle):
    scenario = load_scenario(SCENARIOS / "lab_cloth.yaml")
    plan = lab_plans["lab_cloth"].plan
    _check_plan_shape(plan, scenario)
    sole = (0.24, 0.13)
    from friction_walk.scenario import FootPose

    for s in plan.stances:
        for f in s.contacts().values():
            corners = FootPose(f.x, f.y, f.yaw).corners(sole)
            assert not np.any(scenario.material_at(corners[:, 0], corners[:, 1]) == 9), "a sole touches the cloth"
            assert f.friction > oracle.friction_floor()
    assert plan.cost > lab_plans["lab_wood_ceramic"].plan.cost


@pytest.mark.parametrize("material", ["cloth", "water"])
def test_goal_on_untraversable_material_fails_with_a_reason_within_budget(oracle, material):
    data = {"name": "bad_goal", "floor": [{"material": "wood", "x": [-0.5, 1.5], "y": [-0.6, 0.6]},
                                          {"material": material, "x": [0.7, 1.3], "y": [-0.5, 0.5]}],
            "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
            "goal": {"left": [1.0, 0.1, 0.0], "right": [1.0, -0.1, 0.0]}}
    result = plan_scenario(parse_scenario(data), config=CONFIG, oracle=oracle)
    plan = result.plan
    assert not plan.plan_found
    assert f"is on {material}" in plan.reason and "choose a goal on traversable ground" in plan.reason
    assert plan.expansions == 0  # said before any search (how fast: bench/bench_planner.py)


def test_a_friction_barrier_is_reported_as_such(oracle):
    data = {"name": "barrier", "floor": [{"material": "wood", "x": [-0.5, 1.5], "y": [-0.6, 0.6]},
                                         {"material": "water", "x": [0.3, 0.7], "y": [-0.6, 0.6]}],
            "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
            "goal": {"left": [1.0, 0.1, 0.0], "right": [1.0, -0.1, 0.0]}}
    plan = plan_scenario(parse_scenario(data), config=CONFIG, oracle=oracle).plan
    assert not plan.plan_found
    assert plan.reason.startswith("every route needs more friction than the surfaces offer")
    blind = plan_scenario(parse_scenario(data), planner="blind", config=CONFIG, oracle=oracle).plan
    assert blind.plan_found  # the friction-blind baseline walks over the water


def test_a_tiny_time_budget_is_reported(oracle):
    """A budget of 0 s stops the search at its first clock check, on any machine."""
    cfg = replace(CONFIG, search=replace(CONFIG.search, time_budget=0.0))
    plan = plan_scenario(load_scenario(SCENARIOS / "lab_cloth.yaml"), config=cfg, oracle=oracle).plan
    assert not plan.plan_found and "time budget" in plan.reason and "raise search.time_budget" in plan.reason


def test_unfold_puts_back_the_double_supports_between_steps():
    folded = [(0, 1), (0, NONE), (NONE, 5), (7, NONE), (7, 9)]  # start, steps, a goal double support
    assert StanceGraph.unfold(folded) == [(0, 1), (0, NONE), (0, 5), (NONE, 5), (7, 5), (7, NONE), (7, 9)]


def test_heuristic_never_exceeds_the_true_cost_to_go(oracle):
    """Backward Dijkstra over the whole stance graph of a small scenario."""
    data = {"name": "small", "floor": [{"material": "wood", "x": [-0.2, 0.55], "y": [-0.3, 0.3]},
                                       {"material": "grass", "x": [0.15, 0.3], "y": [-0.3, 0.0]}],
            "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
            "goal": {"left": [0.35, 0.1, 0.0], "right": [0.35, -0.1, 0.0]}}
    scenario = parse_scenario(data)
    cfg = replace(CONFIG, terrain=replace(CONFIG.terrain, voxel_size=0.07),
                  stance=replace(CONFIG.stance, yaw_count=8))
    result = plan_on_cloud(ground_truth_cloud(scenario, cfg.cloud_spacing, cfg.eta), scenario, config=cfg, oracle=oracle)
    assert result.plan.plan_found, result.plan.reason
    planner = result.planner
    extra = [Placement(*f.as_tuple()) for f in (scenario.start.left, scenario.start.right, scenario.goal.left,
                                                scenario.goal.right)]
    graph = StanceGraph(planner.terrain, oracle, cfg.stance, planner.sole, extra)
    start = (graph.extra_keys[0], graph.extra_keys[1])
    edges, frontier, seen = {}, [start], {start}
    while frontier:  # every state reachable from the start
        s = frontier.pop()
        edges[s] = list(graph.successors(s))
        for t, _ in edges[s]:
            if t not in seen:
                seen.add(t)
                frontier.append(t)
    reverse: dict = {}
    for s, out in edges.items():
        for t, c in out:
            reverse.setdefault(t, []).append((s, c))
    # the planner's own goal test and heuristic, rebuilt for this graph
    gl, gr = scenario.goal.left, scenario.goal.right
    tol, reach, k = cfg.goal_position_tolerance, planner.reach_radius, planner.k

    def d(key, foot):
        return math.hypot(graph.px[key] - foot.x, graph.py[key] - foot.y)

    def h(s):
        left, right = s
        if left != NONE and right != NONE:
            return k * (max(0, d(left, gl) - tol) + max(0, d(right, gr) - tol))
        if left != NONE:
            return k * (max(0, d(left, gl) - tol) + max(0, d(left, gr) - reach - tol))
        return k * (max(0, d(right, gr) - tol) + max(0, d(right, gl) - reach - tol))

    goals = [s for s in seen if s[0] != NONE and s[1] != NONE and d(s[0], gl) <= tol and d(s[1], gr) <= tol
             and abs(graph.pyaw[s[0]]) <= cfg.goal_yaw_tolerance and abs(graph.pyaw[s[1]]) <= cfg.goal_yaw_tolerance]
    assert goals
    ctg = {g: 0.0 for g in goals}
    heap = [(0.0, i, g) for i, g in enumerate(goals)]
    counter = len(heap)
    while heap:
        c, _, t = heapq.heappop(heap)
        if c > ctg.get(t, math.inf):
            continue
        for s, w in reverse.get(t, []):
            if c + w < ctg.get(s, math.inf):
                ctg[s] = c + w
                counter += 1
                heapq.heappush(heap, (c + w, counter, s))
    checked = [s for s in ctg]
    assert len(checked) > 100
    assert all(h(s) <= ctg[s] + 1e-6 for s in checked)
    own = planner._heuristic(*planner._goal_distances(graph, scenario.goal), tol, len(graph.px))
    assert all(own(s) <= ctg[s] + 1e-6 for s in checked)  # the planner's step-count heuristic too
    assert sum(own(s) > h(s) + 1e-6 for s in checked) > len(checked) / 2  # and it is the tighter one
    assert result.plan.cost == pytest.approx(ctg[start], rel=1e-9)  # and ARA* found the optimum
