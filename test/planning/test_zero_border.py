"""The border of zero-friction regions (planning/zero_border.py): a soft cloth grown by the border
vetoes a sole's corner the sole mixture lets through; specks of noise and ground away from a region
read as without the rule; the bounds the heuristics take from the terrain still hold."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from friction_walk.planning.config import for_segmentation, load_planner_config
from friction_walk.planning.terrain import Terrain, TerrainError, TerrainParams
from friction_walk.planning.zero_border import SEGMENTATION_ZERO_BORDER, zero_border_points
from test_sole_mixture import CERAMIC, CLOTH, K, PAPER, SOLE_L, SOLE_W, floor_cloud

GRID = np.arange(0.0, 1.0, 0.01) + 0.005
XY = np.stack(np.meshgrid(GRID, GRID, indexing="ij"), axis=-1).reshape(-1, 2)


def _square(xy, x0, x1, y0, y1):
    return (xy[:, 0] >= x0) & (xy[:, 0] < x1) & (xy[:, 1] >= y0) & (xy[:, 1] < y1)


def test_a_region_is_grown_by_the_border_and_a_speck_is_not_a_region():
    cloth = _square(XY, 0.3, 0.6, 0.3, 0.6)
    speck = _square(XY, 0.8, 0.85, 0.1, 0.15)  # 5 cm: holds no disc of 6 cm radius
    p0 = np.where(cloth, 0.4, np.where(speck, 0.9, 0.01))
    grown = zero_border_points(XY, p0, region=0.3, speck=0.06, border=0.03)
    assert grown[cloth].all() and not grown[speck].any()
    out = np.maximum(np.maximum(0.3 - XY, XY - 0.6), 0.0)
    d = np.hypot(out[:, 0], out[:, 1])  # distance to the cloth
    assert grown[(d > 0) & (d <= 0.025)].all()  # the ring within the border
    assert not grown[d > 0.04].any()  # and nothing farther than the border (plus a cell)
    assert not zero_border_points(XY, p0, region=0.5, speck=0.06, border=0.03)[cloth].any()  # 0.4 < region


def test_a_region_at_the_edge_of_what_was_seen_is_not_eroded_there():
    """A cloth cut by the edge of the view (no points beyond x = 0.5): unseen ground is not
    evidence against it, so its strip along the edge stays a region."""
    seen = XY[:, 0] < 0.5
    xy = XY[seen]
    cloth = _square(xy, 0.42, 0.5, 0.2, 0.6)  # 8 cm wide at the edge: holds no 6 cm disc of seen cloth
    grown = zero_border_points(xy, np.where(cloth, 0.8, 0.0), region=0.3, speck=0.06, border=0.03)
    assert grown[cloth].all()


def test_nothing_is_grown_without_a_region():
    assert not zero_border_points(XY, np.full(len(XY), 0.29), 0.3, 0.06, 0.03).any()
    assert not zero_border_points(np.zeros((0, 2)), np.zeros(0), 0.3, 0.06, 0.03).any()
    with pytest.raises(ValueError):
        zero_border_points(XY, np.zeros(3), 0.3, 0.06, 0.03)


def _soft_cloth(xy):
    """Ceramic with a 30 cm cloth the segmentation reads soft (cloth 0.35, ceramic 0.65)."""
    rows = np.zeros((len(xy), K))
    rows[:, CERAMIC] = 1.0
    on = _square(xy, 0.6, 0.9, 0.2, 0.8)
    rows[on, CERAMIC], rows[on, CLOTH] = 0.65, 0.35
    return rows


def test_a_corner_on_a_soft_cloth_passes_the_mixture_and_the_border_vetoes_it():
    cloud = floor_cloud(_soft_cloth)
    corner = 0.6 - SOLE_L / 2 + 0.015  # the toe 1.5 cm onto the cloth: with the friction margin 11 % of the sole
    without = Terrain(cloud).evaluate_foot(corner, 0.5, 0.0, SOLE_L, SOLE_W)
    bordered = Terrain(cloud, TerrainParams(zero_border=0.03))
    assert without.friction > 0.5  # 0.35 of 11 % is under 1 - η: the mixture lets it through
    assert bordered.evaluate_foot(corner, 0.5, 0.0, SOLE_L, SOLE_W).friction == 0.0
    near = 0.6 - SOLE_L / 2 - 0.02  # toe 2 cm short of the cloth: inside the border (with the friction margin)
    assert bordered.evaluate_foot(near, 0.5, 0.0, SOLE_L, SOLE_W).friction == 0.0
    away = 0.6 - SOLE_L / 2 - 0.08  # 8 cm short: as without the rule
    assert (bordered.evaluate_foot(away, 0.5, 0.0, SOLE_L, SOLE_W).friction
            == Terrain(cloud).evaluate_foot(away, 0.5, 0.0, SOLE_L, SOLE_W).friction > 0.5)


def test_scattered_noise_is_no_region():
    """Every 7th point read as paper at 0.5: no region holds a 6 cm disc, so no sole is vetoed."""
    def rows(xy):
        r = np.zeros((len(xy), K))
        r[:, CERAMIC] = 1.0
        r[::7, CERAMIC], r[::7, PAPER] = 0.5, 0.5
        return r
    cloud = floor_cloud(rows)
    plain, bordered = Terrain(cloud), Terrain(cloud, TerrainParams(zero_border=0.03))
    for x in (0.3, 0.5, 0.7):
        assert (bordered.evaluate_foot(x, 0.5, 0.0, SOLE_L, SOLE_W).friction
                == plain.evaluate_foot(x, 0.5, 0.0, SOLE_L, SOLE_W).friction)
    assert not bordered.decisive_points(0.0).any()


@settings(max_examples=20, deadline=None)
@given(x=st.floats(0.2, 0.8), y=st.floats(0.2, 0.8), yaw=st.floats(-3.1, 3.1))
def test_the_bounds_the_heuristics_read_hold_with_the_border(x, y, yaw):
    """mixture_friction_upper stays above what any sole there reads, and its zero where every sole
    reads zero; decisive points zero every sole over them."""
    terrain = Terrain(floor_cloud(_soft_cloth), TerrainParams(zero_border=0.03))
    reach = float(np.hypot(SOLE_L / 2, SOLE_W / 2))
    upper, _ = terrain.mixture_friction_upper(np.array([[x, y]]), SOLE_W / 2, reach)
    f = terrain.evaluate_foot(x, y, yaw, SOLE_L, SOLE_W).friction
    assert f <= upper[0] + 1e-9
    decisive = terrain.decisive_points(0.0)
    c, s = np.cos(yaw), np.sin(yaw)
    d = terrain.points[:, :2] - (x, y)
    under = (np.abs(c * d[:, 0] + s * d[:, 1]) <= SOLE_L / 2) & (np.abs(-s * d[:, 0] + c * d[:, 1]) <= SOLE_W / 2)
    if (decisive & under).any():
        assert f == 0.0


def test_parameters_are_checked_and_segmentation_turns_the_border_on():
    with pytest.raises(TerrainError, match="zero_border"):
        TerrainParams(zero_border=-0.01)
    with pytest.raises(TerrainError, match="zero_veto"):
        TerrainParams(zero_border=0.03, zero_veto=1.5)
    with pytest.raises(TerrainError, match="zero_region"):
        TerrainParams(zero_region=0.0)
    config = load_planner_config()
    assert config.terrain.zero_border == 0.0  # ground truth's labels are sharp: off by default
    assert for_segmentation(config).terrain.zero_border == SEGMENTATION_ZERO_BORDER
    own = replace(config, terrain=replace(config.terrain, zero_border=0.05))
    assert for_segmentation(own).terrain.zero_border == 0.05


def test_bringup_turns_the_border_on_with_segnet_only():
    from friction_walk.paths import PACKAGE_ROOT
    import xml.etree.ElementTree as ET

    args = {a.get("name"): a for a in ET.parse(PACKAGE_ROOT / "launch_scripts" / "bringup.launch").getroot()
            .findall("arg")}
    default = args["zero_border"].get("default")
    assert default == f"$(eval '{SEGMENTATION_ZERO_BORDER}' if perception == 'segnet' else '')"


def test_a_sole_that_stands_next_to_a_cloth_is_not_vetoed_by_its_border():
    """The border keeps steps off a soft cloth, but a start sole 2 cm from it already holds the
    robot (StanceGraph.stands_on): it reads its own ground, so the robot walks around the cloth
    instead of being refused where it stands; without the rule the plan crosses the cloth's edge."""
    from friction_walk.model.dimensions import sole_size
    from friction_walk.perception.friction import pixel_friction
    from friction_walk.planning.ground_truth import ground_truth_cloud
    from friction_walk.planning.scenario_planning import default_oracle, plan_on_cloud
    from friction_walk.planning.sole_polygon import zero_friction_share
    from friction_walk.scenario import FootPose, parse_scenario

    config = load_planner_config()
    length, _ = sole_size()
    x0 = length / 2 + 0.02  # the cloth begins 2 cm beyond the right toe
    data = {"name": "soft_cloth", "floor": [{"material": "ceramic", "x": [-0.5, 1.5], "y": [-0.6, 0.6]}],
            "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
            "goal": {"left": [1.0, 0.1, 0.0], "right": [1.0, -0.1, 0.0]}}
    scenario = parse_scenario(data)
    cloud = ground_truth_cloud(scenario, config.cloud_spacing, config.eta)
    on = _square(cloud.xyz[:, :2].astype(np.float64), x0, 0.5, -0.45, -0.02)
    probs = cloud.probabilities.copy()
    probs[on, CERAMIC], probs[on, CLOTH] = 0.65, 0.35  # read soft, as SegNet reads a cloth
    fr = pixel_friction(probs[on].astype(np.float64), config.eta)
    mean, q = cloud.friction_mean.copy(), cloud.friction_quantile.copy()
    mean[on], q[on] = fr.mean, fr.quantile
    cloud = replace(cloud, probabilities=probs, friction_mean=mean, friction_quantile=q)
    truth = parse_scenario({**data, "floor": data["floor"] + [{"material": "cloth", "x": [x0, 0.5],
                                                                 "y": [-0.45, -0.02]}]})
    oracle = default_oracle(config=config)

    def on_cloth(plan) -> int:
        return sum(zero_friction_share(truth, FootPose(f.x, f.y, f.yaw), sole_size()) > 0.0
                   for _, f in plan.footsteps())
    plan = plan_on_cloud(cloud, scenario, config=for_segmentation(config), oracle=oracle).plan
    assert plan.plan_found, plan.reason
    assert on_cloth(plan) == 0
    assert on_cloth(plan_on_cloud(cloud, scenario, config=config, oracle=oracle).plan) > 0
