"""The footstep planner on the paper's lab scenarios and on impossible requests."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from friction_walk.materials import load_materials
from friction_walk.model.dimensions import sole_size
from friction_walk.planning.config import StanceParams, load_planner_config
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.scenario_planning import default_oracle, plan_on_cloud, plan_scenario
from friction_walk.planning.stance_graph import NONE, StanceGraph, lifted
from friction_walk.scenario import FootPose, Stance, load_scenario, parse_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
CONFIG = load_planner_config()
CLOTH = load_materials().names.index("cloth")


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
    sole = sole_size()
    for s in plan.stances:
        for f in s.contacts().values():
            corners = FootPose(f.x, f.y, f.yaw).corners(sole)
            assert not np.any(scenario.material_at(corners[:, 0], corners[:, 1]) == CLOTH), "a sole touches the cloth"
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
    near_a_box = [(0, 1), (0, lifted(1)), (lifted(0), 5), (7, NONE), (7, 9)]  # swing origins kept: NONE out
    assert StanceGraph.unfold(near_a_box) == StanceGraph.unfold(folded)


def test_warm_up_plans_a_tiny_scene(oracle):
    """The planner node's start-up plan (scenario_planning.warm_up) runs on the configured oracle."""
    from friction_walk.planning.scenario_planning import warm_up
    assert warm_up(oracle, CONFIG) >= 0.0


def test_no_swing_passes_through_a_box_beside_the_path(oracle):
    """A box whose corner reaches toward the straight line from start to goal, clear of every
    placement the plan would like: each swing of the plan, the sole moved from its old placement to
    its new one (poses interpolated), keeps off the box (the whole-body plan swings the foot a few
    centimetres up, lower than the box). Before the swept check the right foot's swing crossed the
    corner and the robot fell (suite seed 1, scene 0)."""
    from friction_walk.model.dimensions import sole_size
    from friction_walk.scenario import FootPose, rectangles_overlap

    box = {"center": [0.564, -0.155, 0.118], "size": [0.347, 0.226, 0.236], "yaw": -0.2965}
    scenario = parse_scenario({"name": "box_beside", "floor": [{"material": "grass", "x": [-0.6, 1.8], "y": [-1.0, 1.0]}],
                               "obstacles": [box], "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
                               "goal": {"left": [1.2, 0.3, 0.0], "right": [1.2, 0.1, 0.0]}})
    config = load_planner_config()
    cloud = ground_truth_cloud(scenario, config.cloud_spacing, config.eta)
    plan = plan_on_cloud(cloud, scenario, "friction", config, oracle).plan
    assert plan.plan_found, plan.reason
    ob = scenario.obstacles[0]
    c, s = math.cos(ob.yaw), math.sin(ob.yaw)
    corners = np.array([[ob.size[0], ob.size[1]], [-ob.size[0], ob.size[1]], [-ob.size[0], -ob.size[1]],
                        [ob.size[0], -ob.size[1]]]) / 2 @ np.array([[c, s], [-s, c]]) + ob.center[:2]
    last = {"l": scenario.start.left, "r": scenario.start.right}
    swings = 0
    for side, f in plan.footsteps():
        old = last[side]
        for a in np.linspace(0.0, 1.0, 21):
            pose = FootPose(old.x + a * (f.x - old.x), old.y + a * (f.y - old.y), old.yaw + a * (f.yaw - old.yaw))
            assert not rectangles_overlap(corners, pose.corners(sole_size())), (side, old, f, a)
        swings += (old.x, old.y) != (f.x, f.y)
        last[side] = FootPose(f.x, f.y, f.yaw)
    assert swings >= 4


