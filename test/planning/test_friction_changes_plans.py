"""Friction changes plans (issue 19): with oracle tables whose f_RCOF spans the friction of real
floors, lower friction means slower steps, or a way round where that is cheaper. Planned on the
ground truth with the shipped tables, no execution (test_run_scenario.py walks them)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from friction_walk.materials import MaterialTable, load_materials
from friction_walk.perception.friction import FrictionMixture, pixel_friction
from friction_walk.planning.config import load_planner_config
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.oracle_tables import OracleTables
from friction_walk.planning.scenario_planning import default_oracle, plan_on_cloud
from friction_walk.run_scenario import stances_per_material
from friction_walk.scenario import load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[2]
Z95 = 1.6448536269514722  # the standard normal's 0.95-quantile: Q = mean - Z95 * std at η = 0.95


@pytest.fixture(scope="module")
def config():
    return load_planner_config()


@pytest.fixture(scope="module")
def oracle(config):
    return default_oracle(config=config)


def with_quantiles(quantiles: dict[str, float]) -> MaterialTable:
    """The materials table with each named material's mean moved so that its Q_{0.05} is the given value."""
    table = load_materials().with_quantiles(quantiles, 0.95)
    for name, q in quantiles.items():  # the definition, by hand
        m = table.by_name(name)
        assert m.friction_mean - Z95 * m.friction_std == pytest.approx(q)
    return table


def plan(scenario, config, oracle, planner="friction", materials=None):
    cloud = ground_truth_cloud(scenario, config.cloud_spacing, config.eta, materials)
    result = plan_on_cloud(cloud, scenario, planner, config, oracle, materials=materials).plan
    assert result.plan_found, result.reason
    return result


def duration(p) -> float:
    return sum(sum(s.timing) for s in p.stances)


def test_the_tables_span_the_friction_of_real_floors(config):
    rcof = OracleTables.load(config.oracle_tables).rcof
    finite = rcof[np.isfinite(rcof)]
    assert finite.min() <= 0.02 and finite.max() >= 0.35  # issue 19's acceptance


def test_the_paper_quantiles_put_fewer_stances_on_wood(config, oracle):
    """The paper's lab (Q 0.1 on wood, 0.4 on ceramic): the friction-aware plan keeps off the wood
    more than the blind one, which walks straight with one foot on each."""
    materials = with_quantiles({"wood": 0.1, "ceramic": 0.4})
    q = pixel_friction(np.eye(len(materials))[[materials.names.index("wood"), materials.names.index("ceramic")]],
                       config.eta, FrictionMixture.from_materials(materials)).quantile
    np.testing.assert_allclose(q, [0.1, 0.4], atol=1e-4)
    scenario = load_scenario(ROOT / "scenarios" / "lab_wood_ceramic.yaml")
    aware = plan(scenario, config, oracle, "friction", materials)
    blind = plan(scenario, config, oracle, "blind", materials)
    on_wood = {name: stances_per_material(p, scenario).get("wood", 0) for name, p in (("aware", aware), ("blind", blind))}
    assert on_wood["aware"] < on_wood["blind"], on_wood
    for s in aware.stances:  # every planned contact within what its ground holds
        for f in s.contacts().values():
            assert f.friction >= 0.1 - 1e-6


def test_lower_friction_means_slower_steps(config, oracle):
    """One floor, the same walk, three quantiles: the walk takes longer the less the floor holds."""
    scenario = parse_scenario({"name": "one_floor", "floor": [{"material": "wood", "x": [-0.6, 1.6], "y": [-1.0, 1.0]}],
                               "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
                               "goal": {"left": [1.0, 0.1, 0.0], "right": [1.0, -0.1, 0.0]}})
    durations = [duration(plan(scenario, config, oracle, "friction", with_quantiles({"wood": q}))) for q in (0.1, 0.3, 0.7)]
    assert durations[0] > durations[1] > durations[2], durations


def test_grass_crossing_slows_down_on_the_grass_and_blind_does_not(config, oracle):
    scenario = load_scenario(ROOT / "scenarios" / "grass_crossing.yaml")
    grass = load_materials().names.index("grass")

    def phases_on(p, on_grass: bool) -> list[float]:
        out = []
        for s in p.stances:
            feet = list(s.contacts().values())
            touches = any(int(scenario.material_at(f.x, f.y)) == grass for f in feet)
            if touches == on_grass:
                out.append(sum(s.timing))
        return out

    aware, blind = plan(scenario, config, oracle), plan(scenario, config, oracle, "blind")
    assert np.mean(phases_on(aware, True)) > np.mean(phases_on(aware, False))  # slower on the grass
    assert np.mean(phases_on(aware, True)) > np.mean(phases_on(blind, True))  # slower than the blind robot there
    assert duration(aware) > duration(blind)
