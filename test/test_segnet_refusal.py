"""A refusal that is RIGHT, from the shipped SegNet: on test/scenarios/goal_on_water.yaml the goal
stance stands in a water puddle 1.2 m ahead (well inside the head scan's 0.35-2 m view), the start on
asphalt. The planner must refuse because of the goal on water, not the start, and SegNet must see
the puddle as water: a broken perception (no water seen, or the start unreadable) fails this test,
unlike the lab scenes' refusals at the start."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from friction_walk.materials import load_materials
from friction_walk.planning.scenario_planning import plan_on_cloud
from friction_walk.run_scenario import DEFAULT_MODEL, scenario_cloud
from friction_walk.scenario import load_scenario

SCENARIO = Path(__file__).resolve().parent / "scenarios" / "goal_on_water.yaml"
#: share of the SegNet cloud's floor points inside the puddle whose argmax is water; measured with
#: models/segnet_default.pt: 0.985 over the whole patch (7200 points), 1.000 5 cm inside its edges
WATER_SHARE_BAR = 0.9


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SCENARIO)


@pytest.fixture(scope="module")
def cloud(scenario):
    return scenario_cloud(scenario, "segnet", DEFAULT_MODEL)  # the head scan, SegNet on each view


def test_segnet_refuses_because_the_goal_is_on_water(scenario, cloud):
    plan = plan_on_cloud(cloud, scenario, from_camera=True).plan
    assert not plan.plan_found
    reason = plan.reason or ""
    assert reason.startswith("goal "), reason
    assert "on water" in reason and "start" not in reason.split(":")[0], reason
    assert "where the robot stands" not in reason, reason


def test_segnet_sees_the_puddle_as_water(scenario, cloud):
    (puddle,) = [p for p in scenario.floor if p.material == "water"]
    c = cloud.flat_valid()
    assert c.probabilities is not None
    x, y, z = c.xyz.T
    inside = puddle.contains(x, y) & (np.abs(z) < 0.03)
    assert inside.sum() > 1000, f"only {inside.sum()} floor points on the puddle: the head scan missed it"
    share = float((c.probabilities[inside].argmax(axis=-1) == load_materials().by_name("water").id).mean())
    assert share >= WATER_SHARE_BAR, f"SegNet reads {share:.3f} of the puddle's points as water"