def test_a_box_just_ahead_is_walked_around_with_every_swing_clear(oracle):
    """A box whose near face is 0.3 m ahead of the start: every first swing passes close to it.
    The search keeps where each swing began near the box and checks the exact sweep, so it finds a
    way around (the old check, sure for every origin at once, refused every first step), and every
    swing of the plan, its sole moved from the old placement to the new one, keeps off the box.
    Stopped by an expansion count, not the clock: the same plan on any machine."""
    from friction_walk.model.dimensions import sole_size
    from friction_walk.planning.ara_star import AraStarParams
    from friction_walk.scenario import FootPose, rectangles_overlap

    scenario = parse_scenario({"name": "box_ahead", "floor": [{"material": "wood", "x": [-0.5, 1.5], "y": [-0.8, 0.8]}],
                               "obstacles": [{"center": [0.45, 0.0, 0.1], "size": [0.3, 0.3, 0.2]}],
                               "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
                               "goal": {"left": [0.9, 0.1, 0.0], "right": [0.9, -0.1, 0.0]}})
    config = replace(load_planner_config(), search=AraStarParams(initial_epsilon=2.0, epsilon_step=0.5,
                                                                 max_expansions=20000))
    plan = plan_on_cloud(ground_truth_cloud(scenario, config.cloud_spacing, config.eta), scenario, "friction",
                         config, oracle).plan
    assert plan.plan_found, plan.reason
    ob = scenario.obstacles[0]
    corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * np.array(ob.size[:2]) / 2 + ob.center[:2]
    last = {"l": scenario.start.left, "r": scenario.start.right}
    for side, f in plan.footsteps():
        old = last[side]
        for a in np.linspace(0.0, 1.0, 41):
            pose = FootPose(old.x + a * (f.x - old.x), old.y + a * (f.y - old.y), old.yaw + a * (f.yaw - old.yaw))
            assert not rectangles_overlap(corners, pose.corners(sole_size())), (side, old, f, a)
        last[side] = FootPose(f.x, f.y, f.yaw)
    assert max(abs(s.left.y) for s in plan.stances if s.left) > 0.25 or \
        max(abs(s.right.y) for s in plan.stances if s.right) > 0.25  # it went around


@pytest.mark.parametrize("side", ["l", "r"])
def test_a_replan_lifts_first_the_sole_the_running_walk_lifts_next(oracle, lab_plans, side):
    """``lift_first``: the first step lifts that sole (a walking robot's weight is already leaving
    it), the plan is still optimal under that constraint and costs no less than the free one."""
    from friction_walk.receding_horizon import next_lift

    scenario = load_scenario(SCENARIOS / "lab_wood_ceramic.yaml")
    cloud = ground_truth_cloud(scenario, CONFIG.cloud_spacing, CONFIG.eta)
    free = lab_plans["lab_wood_ceramic"].plan
    plan = plan_on_cloud(cloud, scenario, config=CONFIG, oracle=oracle, lift_first=side).plan
    _check_plan_shape(plan, scenario)
    assert next_lift(plan.stances, 0) == side
    assert plan.cost >= free.cost - 1e-6 * abs(free.cost)
    if next_lift(free.stances, 0) == side:
        assert plan.cost == pytest.approx(free.cost, rel=1e-9)
    with pytest.raises(ValueError):
        plan_on_cloud(cloud, scenario, config=CONFIG, oracle=oracle, lift_first="x")


@pytest.mark.parametrize("from_camera", [False, True])
def test_a_robot_standing_beside_zero_friction_ground_can_walk_away(oracle, from_camera):
    """A standing robot's start sole is read without the friction margin: its sole holds there.
    Cloth 5 mm beside the right sole (inside the margin, outside the sole): a plan is found, and it
    never puts a sole's margin on the cloth. Cloth under the sole itself is still refused."""
    sole = sole_size()
    edge = -0.1 - sole[1] / 2 - 0.005  # 5 mm right of the right sole, within the 1.5 cm margin
    assert CONFIG.stance.friction_margin > 0.005 + CONFIG.cloud_spacing / 2  # a cloth point lies in the margin

    def scene(cloth_top: float):
        return parse_scenario({
            "name": "beside_cloth", "floor": [{"material": "wood", "x": [-0.5, 1.5], "y": [-0.6, 0.6]},
                                              {"material": "cloth", "x": [-0.3, 0.3], "y": [-0.6, cloth_top]}],
            "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
            "goal": {"left": [1.0, 0.1, 0.0], "right": [1.0, -0.1, 0.0]}})

    beside = scene(edge)
    cloud = ground_truth_cloud(beside, CONFIG.cloud_spacing, CONFIG.eta)
    plan = plan_on_cloud(cloud, beside, config=CONFIG, oracle=oracle, from_camera=from_camera).plan
    assert plan.plan_found, plan.reason
    assert plan.stances[0].right.friction > oracle.friction_floor()
    margin = CONFIG.stance.friction_margin
    for s in plan.stances[1:]:
        for f in s.contacts().values():
            if (f.x, f.y) == (0.0, -0.1):
                continue  # the start sole itself
            corners = FootPose(f.x, f.y, f.yaw).corners((sole[0] + 2 * margin, sole[1] + 2 * margin))
            assert not np.any(beside.material_at(corners[:, 0], corners[:, 1]) == CLOTH)

    # a walking replan's start soles may not have landed yet: they keep the margin
    plan = plan_on_cloud(cloud, beside, config=CONFIG, oracle=oracle, from_camera=from_camera, lift_first="l").plan
    assert not plan.plan_found and "start right foot" in plan.reason

    under = scene(-0.1)  # the cloth reaches under the right sole
    cloud = ground_truth_cloud(under, CONFIG.cloud_spacing, CONFIG.eta)
    plan = plan_on_cloud(cloud, under, config=CONFIG, oracle=oracle, from_camera=from_camera).plan
    assert not plan.plan_found and "start right foot" in plan.reason


