"""The stance graph's landing placements (one compiled call per expansion: reach, clearance, lazy
terrain evaluation with kept range searches) against the plain per-placement tests."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from friction_walk.cloud import FrictionCloud
from friction_walk.planning.config import load_planner_config
from friction_walk.planning.scenario_planning import default_oracle
from friction_walk.planning.stance_graph import Placement, StanceGraph
from friction_walk.planning.terrain import Terrain

CONFIG = load_planner_config()
SOLE = (0.24, 0.13)


@pytest.fixture(scope="module")
def oracle():
    return default_oracle(config=CONFIG)


def _bumpy_terrain(seed: int) -> Terrain:
    """1.2 m × 1 m at 1 cm, gentle bumps, random friction, a hole and a 6 cm ledge."""
    rng = np.random.default_rng(seed)
    g = np.arange(0.0, 1.2, 0.01) + 0.005
    xs, ys = np.meshgrid(g, g[:100])
    z = 0.01 * np.sin(9.0 * xs) * np.cos(7.0 * ys) + np.where(xs > 0.9, 0.06, 0.0)
    xyz = np.stack([xs, ys, z], -1).astype(np.float32)
    xyz[np.hypot(xs - 0.5, ys - 0.3) < 0.08] = np.nan
    q = rng.uniform(0.0, 1.0, xs.shape).astype(np.float32)
    return Terrain(FrictionCloud(xyz, np.zeros((*xs.shape, 3), np.uint8), np.zeros(xs.shape, np.uint8), q, q),
                   CONFIG.terrain)


def _swing_box_free(graph: StanceGraph, k: int) -> bool:
    """The swing foot's box over placement k (the sole grown by the clearance, from obstacle_height to
    swing_height over the sole), one box test."""
    p, clear = graph.params, graph.params.foot_clearance
    h = graph.height(k)
    return graph._boxes.free(graph.px[k], graph.py[k], graph.pyaw[k], graph.sole[0] + 2 * clear,
                             graph.sole[1] + 2 * clear, h + p.obstacle_height, h + p.swing_height)


def _expected_landing(graph: StanceGraph, terrain: Terrain, stance: int, side: str) -> list[int]:
    """Every key tested one at a time: in the reach region and clear of the stance sole
    (``_step_ok``), supported by the terrain (``sole_arrays`` at the key's pose), and its swing box
    free of obstacles (the ledge)."""
    keys = np.arange(len(graph.px))
    keys = keys[graph._step_ok(stance, keys, side)]
    out = []
    for k in keys.tolist():
        e = terrain.sole_arrays(graph.px[k], graph.py[k], [graph.pyaw[k]], *SOLE,
                                friction_margin=CONFIG.stance.friction_margin)
        if terrain.valid_mask(e)[0] and graph.contact_ok(k) and _swing_box_free(graph, k):
            out.append(k)
    return out


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), small_pool=st.booleans())
def test_landing_keys_equal_the_per_placement_tests(oracle, seed, small_pool):
    terrain = _bumpy_terrain(seed)
    rng = np.random.default_rng(seed)
    extra = [Placement(float(rng.uniform(0.2, 1.0)), float(rng.uniform(0.2, 0.8)), float(rng.uniform(-1, 1)))
             for _ in range(3)]
    graph = StanceGraph(terrain, oracle, CONFIG.stance, SOLE, extra)
    if small_pool:  # range searches that do not fit are redone, never kept in part
        graph._search_pool = np.empty(1000, np.int64)
    stances = [*rng.choice(graph.n_grid, 4, replace=False).tolist(), graph.extra_keys[0]]
    for stance in stances:
        for side in ("l", "r"):
            got = graph.placements_for(stance, side).tolist()
            assert sorted(got) == _expected_landing(graph, terrain, stance, side)
    evaluated = np.flatnonzero(graph._valid >= 0)
    assert evaluated.size > 0
    for k in rng.choice(evaluated, min(40, evaluated.size), replace=False).tolist():
        e = terrain.sole_arrays(graph.px[k], graph.py[k], [graph.pyaw[k]], *SOLE,
                                friction_margin=CONFIG.stance.friction_margin)
        # the same compiled evaluation, here inlined into the graph's kernel: heights agree to rounding
        assert graph.true_friction(k) == (e.friction[0] if math.isfinite(e.friction[0]) else 0.0)
        assert graph.height(k) == pytest.approx(e.height[0] if math.isfinite(e.height[0]) else 0.0, abs=1e-12)
        assert graph.contact_ok(k) == bool(terrain.valid_mask(e)[0])
        reason = terrain.reject(int(e.count[0]), bool(e.fit[0]), float(e.support[0]), float(e.slope[0]),
                                float(e.roughness[0]))
        assert graph.reason(k) == reason  # (its figures are rounded to a tenth of a cm or a degree)
