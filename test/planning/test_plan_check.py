"""The running plan judged on a newer map (planning/plan_check.py): what the search accepted holds
on its own map, a change the map shows breaks the step before it, and what the map cannot see or
the soles already stand on does not."""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings, strategies as st

from friction_walk.model.dimensions import sole_size
from friction_walk.planning.config import load_planner_config
from friction_walk.planning.footsteps import PlannedStance
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.oracle_tables import LIFT, PLACE
from friction_walk.planning.plan_check import check_plan
from friction_walk.planning.scenario_planning import default_oracle, plan_on_cloud
from friction_walk.scenario import parse_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
CONFIG = load_planner_config()
SOLE = sole_size()
TOWEL = {"material": "cloth", "x": [0.42, 0.78], "y": [-0.4, -0.02]}  # scenarios/towel_dropped.yaml's change


@pytest.fixture(scope="module")
def oracle():
    return default_oracle(config=CONFIG)


def _scene(extra_floor=(), obstacles=()):
    data = yaml.safe_load((SCENARIOS / "towel_dropped.yaml").read_text())
    data.pop("changes")
    data["floor"] += list(copy.deepcopy(extra_floor))
    data["obstacles"] = list(obstacles)
    return parse_scenario(data)


def _cloud(scenario):
    return ground_truth_cloud(scenario, CONFIG.cloud_spacing, CONFIG.eta)


@pytest.fixture(scope="module")
def before(oracle):
    """The plan made before the towel fell, and its map."""
    scenario = _scene()
    cloud = _cloud(scenario)
    plan = plan_on_cloud(cloud, scenario, config=CONFIG, oracle=oracle, from_camera=False).plan
    assert plan.plan_found, plan.reason
    return list(plan.stances), cloud


def _first_landing_on(stances, box):
    """(stance index, foot) of the first sole that lands with its centre inside ``box`` (x, y ranges)."""
    for j in range(1, len(stances)):
        for foot, f in stances[j].contacts().items():
            if box["x"][0] <= f.x <= box["x"][1] and box["y"][0] <= f.y <= box["y"][1] and \
                    foot not in stances[j - 1].contacts():
                return j, foot
    raise AssertionError("no sole of the plan lands there")


def test_a_plan_holds_on_the_map_it_was_made_on(before, oracle):
    stances, cloud = before
    for first in range(0, len(stances) - 1, 3):
        check = check_plan(cloud, stances[first:], oracle, CONFIG, SOLE)
        assert check.broken is None, check.reason
        assert all(r.seen for r in check.soles if r.stance > 0)


@pytest.mark.parametrize("name, extra, obstacles", [
    ("lab_cloth", (), ()),
    ("towel", (TOWEL,), ()),
    ("box", (), ({"center": [0.5, -0.3, 0.15], "size": [0.2, 0.2, 0.3]},)),
])
def test_a_plan_the_search_made_holds_on_its_own_map(oracle, name, extra, obstacles):
    """The check never refuses what the search accepted: it judges each step as the search did."""
    if name == "lab_cloth":
        scenario = parse_scenario(yaml.safe_load((SCENARIOS / "lab_cloth.yaml").read_text()))
    else:
        scenario = _scene(extra, obstacles)
    cloud = _cloud(scenario)
    plan = plan_on_cloud(cloud, scenario, config=CONFIG, oracle=oracle, from_camera=False).plan
    assert plan.plan_found, plan.reason
    check = check_plan(cloud, list(plan.stances), oracle, CONFIG, SOLE)
    assert check.broken is None, check.reason


def test_a_towel_on_a_landing_breaks_the_step_onto_it(before, oracle):
    stances, _ = before
    towel = _cloud(_scene([TOWEL]))
    j, foot = _first_landing_on(stances, TOWEL)
    for first in (0, j - 3):
        check = check_plan(towel, stances[first:], oracle, CONFIG, SOLE, first=first)
        assert check.broken == j - 1 - first, check.reason  # into the stances checked
        side = {"l": "left", "r": "right"}[foot]
        assert f"the step from stance {j - 1} " in check.reason  # the running plan's numbers
        assert f"the {side} sole of stance {j}" in check.reason
        assert "friction" in check.reason
        assert "(the plan counted on 0.89)" in check.reason
        landed = [r for r in check.soles if r.stance == j - first]
        assert landed and landed[0].now < 0.05 and landed[0].seen


