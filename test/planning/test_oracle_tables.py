"""The oracle tables: filled from real whole-body pipeline runs, stored safely, and answered
exactly as the chance-constrained minimum over the tabulated timings (paper eq. 2-3)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from friction_walk.planning.footsteps import FootPlacement, FootstepPlan, PlannedStance
from friction_walk.paths import SCENARIO_DIR as SCENARIOS
from friction_walk.planning.config import PlannerConfig, load_planner_config
from friction_walk.planning.oracle_plot import plot_oracle_tables
from friction_walk.batch.oracle_build import build_tables
from friction_walk.planning.oracle_samples import SAMPLED_STANCE, compose, inverse, sample_plan
from friction_walk.planning.oracle_tables import (FORMAT_VERSION, LIFT, PLACE, OracleGrid, OracleTableError,
                                                  OracleTables, TableOracle, swing_conservative_rcof)
from friction_walk.planning.scenario_planning import default_oracle, plan_scenario
from friction_walk.scenario import load_scenario
from friction_walk.wholebody.pipeline import WholeBodyPlanner
from friction_walk.wholebody.schedule import build_schedule

TINY = OracleGrid((-0.06, 0.06), (-0.2,), (0.0,), (0.5, 1.0))


@pytest.fixture(scope="module")
def built():
    """Tables of 2 poses x 4 timing pairs x 2 kinds, each entry one run of the whole pipeline."""
    return build_tables(TINY, workers=1, progress=False)


def test_every_entry_is_what_the_pipeline_made_of_its_sample(built):
    assert built.meta["runs"] == 16 and built.meta["failures"] == {}
    assert np.all(np.isfinite(built.cost)) and np.all(built.cost > 0) and np.all(built.rcof > 0)
    # one entry again, straight through the pipeline: the same window of the same trajectory
    planner = WholeBodyPlanner()
    pose, pair = TINY.poses[1], TINY.timing_pairs[2]
    result = planner.plan(sample_plan(LIFT, tuple(pose), tuple(pair), built.meta["fill_timing"]))
    cost, rcof = result.stance_window(SAMPLED_STANCE[LIFT])
    assert built.cost[LIFT, 1, 0, 0, 2] == pytest.approx(cost, rel=1e-6)
    assert built.rcof[LIFT, 1, 0, 0, 2] == pytest.approx(rcof, rel=1e-6)


def test_worker_processes_fill_the_same_tables(built):
    grid = OracleGrid((TINY.x[1],), TINY.y, TINY.yaw, (TINY.timings[0],))
    parallel = build_tables(grid, tuple(built.meta["fill_timing"]), workers=2, progress=False)  # spawned processes
    for kind in (LIFT, PLACE):
        assert parallel.cost[kind, 0, 0, 0, 0] == pytest.approx(built.cost[kind, 1, 0, 0, 0], rel=1e-9)
        assert parallel.rcof[kind, 0, 0, 0, 0] == pytest.approx(built.rcof[kind, 1, 0, 0, 0], rel=1e-9)


def test_slower_transitions_cost_more_and_need_less_friction(built):
    pairs = TINY.timing_pairs
    fast, slow = int(np.argmin(pairs.sum(1))), int(np.argmax(pairs.sum(1)))
    for kind in (LIFT, PLACE):
        c, r = built.cost[kind].reshape(-1, len(pairs)), built.rcof[kind].reshape(-1, len(pairs))
        assert np.all(c[:, slow] > c[:, fast])
        assert np.all(r[:, slow] < r[:, fast])


def test_the_tables_picture_is_drawn(built, tmp_path):
    from PIL import Image

    path = plot_oracle_tables(built, tmp_path / "oracle.png")
    img = np.asarray(Image.open(path).convert("L"), dtype=float)
    assert img.shape[0] > 300 and img.std() > 10  # drawn, not blank


def test_sample_walks_alternate_the_feet_around_the_sampled_stance():
    rel = (0.08, -0.22, 0.2)
    for kind in (LIFT, PLACE):
        plan = sample_plan(kind, rel, (0.5, 0.6), (0.8, 0.8))
        build_schedule(plan)  # a valid plan for the optimizer
        sampled = plan.stances[SAMPLED_STANCE[kind]]
        assert sampled.timing == (0.5, 0.6)
        ds = plan.stances[2]
        assert ds.double_support and (ds.right.x, ds.right.y, ds.right.yaw) == pytest.approx(compose((0, 0, 0), rel))
        sides = [tuple(s.contacts()) for s in plan.stances]
        assert sides[1] != sides[3]  # single supports on alternate feet
    assert compose(rel, inverse(rel)) == pytest.approx((0.0, 0.0, 0.0))


def test_the_pipeline_is_left_right_symmetric_so_right_stances_read_the_mirror_image():
    # the tables hold left stance soles only; a right one reads (x, -y, -yaw): check that premise
    plan = sample_plan(PLACE, (0.06, -0.24, 0.25), (0.5, 0.6), (0.8, 0.8))

    def mirrored(f):
        return None if f is None else FootPlacement(f.x, -f.y, -f.yaw)
    mirror = FootstepPlan(True, tuple(PlannedStance(mirrored(s.right), mirrored(s.left), s.timing)
                                      for s in plan.stances))
    planner = WholeBodyPlanner()
    k = SAMPLED_STANCE[PLACE]
    (c1, r1), (c2, r2) = planner.plan(plan).stance_window(k), planner.plan(mirror).stance_window(k)
    assert c2 == pytest.approx(c1, rel=1e-6) and r2 == pytest.approx(r1, rel=1e-6)  # equal to ~1e-10 here


def test_tables_round_trip_and_bad_files_get_one_line_errors(built, tmp_path):
    path = built.save(tmp_path / "t.npz")
    back = OracleTables.load(path)
    assert back.grid == built.grid and np.array_equal(back.cost, built.cost) and back.meta == built.meta
    with pytest.raises(OracleTableError, match="build-oracle"):
        OracleTables.load(tmp_path / "missing.npz")
    old = dict(np.load(path))
    old["format_version"] = np.array(FORMAT_VERSION + 1)
    np.savez(tmp_path / "old.npz", **old)
    with pytest.raises(OracleTableError, match="format"):
        OracleTables.load(tmp_path / "old.npz")
    pickled = dict(old, format_version=np.array(FORMAT_VERSION), meta=np.array([{"a": 1}], dtype=object))
    np.savez(tmp_path / "pickled.npz", **pickled)
    with pytest.raises(OracleTableError, match="not a readable"):
        OracleTables.load(tmp_path / "pickled.npz")  # object arrays need pickles: refused
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(OracleTableError):
        OracleTables.load(tmp_path / "junk.npz")
    (tmp_path / "cut.npz").write_bytes(path.read_bytes()[:2000])  # a download or copy cut short
    with pytest.raises(OracleTableError):
        OracleTables.load(tmp_path / "cut.npz")
    with pytest.raises(OracleTableError, match="shape"):
        OracleTables(built.grid, built.cost[:, :1], built.rcof)


# -- answering from tables: synthetic tables, so that every branch is exercised -----------------
GRID = OracleGrid((-0.12, 0.0, 0.12), (-0.3, -0.24, -0.18), (-0.25, 0.0, 0.25), (0.5, 0.8, 1.2))


def synthetic(seed: int, holes: bool = False) -> OracleTables:
    """Costs growing with the timing sum, RCOF shrinking with it, random per pose."""
    rng = np.random.default_rng(seed)
    pairs = GRID.timing_pairs
    shape = (2, 3, 3, 3, len(pairs))
    cost = rng.uniform(3e3, 6e3, shape[:4])[..., None] * pairs.sum(1) + rng.uniform(0, 500, shape)
    rcof = rng.uniform(0.02, 0.3, shape[:4])[..., None] / pairs.max(1) + rng.uniform(0, 0.05, shape)
    if holes:
        cost[rng.random(shape) < 0.1] = math.inf
    return OracleTables(GRID, cost, rcof)


def brute(tables: OracleTables, kind: int, idx: tuple[int, int, int], friction: float):
    c, r = tables.cost[(kind, *idx)], tables.rcof[(kind, *idx)]
    ok = np.flatnonzero((r <= friction) & np.isfinite(c))
    if not len(ok) or not friction > 0:
        return None
    t = ok[np.argmin(c[ok])]
    return c[t], tuple(tables.grid.timing_pairs[t]), r[t]


def world(stance, rel):
    return compose(stance, rel)


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 1000), st.integers(0, 2), st.integers(0, 2), st.integers(0, 2), st.floats(0.0, 0.5),
       st.sampled_from([LIFT, PLACE]), st.booleans())
def test_on_grid_answers_are_the_cheapest_timing_that_fits(seed, i, j, k, friction, kind, stance_left):
    tables = synthetic(seed, holes=True)
    oracle = TableOracle(tables)
    stance = (0.3, -0.2, 0.7)
    rel = (GRID.x[i], GRID.y[j], GRID.yaw[k])
    if not stance_left:  # the mirror image: the left sole moving, relative to a right stance sole
        rel = (rel[0], -rel[1], -rel[2])
    moving = world(stance, rel)
    if kind == LIFT:
        args = (stance, moving, stance, None) if stance_left else (moving, stance, None, stance)
    else:
        args = (stance, None, stance, moving) if stance_left else (None, stance, moving, stance)
    got = oracle.transition(*args, friction)
    want = brute(tables, kind, (i, j, k), friction)
    if want is None:
        assert got is None
    else:
        assert got is not None and got.cost == pytest.approx(want[0], rel=1e-9)
        assert got.timing == want[1] and got.rcof == pytest.approx(want[2]) and got.rcof <= friction


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 1000), st.floats(-0.2, 0.2), st.floats(-0.35, -0.15), st.floats(-0.3, 0.3), st.floats(0.01, 0.5))
def test_between_grid_points_the_constraint_holds_at_every_corner(seed, x, y, yaw, friction):
    tables = synthetic(seed)
    oracle = TableOracle(tables)
    got = oracle.transition((0.0, 0.0, 0.0), None, (0.0, 0.0, 0.0), (x, y, yaw), friction)
    cx = np.clip(x, GRID.x[0], GRID.x[-1])
    cy = np.clip(y, GRID.y[0], GRID.y[-1])
    ca = np.clip(yaw, GRID.yaw[0], GRID.yaw[-1])

    def corners(axis, v):  # the grid points whose interpolation weight is not negligible (> 1e-12)
        i = min(max(int(np.searchsorted(axis, v, side="right")) - 1, 0), len(axis) - 2)
        w = (v - axis[i]) / (axis[i + 1] - axis[i])
        return {n for n, weight in ((i, 1.0 - w), (i + 1, w)) if weight > 1e-12}
    idx = [(a, b, c) for a in corners(GRID.x, cx) for b in corners(GRID.y, cy) for c in corners(GRID.yaw, ca)]
    feasible_everywhere = [t for t in range(len(GRID.timing_pairs))
                           if all(tables.rcof[(PLACE, *n, t)] <= friction for n in idx)]
    if not feasible_everywhere:
        assert got is None
        return
    t = list(map(tuple, GRID.timing_pairs)).index(got.timing)
    assert t in feasible_everywhere and got.rcof <= friction
    lo = min(tables.cost[(PLACE, *n, t)] for n in idx)
    hi = max(tables.cost[(PLACE, *n, t)] for n in idx)
    assert lo - 1e-6 <= got.cost <= hi + 1e-6


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 1000), st.sampled_from(["l", "r"]))
def test_vectorized_steps_equal_single_transitions_and_the_heuristic_stays_below(seed, stance_side):
    tables = synthetic(seed, holes=True)
    oracle = TableOracle(tables)
    rng = np.random.default_rng(seed)
    stance = (float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(-math.pi, math.pi)))
    sign = -1.0 if stance_side == "l" else 1.0
    rels = np.column_stack([rng.uniform(-0.15, 0.15, 30), sign * rng.uniform(0.16, 0.32, 30),
                            rng.uniform(-0.3, 0.3, 30)])
    new = np.array([world(stance, tuple(r)) for r in rels])
    friction = rng.uniform(0.0, 0.4, 30)
    place, lift = oracle.step_costs(stance, stance_side, new, friction)
    assert np.array_equal(place, oracle.placement_costs(stance, stance_side, new, friction))
    min_lift, min_place = oracle.min_step_costs(None)
    for row, q, p, li in zip(new, friction, place, lift):
        row = tuple(row)
        single = (stance, None) if stance_side == "l" else (None, stance)
        both = (stance, row) if stance_side == "l" else (row, stance)
        tc = oracle.transition(*single, *both, float(q))
        assert (tc is None and math.isinf(p)) or (tc is not None and tc.cost == pytest.approx(p, rel=1e-12))
        if math.isinf(p):
            assert math.isinf(li)
            continue
        on_new = oracle.lift_costs(*both, float(q))[1 if stance_side == "l" else 0]
        assert li == pytest.approx(on_new, rel=1e-12) or (math.isinf(li) and math.isinf(on_new))
        assert p >= min_place and li >= min_lift


def test_zero_friction_is_infeasible_and_a_held_stance_takes_the_fastest_timing():
    oracle = TableOracle(synthetic(1))
    left, right = (0.0, 0.12, 0.0), (0.0, -0.12, 0.0)
    assert oracle.transition(left, right, left, None, 0.0) is None
    assert math.isinf(oracle.placement_costs(left, "l", np.array([right]), np.array([0.0]))[0])
    held = oracle.transition(left, right, left, right, 1.0)
    assert held is not None and held.timing == (0.5, 0.5)
    assert oracle.transition(left, right, left, right, 1e-4) is None  # even standing needs some friction


# -- the shipped tables ---------------------------------------------------------------------------
def test_shipped_tables_come_from_the_configured_grid_and_the_pipeline_reproduces_them():
    config = load_planner_config()
    tables = OracleTables.load(config.oracle_tables)
    assert tables.grid == config.oracle_grid, "config/planner.yaml's oracle.grid changed: run build-oracle"
    assert PlannerConfig().oracle_grid == config.oracle_grid  # the code's default is the file's
    # the pipeline failed only at the grid's longest steps, 0.2 m (the legs' reach, at some timings
    # and sideways offsets); every shorter step at every timing has its entry
    fails = ~np.isfinite(tables.cost)
    assert set(tables.meta["failures"]) <= {"raised"} and fails.mean() < 0.05
    assert not fails[:, 1:-1].any() and np.array_equal(fails, ~np.isfinite(tables.rcof))
    planner = WholeBodyPlanner()
    rng = np.random.default_rng(0)
    for kind in (LIFT, PLACE):  # one random entry of each kind, run again
        pose, pair = int(rng.integers(len(tables.grid.poses))), int(rng.integers(len(tables.grid.timing_pairs)))
        plan = sample_plan(kind, tuple(tables.grid.poses[pose]), tuple(tables.grid.timing_pairs[pair]),
                           tuple(tables.meta["fill_timing"]))
        cost, rcof = planner.plan(plan).stance_window(SAMPLED_STANCE[kind])
        idx = (kind, *np.unravel_index(pose, tables.cost.shape[1:4]), pair)
        assert tables.cost[idx] == pytest.approx(cost, rel=1e-3) and tables.rcof[idx] == pytest.approx(rcof, rel=1e-2)


def test_plans_on_the_tables_carry_their_timings_and_their_friction_floor():
    # (test_planner.py plans the lab scenarios on the default oracle, the tables: around the cloth)
    config = replace(load_planner_config(), oracle_kind="tables")
    scenario = load_scenario(SCENARIOS / "lab_cloth.yaml")
    oracle = default_oracle(config=config)
    assert isinstance(oracle, TableOracle)
    assert 0 < oracle.friction_floor() < oracle.rcof_margin * oracle.tables.rcof[np.isfinite(oracle.tables.rcof)].min() + 1e-12
    assert oracle.transition((0, 0.1, 0), (0, -0.1, 0), (0, 0.1, 0), None, oracle.friction_floor()) is None
    plan = plan_scenario(scenario, config=config, oracle=oracle).plan
    assert plan.plan_found and plan.epsilon == 1.0, plan.reason
    pairs = set(map(tuple, oracle.tables.grid.timing_pairs))
    assert all(stance.timing in pairs for stance in plan.stances)


def test_on_the_shipped_tables_less_friction_needs_slower_steps_that_cost_more():
    oracle = default_oracle(config=replace(load_planner_config(), oracle_kind="tables"))
    left, right = (0.0, 0.1, 0.0), (0.0, -0.1, 0.0)
    fastest = oracle.tables.grid.timings[0]
    fast = oracle.transition(left, right, left, None, 2.0)
    assert fast is not None and fast.timing == (fastest, fastest)
    slow = oracle.transition(left, right, left, None, 0.99 * fast.rcof)  # just too little for the fastest
    assert slow is not None and sum(slow.timing) > sum(fast.timing) and slow.cost > fast.cost
    assert slow.rcof <= 0.99 * fast.rcof


def test_a_placement_needs_the_friction_of_the_longest_swing_that_can_end_there():
    """A single support does not know where its swing began: each placement takes the largest
    f_RCOF of the steady samples whose swing travel (2x) and turn (2 yaw) a swing lifting off in the
    given ranges can have; lifts are left as they are, and nothing gets lower."""
    x = (-0.2, -0.1, 0.0, 0.1, 0.2)
    grid = OracleGrid(x, (-0.2,), (-0.2, 0.0, 0.2), (0.5,))
    rcof = np.zeros((2, 5, 1, 3, 1))
    rcof[:, :, 0, :, 0] = 0.1 + np.abs(np.array(x))[:, None] + 0.5 * np.abs(np.array([-0.2, 0.0, 0.2]))[None]
    tables = OracleTables(grid, np.ones_like(rcof), rcof)
    out = swing_conservative_rcof(tables, (-0.2, 0.08))
    np.testing.assert_array_equal(out[LIFT], rcof[LIFT])
    assert np.all(out >= rcof)
    # a closing step at x = 0 can follow a 0.2 m step (lift-off at -0.2): the travel of a 0.1 m steady step
    assert out[PLACE, 2, 0, 1, 0] == pytest.approx(rcof[PLACE, 3, 0, 1, 0])
    # at 0.2 m the longest swing is the steady one: unchanged
    assert out[PLACE, 4, 0, 1, 0] == pytest.approx(rcof[PLACE, 4, 0, 1, 0])
    # x = 0.1: travel up to 0.3 m, the steady 0.15 m step, read between the 0.1 and 0.2 samples
    assert out[PLACE, 3, 0, 1, 0] == pytest.approx(0.5 * (rcof[PLACE, 3, 0, 1, 0] + rcof[PLACE, 4, 0, 1, 0]))
    # with lift-off yaws in (-0.2, 0.2), a straight placement may end a turn of 0.2 rad
    turned = swing_conservative_rcof(tables, (-0.2, 0.08), (-0.2, 0.2))
    assert turned[PLACE, 2, 0, 1, 0] == pytest.approx(out[PLACE, 2, 0, 1, 0] + 0.5 * 0.1)
    # an infinite sample in range makes the placement infinite (the pipeline could not do that swing)
    holes = rcof.copy()
    holes[PLACE, 3, 0, 1, 0] = math.inf
    assert math.isinf(swing_conservative_rcof(OracleTables(grid, np.ones_like(rcof), holes), (-0.2, 0.08))[PLACE, 2, 0, 1, 0])
    with pytest.raises(OracleTableError, match="swing_from must be"):
        swing_conservative_rcof(tables, (0.1, -0.1))


def test_the_margin_scales_what_is_held_to_q():
    tables = synthetic(5)
    plain, strict = TableOracle(tables), TableOracle(tables, rcof_margin=1.5)
    np.testing.assert_allclose(strict.effective_rcof, 1.5 * tables.rcof)
    assert strict.friction_floor() == pytest.approx(1.5 * plain.friction_floor())
    left, right = (0.0, 0.12, 0.0), (0.0, -0.12, 0.0)
    fastest = plain.transition(left, right, left, None, 10.0)
    q = 1.2 * fastest.rcof  # the fastest timing fits plainly, not with the margin
    a, b = plain.transition(left, right, left, None, q), strict.transition(left, right, left, None, q)
    assert a.timing == fastest.timing and b is not None and b.rcof <= q
    assert sum(b.timing) > sum(a.timing) and b.cost > a.cost
    with pytest.raises(OracleTableError, match="rcof_margin"):
        TableOracle(tables, rcof_margin=0.9)