def test_a_halted_robot_keeps_the_friction_its_plan_read_under_its_soles(oracle):
    """The live one-hot towel walk: a robot halted with its right toe 4 cm short of a towel. The
    camera cannot see the ground under and around its soles; the hidden ground continues what is
    seen nearest it, here a 2 cm strip of tiles and then the towel, so the sole's front reads the
    towel, the sole Q = 0, and every replan is refused (with a 25 cm disc around the sole, as
    before, too). What is seen cannot tell the two apart; the robot's own evidence can: nothing
    comes between a loaded sole and the floor, so given the Q its last plan read there
    (``stood_friction``), the standing robot plans on, and so does a walking replan whose start
    keeps that sole down. (The map also
    keeps the views of that ground from before the robot stood on it: planning/friction_map.py.)"""
    from friction_walk.cloud import FrictionCloud
    from friction_walk.planning.planner import FootstepPlanner

    materials = load_materials()
    k, ceramic = len(materials), materials.by_name("ceramic").id
    xs, ys = np.meshgrid(np.arange(-0.4, 1.5, 0.01) + 0.005, np.arange(-0.6, 0.6, 0.01) + 0.005)
    xyz = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], 1).astype(np.float32)
    start = Stance(FootPose(0.26, 0.17, 0.0), FootPose(0.26, -0.05, 0.0))
    goal = Stance(FootPose(1.2, 0.1, 0.0), FootPose(1.2, -0.1, 0.0))
    hidden = np.zeros(len(xyz), bool)
    for f in (start.left, start.right):  # the body hides 2 cm around each sole
        hidden |= (np.abs(xyz[:, 0] - f.x) <= 0.12 + 0.02) & (np.abs(xyz[:, 1] - f.y) <= 0.065 + 0.02)
    xyz = xyz[~hidden]
    towel = (xyz[:, 0] >= 0.42) & (xyz[:, 0] <= 0.78) & (xyz[:, 1] <= -0.02) & (xyz[:, 1] >= -0.4)
    label = np.where(towel, CLOTH, ceramic)
    probs = np.zeros((len(xyz), k), np.float32)
    probs[np.arange(len(xyz)), label] = 1.0
    q = np.where(towel, 0.0, 0.89).astype(np.float32)
    cloud = FrictionCloud(xyz, np.zeros((len(xyz), 3), np.uint8), label.astype(np.uint8), q, q, probabilities=probs)
    planner = FootstepPlanner(cloud, oracle, CONFIG, sole_size(), fill_start=True, materials=materials)
    refused = planner.plan(start, goal)
    assert not refused.plan_found and "no usable friction where the robot stands" in refused.reason
    assert "start right foot" in refused.reason
    plan = planner.plan(start, goal, stood_friction=(0.89, 0.89))
    assert plan.plan_found, plan.reason
    assert plan.stances[0].right.friction == pytest.approx(0.89)
    for s in plan.stances[1:]:  # the towel still kept off, by the whole sole
        for f in s.contacts().values():
            if (f.x, f.y) != (0.26, -0.05):
                assert not towel_under(f, sole_size())
    # walking, a sole that stays down until the replan's start is stood on too (the mission passes
    # receding_horizon.kept_sole_friction); one not known is read from the map
    walking = planner.plan(start, goal, lift_first="l", stood_friction=(0.89, 0.89))
    assert walking.plan_found, walking.reason
    walking = planner.plan(start, goal, lift_first="l", stood_friction=(0.89, 0.0))
    assert not walking.plan_found and "start right foot" in walking.reason
    assert not planner.plan(start, goal, stood_friction=(math.nan, 0.0)).plan_found  # not known: the map's


