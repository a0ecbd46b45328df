"""Suite scenes: reproducible, within the issue's ranges, valid scenarios, and a feasibility verdict
from the layout alone that follows the corridor rule on hand-made layouts."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from friction_walk.materials import load_materials
from friction_walk.scenario import parse_scenario
from friction_walk.suite.scenes import WET_FACTOR, judge_feasibility, random_scene

SLOW = 0.06  # the friction a slow step needs (the tables' slowest steps: 0.02-0.06)


def test_the_same_seed_gives_the_same_scenes_and_another_seed_others():
    a = [random_scene(7, i).data for i in range(5)]
    assert a == [random_scene(7, i).data for i in range(5)]
    assert a != [random_scene(8, i).data for i in range(5)]


def test_scenes_stay_in_the_issues_ranges_and_parse():
    materials = load_materials()
    for i in range(40):
        scene = random_scene(3, i, wet_share=0.3)
        d = scene.data
        names = [p["material"] for p in d["floor"]]
        assert 2 <= len(names) <= 5 and len(set(names)) == len(names)
        assert materials.by_name(names[0]).traversable  # the base floor holds feet somewhere
        assert 0 <= len(d["obstacles"]) <= 2
        distance = d["goal"]["left"][0] - d["start"]["left"][0]
        assert 1.0 <= distance <= 3.0
        for n, mu in d["true_friction"].items():
            assert 0.0 < mu <= 2.0
        assert set(scene.wet) <= set(names)
        assert scene.scenario.name == d["name"]  # parse_scenario accepts it
        assert scene.feasible == (scene.reason == "")


def test_true_friction_is_the_material_pdf_truncated_at_zero_and_wet_holds_less():
    materials = load_materials()
    draws = {n: [] for n in materials.names}
    wet = {n: [] for n in materials.names}
    for i in range(400):
        s = random_scene(11, i, wet_share=0.5)
        for n, mu in s.data["true_friction"].items():
            (wet if n in s.wet else draws)[n].append(mu)
    grass = np.array(draws["grass"])
    assert len(grass) > 30 and abs(grass.mean() - 0.53) < 0.04 and abs(grass.std() - 0.10) < 0.03
    assert np.mean(wet["grass"]) == pytest.approx(WET_FACTOR * grass.mean(), rel=0.2)
    assert all(mu == materials.by_name("water").physics_friction for mu in draws["water"])


def _scene(floor, obstacles=(), true=None):
    return parse_scenario({"name": "hand", "floor": floor, "true_friction": true or {}, "obstacles": list(obstacles),
                           "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
                           "goal": {"left": [2.0, 0.1, 0.0], "right": [2.0, -0.1, 0.0]}})


BASE = {"material": "carpet", "x": [-0.6, 2.6], "y": [-1.0, 1.0]}


def test_a_water_strip_across_the_floor_makes_it_infeasible():
    ok, why = judge_feasibility(_scene([BASE, {"material": "water", "x": [0.8, 1.2], "y": [-1.0, 1.0]}]), SLOW)
    assert not ok and "corridor" in why


@pytest.mark.parametrize("gap, feasible", [(0.20, True), (0.10, False)])
def test_a_gap_in_the_strip_is_a_corridor_only_when_a_sole_fits(gap, feasible):
    floor = [BASE, {"material": "water", "x": [0.8, 1.2], "y": [-1.0, 0.3]},
             {"material": "water", "x": [0.8, 1.2], "y": [0.3 + gap, 1.0]}]
    ok, _ = judge_feasibility(_scene(floor), SLOW)
    assert ok == feasible


def test_ground_whose_true_friction_cannot_hold_a_slow_step_blocks_like_water():
    floor = [BASE, {"material": "marble", "x": [0.8, 1.2], "y": [-1.0, 1.0]}]
    assert judge_feasibility(_scene(floor, true={"marble": 0.5}), SLOW)[0]
    assert not judge_feasibility(_scene(floor, true={"marble": 0.05}), SLOW)[0]


def test_a_point_mass_at_zero_is_no_ground_whatever_its_physics_value():
    """Cloth slides with μ 0.15 in PyBullet, above a slow step's need, but its p.d.f. is a point
    mass at 0: the planner may never stand on it, and the judge does not count it as ground."""
    floor = [BASE, {"material": "cloth", "x": [0.8, 1.2], "y": [-1.0, 1.0]}]
    ok, why = judge_feasibility(_scene(floor, true={"cloth": 0.15}), SLOW)
    assert 0.15 > SLOW and not ok and "corridor" in why
    on_goal = [BASE, {"material": "snow", "x": [1.95, 2.3], "y": [-1.0, 1.0]}]  # under the goal soles' heels
    ok, why = judge_feasibility(_scene(on_goal, true={"snow": 0.1}), SLOW)
    assert not ok and why.startswith("the goal")


def test_boxes_block_the_corridor_and_a_goal_on_water_is_named():
    wall = [{"center": [1.0, y, 0.2], "size": [0.2, 0.5, 0.4], "yaw": 0.0} for y in (-0.75, -0.25, 0.25, 0.75)]
    assert not judge_feasibility(_scene([BASE], wall), SLOW)[0]
    assert judge_feasibility(_scene([BASE], wall[:3]), SLOW)[0]  # the last quarter open
    ok, why = judge_feasibility(_scene([BASE, {"material": "water", "x": [1.8, 2.6], "y": [-1.0, 1.0]}]), SLOW)
    assert not ok and why.startswith("the goal")


def test_the_default_slow_step_is_the_shipped_oracles():
    from friction_walk.planning.scenario_planning import default_oracle
    from friction_walk.suite.scenes import slow_step_friction
    need = slow_step_friction(default_oracle())
    assert need == pytest.approx(inspect.signature(random_scene).parameters["slow_step"].default, abs=0.003)
