"""Scenario files: the shipped ones load; every kind of mistake gives a one-line error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from friction_walk.scenario import FootPose, ScenarioError, load_scenario, parse_scenario

SCENARIOS = sorted((Path(__file__).resolve().parents[1] / "scenarios").glob("*.yaml"))
BASE = {
    "name": "t",
    "floor": [{"material": "wood", "x": [-0.5, 1.5], "y": [0.0, 1.0]},
              {"material": "ceramic", "x": [-0.5, 1.5], "y": [-1.0, 0.0]}],
    "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
    "goal": {"left": [1.0, 0.1, 0.0], "right": [1.0, -0.1, 0.0]},
}


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenarios_load(path):
    s = load_scenario(path)
    assert s.name == path.stem
    assert s.start.left.y > s.start.right.y


def test_lab_scenarios_are_the_paper_mock_up():
    for name in ("lab_wood_ceramic", "lab_cloth"):
        s = load_scenario(SCENARIOS[[p.stem for p in SCENARIOS].index(name)])
        for stance in (s.start, s.goal):
            assert s.material_at(stance.left.x, stance.left.y) == 13  # wood
            assert s.material_at(stance.right.x, stance.right.y) == 8  # ceramic
        assert s.goal.left.x - s.start.left.x == pytest.approx(1.0)
    cloth = load_scenario(SCENARIOS[[p.stem for p in SCENARIOS].index("lab_cloth")])
    assert cloth.material_at(0.55, -0.1) == 9 and cloth.physics_friction("cloth") == 0.15
    assert cloth.physics_friction("wood") == pytest.approx(0.88)  # default: the table mean


def test_later_patches_lie_on_top():
    s = parse_scenario({**BASE, "floor": BASE["floor"] + [{"material": "cloth", "x": [0.3, 0.6], "y": [-0.4, 0.4]}]})
    np.testing.assert_array_equal(s.material_at([0.0, 0.4, 0.4, 1.0, 2.0], [0.5, 0.2, -0.2, -0.5, 0.0]),
                                  [13, 9, 9, 8, -1])


def test_a_patch_may_carry_its_own_true_friction():
    """A wet strip of ceramic: the camera sees ceramic, PyBullet holds 0.2 there and the table's
    value (or the file's per material) everywhere else."""
    wet = {"material": "ceramic", "x": [0.4, 0.7], "y": [-1.0, 0.0], "true_friction": 0.2}
    s = parse_scenario({**BASE, "floor": BASE["floor"] + [wet], "true_friction": {"wood": 0.5}})
    assert s.floor[-1].true_friction == 0.2 and s.floor[1].true_friction is None
    np.testing.assert_allclose(s.friction_at([0.5, 0.0, 0.0, 3.0], [-0.5, -0.5, 0.5, 0.0]), [0.2, 0.97, 0.5, np.nan])
    np.testing.assert_array_equal(s.material_at([0.5, 0.0], [-0.5, -0.5]), [8, 8])  # still ceramic to the eye


def _bad(**changes):
    return {**BASE, **changes}


@pytest.mark.parametrize("data, message", [
    (_bad(floor=[{"material": "lava", "x": [0, 1], "y": [0, 1]}]), "unknown material 'lava'; known materials: asphalt"),
    (_bad(floor=[{"material": "wood", "x": [1, 0], "y": [0, 1]}]), r"floor\[0\].x = \[1.0, 0.0\] is empty"),
    (_bad(floor=[{"material": "wood", "x": "wide", "y": [0, 1]}]), r"floor\[0\].x must be a pair"),
    (_bad(floor=[]), "'floor' must be a non-empty list"),
    (_bad(start={"left": [0.0, 0.05, 0.0], "right": [0.0, -0.05, 0.0]}), "start feet overlap"),
    (_bad(goal={"left": [1.45, 0.1, 0.0], "right": [1.0, -0.1, 0.0]}), r"goal left foot .* off the floor"),
    (_bad(start={"left": [0.0, 0.1]}), "start must have exactly 'left' and 'right'"),
    (_bad(true_friction={"wood": -1}), r"true_friction.wood = -1.0 must be in \(0, 2\]"),
    (_bad(floor=[{"material": "wood", "x": [-0.5, 1.5], "y": [-1, 1], "true_friction": "wet"}]),
     r"floor\[0\].true_friction must be a number, got 'wet'"),
    (_bad(floor=[{"material": "wood", "x": [-0.5, 1.5], "y": [-1, 1], "colour": 1}]), r"floor\[0\] must be"),
    (_bad(obstacles=[{"center": [0, 0, 0], "size": [0, 1, 1]}]), r"obstacles\[0\].size must be positive"),
    (_bad(colour="red"), r"unknown keys \['colour'\]"),
    ([1, 2], "expected a mapping"),
])
def test_mistakes_give_one_line_errors(data, message):
    with pytest.raises(ScenarioError, match=message) as info:
        parse_scenario(data, "bad.yaml")
    assert "\n" not in str(info.value) and str(info.value).startswith("bad.yaml: ")


def test_malformed_yaml_and_missing_file(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("floor: [ {material: wood\n")
    with pytest.raises(ScenarioError, match="malformed YAML") as info:
        load_scenario(p)
    assert "\n" not in str(info.value)
    with pytest.raises(ScenarioError, match="cannot read scenario"):
        load_scenario(tmp_path / "missing.yaml")
    p.write_text(yaml.safe_dump(BASE))
    assert load_scenario(p).name == "t"


def test_changes_are_parsed_in_time_order_and_applied_by_at():
    from friction_walk.scenario import parse_scenario

    base = {"name": "c", "floor": [{"material": "wood", "x": [-1, 2], "y": [-1, 1]}],
            "start": {"left": [0, 0.1, 0], "right": [0, -0.1, 0]}, "goal": {"left": [1, 0.1, 0], "right": [1, -0.1, 0]}}
    s = parse_scenario({**base, "changes": [
        {"at_s": 2.0, "floor": [{"material": "water", "x": [0.4, 0.6], "y": [-0.2, 0.2]}]},
        {"at_s": 5.0, "obstacles": [{"center": [0.8, 0.0, 0.1], "size": [0.2, 0.2, 0.2]}]}]})
    assert [c.at_s for c in s.changes] == [2.0, 5.0]
    assert s.at(1.0) is s and s.material_at(0.5, 0.0) == s.at(1.0).material_at(0.5, 0.0)
    later = s.at(2.5)
    assert later.material_at(0.5, 0.0) == 6 and len(later.changes) == 1 and not later.obstacles  # water: id 6
    assert len(s.at(9.0).obstacles) == 1 and not s.at(9.0).changes
    for changes, match in (([{"at_s": -1.0}], "must be >= 0"), ([{"floor": []}], r"changes\[0\] must be"),
                           ([{"at_s": 1, "floor": [{"material": "velvet", "x": [0, 1], "y": [0, 1]}]}], "velvet"),
                           ([{"at_s": 3}, {"at_s": 1}], "in the order"), ({"at_s": 1}, "must be a list")):
        with pytest.raises(ScenarioError, match=match):
            parse_scenario({**base, "changes": changes})


def test_a_foot_pose_covers_the_points_of_its_sole_rectangle_grown_by_the_margin():
    foot = FootPose(1.0, 2.0, np.pi / 2)  # the sole's length along world y
    pts = np.array([[1.0, 2.0], [1.0, 2.0 + 0.09], [1.0 + 0.09, 2.0], [1.0 + 0.04, 2.0 + 0.09]])
    assert foot.covers(pts, (0.2, 0.1)).tolist() == [True, True, False, True]
    assert foot.covers(pts, (0.2, 0.1), margin=0.05).tolist() == [True, True, True, True]
    assert foot.covers(np.zeros((0, 2)), (0.2, 0.1)).shape == (0,)