def test_soles_already_down_keep_the_friction_their_plan_read(before, oracle):
    """Standing on the towel already (its sole down at the check's first stance), the plan's next
    steps hold: nothing comes between a loaded sole and the floor, and the steps off it were
    judged on the Q the plan read there. The map's reading of it is not consulted."""
    stances, _ = before
    towel = _cloud(_scene([TOWEL]))
    j, foot = _first_landing_on(stances, TOWEL)
    check = check_plan(towel, stances[j:], oracle, CONFIG, SOLE)
    down = [r for r in check.soles if r.stance == 0 and r.foot == foot][0]
    assert not down.seen and down.now == down.planned
    assert check.broken is None or check.broken > 0


def test_a_box_dropped_on_a_landing_breaks_the_step_onto_it(before, oracle):
    stances, _ = before
    j, foot = _first_landing_on(stances, {"x": [0.3, 0.7], "y": [-0.4, 0.0]})
    f = stances[j].contacts()[foot]
    boxed = _cloud(_scene(obstacles=[{"center": [f.x, f.y, 0.1], "size": [0.3, 0.2, 0.2]}]))
    check = check_plan(boxed, stances, oracle, CONFIG, SOLE)
    assert check.broken is not None and check.broken <= j - 1, check.reason
    assert "the map now shows" in check.reason


def test_ground_the_map_cannot_see_breaks_nothing(before, oracle):
    """Points gone under a landing (the body hides the ground near the feet): no evidence."""
    stances, cloud = before
    j, foot = _first_landing_on(stances, TOWEL)
    f = stances[j].contacts()[foot]
    xyz = cloud.xyz.copy()
    flat = xyz.reshape(-1, 3)
    hidden = np.hypot(flat[:, 0] - f.x, flat[:, 1] - f.y) < 0.2
    flat[hidden] = np.nan
    check = check_plan(replace(cloud, xyz=xyz), stances, oracle, CONFIG, SOLE)
    assert check.broken is None, check.reason
    landed = [r for r in check.soles if r.stance == j][0]
    assert not landed.seen and landed.now == landed.planned


def test_the_blind_plan_is_judged_on_its_geometry_only(before, oracle):
    stances, _ = before
    towel = _cloud(_scene([TOWEL]))
    assert check_plan(towel, stances, oracle, CONFIG, SOLE, blind=True).broken is None
    j, foot = _first_landing_on(stances, TOWEL)
    f = stances[j].contacts()[foot]
    boxed = _cloud(_scene([TOWEL], obstacles=[{"center": [f.x, f.y, 0.1], "size": [0.3, 0.2, 0.2]}]))
    assert check_plan(boxed, stances, oracle, CONFIG, SOLE, blind=True).broken is not None


def test_an_empty_or_far_map_breaks_nothing(before, oracle):
    stances, cloud = before
    far = replace(cloud, xyz=cloud.xyz + np.float32([50.0, 0.0, 0.0]))
    assert check_plan(far, stances, oracle, CONFIG, SOLE).broken is None
    assert check_plan(cloud, [], oracle, CONFIG, SOLE).broken is None


def _table_step(oracle, data):
    """A random lift or placement pose within the tables' grid, and a Q."""
    g = oracle.tables.grid
    kind = data.draw(st.sampled_from([LIFT, PLACE]))
    x = data.draw(st.floats(float(g.x[0]), float(g.x[-1])))
    y = data.draw(st.floats(float(g.y[0]), float(g.y[-1])))
    a = data.draw(st.floats(float(g.yaw[0]), float(g.yaw[-1])))
    return kind, (x, y, a)


@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_the_planned_timing_stays_the_cheapest_exactly_while_it_fits(oracle, data):
    """The check's premise: below the planned Q the feasible timings are a subset of those at it, so
    the oracle keeps the planned timing at a lower Q exactly when that timing's f_RCOF still fits
    (the timing at the new Q differs from the planned one iff the planned one no longer holds)."""
    kind, (x, y, a) = _table_step(oracle, data)
    q_plan = data.draw(st.floats(0.05, 1.5))
    stance, moving = (0.0, 0.0, 0.0), (x, -y if data.draw(st.booleans()) else y, a)
    stance_left = bool(moving[1] < 0)  # the tables' left stance has the other sole to its right (y < 0)
    planned = oracle._one(kind, stance_left, stance, moving, q_plan)
    if planned is None:
        return
    q_new = data.draw(st.floats(0.0, q_plan))
    now = oracle._one(kind, stance_left, stance, moving, q_new)
    same = now is not None and np.allclose(now.timing, planned.timing, rtol=0.0, atol=1e-9)
    assert same == (planned.rcof <= q_new)