def towel_under(f, sole) -> bool:
    """Whether a sole's polygon (1 cm grid) meets the towel of the halted-robot test (x 0.42-0.78,
    y -0.4 to -0.02)."""
    from friction_walk.planning.sole_polygon import sole_points

    p = sole_points(FootPose(f.x, f.y, f.yaw), sole)
    return bool(np.any((p[:, 0] >= 0.42) & (p[:, 0] <= 0.78) & (p[:, 1] <= -0.02) & (p[:, 1] >= -0.4)))


def _towel_scene():
    towel = load_scenario(SCENARIOS / "towel_dropped.yaml")
    return towel, towel.at(math.inf)


# A live failure (issue 22, the one-hot towel walk): the running plan had put the left sole beside
# where the towel then fell, and the right sole, next to lift, could land nowhere off the towel.
BOXED = Stance(FootPose(0.38, 0.07, 0.196), FootPose(0.185, -0.175, 0.0))


def test_a_stance_boxed_in_by_low_friction_is_refused_before_the_search_and_soundly(oracle, monkeypatch):
    """The quick check (StanceGraph.can_step_from) says why in milliseconds; with it turned off the
    search (and its blind plan for the reason) finds no plan either; before the towel fell the same
    stance plans."""
    before, after = _towel_scene()
    sc = replace(after, start=BOXED)
    res = plan_on_cloud(ground_truth_cloud(sc), sc, config=CONFIG, oracle=oracle, lift_first="r")
    assert not res.plan.plan_found and "boxed in where it stands" in res.plan.reason, res.plan.reason
    assert "every route needs more friction" in res.plan.reason and res.plan.expansions == 0
    free = replace(before, changes=(), start=BOXED)
    assert plan_on_cloud(ground_truth_cloud(free), free, config=CONFIG, oracle=oracle, lift_first="r").plan.plan_found

    monkeypatch.setattr(StanceGraph, "can_step_from", lambda self, s, lifted=None, friction=None: True)
    slow = plan_on_cloud(ground_truth_cloud(sc), sc, config=CONFIG, oracle=oracle, lift_first="r").plan
    assert not slow.plan_found and "every route needs more friction" in slow.reason, slow.reason


def test_the_boxed_in_check_never_refuses_a_stance_the_search_can_leave(oracle, monkeypatch):
    """Random stances around the boxed-in one, each lift: where the check refuses, the full search
    with the check off finds no plan either (the check over-approximates the steps), and some
    stances it lets through do plan."""
    _, sc = _towel_scene()
    cloud = ground_truth_cloud(sc)
    rng = np.random.default_rng(7)
    refused = agreed = planned = 0
    original = StanceGraph.can_step_from
    for _ in range(14):
        d = rng.uniform(-1.0, 1.0, 5) * (0.06, 0.04, 0.2, 0.04, 0.04)  # around BOXED: some are, some not
        start = Stance(FootPose(BOXED.left.x + d[0], BOXED.left.y + d[1], BOXED.left.yaw + d[2]),
                       FootPose(BOXED.right.x + d[3], BOXED.right.y + d[4], 0.0))
        for lift in ("l", "r", None):
            case = replace(sc, start=start)
            monkeypatch.setattr(StanceGraph, "can_step_from", original)
            quick = plan_on_cloud(cloud, case, config=CONFIG, oracle=oracle, lift_first=lift).plan
            planned += quick.plan_found
            if "boxed in" not in quick.reason and "no step from the start stance" not in quick.reason:
                continue
            refused += 1
            monkeypatch.setattr(StanceGraph, "can_step_from", lambda self, s, lifted=None, friction=None: True)
            full = plan_on_cloud(cloud, case, config=CONFIG, oracle=oracle, lift_first=lift).plan
            assert not full.plan_found, (start, lift)
            agreed += 1
    assert refused >= 3 and planned >= 3 and agreed == refused, (refused, planned)
