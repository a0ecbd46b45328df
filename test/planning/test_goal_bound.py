"""The footstep planner's heuristics (planning/goal_bound.py, stance_bound.py, movement_bound.py):
the per-movement costs never exceed the oracle's, the per-sole Dijkstra is a plain Dijkstra, and the
heuristic the planner searches with never exceeds the true cost to go, computed by an exhaustive
backward Dijkstra over the whole stance graph of small random terrains."""

from __future__ import annotations

import heapq
import math
from dataclasses import replace

import numpy as np
import pytest

from friction_walk.materials import load_materials
from friction_walk.perception.friction import pixel_friction
from friction_walk.planning.config import load_planner_config
from friction_walk.planning.goal_bound import cost_to_go
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.movement_bound import constant_bound, movement_bound
from friction_walk.planning.oracle_tables import LIFT, PLACE
from friction_walk.planning.planner import max_swing_travel
from friction_walk.planning.scenario_planning import default_oracle, plan_on_cloud
from friction_walk.planning.stance_bound import StanceBound, centre_rate
from friction_walk.planning.stance_graph import NONE, Placement, StanceGraph
from friction_walk.scenario import parse_scenario

CONFIG = load_planner_config()
REACH = CONFIG.stance.reach


@pytest.fixture(scope="module")
def oracle():
    return default_oracle(config=CONFIG)


def _rotate(a, x, y):
    return math.cos(a) * x - math.sin(a) * y, math.sin(a) * x + math.cos(a) * y


def test_a_movement_never_costs_less_than_its_bound(oracle):
    """Random movements of a right sole B next to a left stance sole A (A placed in the reach region
    of B's previous pose, B put down in A's): lift + place from the oracle ≥ the bound at that travel
    and at the friction levels of lift and placement; a placement ≥ its own bound."""
    bound = movement_bound(oracle, REACH, max_swing_travel(REACH))
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(4000):
        rx, ry, ra = (rng.uniform(*r) for r in (REACH.x, REACH.y, REACH.yaw))  # A in B_prev's frame
        ux, uy = _rotate(-ra, -rx, -ry)  # B_prev in A's frame
        ua = -ra
        vx, vy, va = rng.uniform(*REACH.x), -rng.uniform(*REACH.y), -rng.uniform(*REACH.yaw)  # B in A's frame
        q_lift, q_place = rng.uniform(0.0, 0.12, size=2)
        lift = oracle._query(LIFT, True, (0.0, 0.0, 0.0), np.array([[ux, uy, ua]]), np.array([q_lift]))[0][0]
        place = oracle._query(PLACE, True, (0.0, 0.0, 0.0), np.array([[vx, vy, va]]), np.array([q_place]))[0][0]
        if not (math.isfinite(lift) and math.isfinite(place)):
            continue
        lvl_l, lvl_p = bound.levels(np.array([q_lift, q_place]))
        assert lvl_l >= 0 and lvl_p >= 0  # a feasible entry is above the floor
        travel = math.hypot(vx - ux, vy - uy)
        b = int(travel / bound.travel_step)
        assert lift + place >= bound.movement[b, lvl_l, lvl_p] - 1e-6, (travel, q_lift, q_place)
        assert place >= bound.place[lvl_p] - 1e-6
        checked += 1
    assert checked > 1000
    top = len(bound.thresholds) - 1
    assert bound.movement[0, top, top] == pytest.approx(sum(oracle.min_step_costs(REACH)), rel=0.05)
    far = bound.movement[int(0.35 / bound.travel_step), top, top]  # coupled: a longer swing costs more
    assert far > 1.05 * bound.movement[0, top, top]
    assert np.all(np.diff(bound.movement[:int(0.35 / bound.travel_step), top, top]) >= -1e-9)
    assert np.isinf(bound.movement[-1]).all()  # no movement travels beyond the table


def _folded_steps(oracle, bound, new, q):
    """The oracle's place and lift of right soles ``new`` (tables' frame) put down next to a left
    stance sole at the origin, which are feasible, and the step table's (step, step_place) bound
    of each one's box at the level of ``q``."""
    place, lift = oracle.step_costs((0.0, 0.0, 0.0), "l", new, q)
    ok = np.isfinite(place) & np.isfinite(lift)
    assert ok.sum() > 1000
    x0, y0, a0, dx, dy, da = bound.step_grid
    shape = bound.step.shape
    level = bound.levels(q)
    ix = np.clip(np.floor((new[:, 0] - x0) / dx).astype(int), 0, shape[0] - 1)
    iy = np.clip(np.floor((new[:, 1] - y0) / dy).astype(int), 0, shape[1] - 1)
    ia = np.clip(np.floor((new[:, 2] - a0) / da).astype(int), 0, shape[2] - 1)
    return place, lift, ok, bound.step[ix, iy, ia, level], bound.step_place[ix, iy, ia, level]


def test_a_folded_step_never_costs_less_than_its_box_bound(oracle):
    """Random folded steps (a right sole B put down next to a left stance sole A at the origin, then
    A lifted from that double support): the oracle's place + lift ≥ the step table's bound of B's
    box at the friction's level, and the placement ≥ ``step_place``'s."""
    frictions = tuple(float(v) for v in np.unique(pixel_friction(np.eye(len(load_materials())), 0.95).quantile) if v > 0)
    bound = movement_bound(oracle, REACH, max_swing_travel(REACH), frictions)  # as the planner builds it
    rng = np.random.default_rng(11)
    n = 3000
    new = np.column_stack([rng.uniform(*REACH.x, n), -rng.uniform(*REACH.y, n), -rng.uniform(*REACH.yaw, n)])
    q = np.where(rng.random(n) < 0.5, rng.choice(frictions, n), rng.uniform(0.0, 1.0, n))  # materials' Q, and any
    place, lift, ok, want, want_place = _folded_steps(oracle, bound, new, q)
    assert (place + lift >= want - 1e-6)[ok].all()
    assert (place >= want_place - 1e-6)[np.isfinite(place)].all()
    tight = (place + lift)[ok] / want[ok]
    on_level = np.isin(q[ok], frictions)  # a material's Q is a level of its own: only the boxes' slack
    assert np.median(tight[on_level]) < 1.03 and np.median(tight[~on_level]) < 1.25


def test_a_folded_step_on_the_tables_grid_lines_never_costs_less_than_its_bound_and_is_tight(oracle):
    """The search's steps often lie on the oracle tables' grid lines (a relative yaw of exactly 0,
    lateral offsets on the table's), where the oracle weighs only a face of a cell: random steps with
    each coordinate snapped to a grid line half the time cost no less than the step table's bound,
    and it is tight there (the least of a face's corners left the yaw-0 boxes 10 % under)."""
    frictions = tuple(float(v) for v in np.unique(pixel_friction(np.eye(len(load_materials())), 0.95).quantile) if v > 0)
    bound = movement_bound(oracle, REACH, max_swing_travel(REACH), frictions)
    g = oracle.tables.grid
    rng = np.random.default_rng(12)
    n = 3000
    new = np.column_stack([rng.uniform(*REACH.x, n), -rng.uniform(*REACH.y, n), -rng.uniform(*REACH.yaw, n)])
    ranges = (REACH.x, (-REACH.y[1], -REACH.y[0]), (-REACH.yaw[1], -REACH.yaw[0]))  # the tables' frame
    for axis, (lines, (lo, hi)) in enumerate(zip((g.x, g.y, g.yaw), ranges)):
        lines = np.asarray(lines, dtype=float)
        inside = lines[(lines >= lo) & (lines <= hi)]
        snap = rng.random(n) < 0.5
        new[snap, axis] = rng.choice(inside, snap.sum())
    q = rng.choice(frictions, n)
    place, lift, ok, want, _ = _folded_steps(oracle, bound, new, q)
    bad = np.flatnonzero(ok & (place + lift < want - 1e-6))
    assert not len(bad), [(new[i].round(4).tolist(), q[i], place[i] + lift[i], want[i]) for i in bad[:5]]
    tight = (place + lift)[ok] / want[ok]
    assert np.median(tight) < 1.03 and np.quantile(tight, 0.9) < 1.06, np.quantile(tight, [0.5, 0.9, 0.99])


def test_the_physical_model_gets_its_cheapest_step_everywhere():
    b = constant_bound(3.0, 5.0, 0.3, 0.05)
    assert b.levels(np.array([0.01, 0.05, 0.06, 5.0])).tolist() == [-1, -1, 0, 0]
    assert b.movement[0, 0, 0] == 8.0 and b.movement[int(0.3 / b.travel_step), 0, 0] == 8.0
    assert math.isinf(b.movement[-1, 0, 0]) and b.place.tolist() == [5.0]


def test_cost_to_go_is_a_plain_dijkstra():
    rng = np.random.default_rng(3)
    n = 300
    x, y = rng.uniform(0, 2.0, n), rng.uniform(0, 1.0, n)
    level = rng.integers(-1, 3, n)
    source = np.zeros(n, bool)
    source[:3] = True
    level[:3] = 0
    step, max_travel = 0.01, 0.3
    movement = np.cumsum(rng.uniform(0, 5, (40, 3, 3)), axis=0) + 10.0
    got = cost_to_go(x, y, level, source, max_travel, step, movement)
    want = np.full(n, math.inf)
    want[:3] = 0.0
    heap = [(0.0, i) for i in range(3)]
    while heap:
        d, j = heapq.heappop(heap)
        if d > want[j]:
            continue
        for i in range(n):
            t = math.hypot(x[i] - x[j], y[i] - y[j])
            if i == j or level[i] < 0 or t > max_travel or int(t / step) >= len(movement):
                continue
            nd = d + movement[int(t / step), level[i], level[j]]
            if nd < want[i]:
                want[i] = nd
                heapq.heappush(heap, (nd, i))
    assert np.array_equal(np.isinf(got), np.isinf(want))
    assert np.allclose(got[np.isfinite(want)], want[np.isfinite(want)], rtol=1e-12)
    assert np.isfinite(got).sum() > 100 and np.isinf(got[level < 0]).all()
    # an A* toward a target node, stopped just past it: exact there, a lower bound everywhere, and
    # never below the hop count to the sources' disc at the cheapest movement
    target = int(np.flatnonzero(np.isfinite(want) & (x > 1.5))[0])
    goal = (float(x[:3].mean()), float(y[:3].mean()), float(np.hypot(x[:3] - x[:3].mean(), y[:3] - y[:3].mean()).max()))
    early = cost_to_go(x, y, level, source, max_travel, step, movement, target, 1.03, goal)
    finite = np.isfinite(want)
    assert early[target] == pytest.approx(want[target], rel=1e-12)
    assert (early[finite] <= want[finite] + 1e-9).all() and (early[finite] < want[finite] - 1e-9).any()
    hops = np.maximum(np.ceil((np.hypot(x - goal[0], y - goal[1]) - goal[2]) / max_travel - 1e-9), 0)
    usable = (level >= 0) & ~np.isinf(early)
    assert (early[usable] >= hops[usable] * movement.min() - 1e-9).all()


def _random_scenario(seed: int) -> dict:
    """A 0.85 m × 0.9 m wood floor with a random patch of another material between start and goal,
    for odd seeds a low box beside the walk, and from seed 5 on a tall one beside it instead (the
    trunk box must keep off it: planning/node_heights.py)."""
    rng = np.random.default_rng(seed)
    material = ["grass", "water", "cloth", "ceramic", "carpet"][seed % 5]
    x0, y0 = rng.uniform(0.14, 0.17), rng.uniform(-0.3, 0.05)
    data = {"name": f"random_{seed}",
            "floor": [{"material": "wood", "x": [-0.2, 0.65], "y": [-0.45, 0.45]},
                      {"material": material, "x": [x0, x0 + rng.uniform(0.04, 0.1)],
                       "y": [y0, y0 + rng.uniform(0.05, 0.15)]}],
            "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
            "goal": {"left": [0.45, 0.1, 0.0], "right": [0.45, -0.1, 0.0]}}
    if seed >= 5:
        height = rng.uniform(0.3, 0.5)
        data["obstacles"] = [{"center": [rng.uniform(0.15, 0.3), rng.uniform(-0.33, -0.3), height / 2.0],
                              "size": [rng.uniform(0.1, 0.2), 0.12, height]}]
    elif seed % 2:
        # beside the walk, where right-foot swings pass: the graph keeps their origins (lifted entries)
        data["obstacles"] = [{"center": [rng.uniform(0.1, 0.3), -0.29, 0.05], "size": [0.08, 0.05, 0.1]}]
    return data


def _true_cost_to_go(graph, start, goals):
    """Cost to go of every state reachable from ``start`` that reaches a goal: the folded graph the
    planner searches, enumerated, then a Dijkstra backward from the goal states."""
    edges, frontier, seen = {}, [start], {start}
    while frontier:
        s = frontier.pop()
        edges[s] = list(graph.step_successors(s, goals.masks))
        for t, _ in edges[s]:
            if t not in seen:
                seen.add(t)
                frontier.append(t)
    reverse: dict = {}
    for s, out in edges.items():
        for t, c in out:
            reverse.setdefault(t, []).append((s, c))
    targets = [s for s in seen if goals(s)]
    ctg = {g: 0.0 for g in targets}
    heap = [(0.0, i, g) for i, g in enumerate(targets)]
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
    return ctg


class _Goals:
    """The planner's goal test (each sole within the tolerances of its goal) and its per-side masks."""

    def __init__(self, graph, goal, cfg):
        self.masks = tuple((np.hypot(graph.px - f.x, graph.py - f.y) <= cfg.goal_position_tolerance)
                           & (np.abs((graph.pyaw - f.yaw + math.pi) % (2 * math.pi) - math.pi) <= cfg.goal_yaw_tolerance)
                           for f in (goal.left, goal.right))

    def __call__(self, s):
        return s[0] >= 0 and s[1] >= 0 and bool(self.masks[0][s[0]] and self.masks[1][s[1]])


def _small_scene(oracle, seed: int):
    """A random scene (``_random_scenario``) on a coarse stance graph: the graph, its goal test, and
    a function making its StanceBound with the given keyword arguments."""
    scenario = parse_scenario(_random_scenario(seed))
    cfg = replace(CONFIG, terrain=replace(CONFIG.terrain, voxel_size=0.05), stance=replace(CONFIG.stance, yaw_count=16))
    planner = plan_on_cloud(ground_truth_cloud(scenario, cfg.cloud_spacing, cfg.eta), scenario, config=cfg,
                            oracle=oracle).planner
    extra = [Placement(*f.as_tuple()) for f in (scenario.start.left, scenario.start.right, scenario.goal.left,
                                                scenario.goal.right)]
    graph = StanceGraph(planner.terrain, oracle, cfg.stance, planner.sole, extra)
    goals = _Goals(graph, scenario.goal, cfg)
    per_sole = planner.goal_bound(graph, scenario.start, scenario.goal)

    def stance_bound(**kw) -> StanceBound:
        return StanceBound(graph, np.column_stack([per_sole.x, per_sole.y]), per_sole.level,
                           np.asarray(per_sole.node_of_key, dtype=np.int64), goals.masks, planner.movement_bound,
                           REACH, planner.lift_cost, **kw)
    return graph, goals, stance_bound


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5, 6, 7])
def test_the_search_heuristic_never_exceeds_the_true_cost_to_go(oracle, seed):
    scenario = parse_scenario(_random_scenario(seed))
    cfg = replace(CONFIG, terrain=replace(CONFIG.terrain, voxel_size=0.05), stance=replace(CONFIG.stance, yaw_count=16))
    result = plan_on_cloud(ground_truth_cloud(scenario, cfg.cloud_spacing, cfg.eta), scenario, config=cfg, oracle=oracle)
    planner = result.planner
    extra = [Placement(*f.as_tuple()) for f in (scenario.start.left, scenario.start.right, scenario.goal.left,
                                                scenario.goal.right)]
    graph = StanceGraph(planner.terrain, oracle, cfg.stance, planner.sole, extra)
    start = (graph.extra_keys[0], graph.extra_keys[1])
    goals = _Goals(graph, scenario.goal, cfg)
    ctg = _true_cost_to_go(graph, start, goals)
    h = planner.heuristic(graph, scenario.start, scenario.goal, planner.goal_masks(graph, scenario.goal))
    per_sole = planner.goal_bound(graph, scenario.start, scenario.goal)  # as the search runs it
    whole = planner.goal_bound(graph, scenario.start, scenario.goal, toward_start=False)
    steps = planner._heuristic(*planner._goal_distances(graph, scenario.goal), cfg.goal_position_tolerance,
                               len(graph.px))
    checked = list(ctg)
    assert start in ctg and len(checked) > 100  # the scene can be walked, the check covers many states
    if seed in (1, 3):  # the box splits single supports by where their swing began
        assert any(min(s) < NONE for s in checked)
    if seed >= 5:  # the tall box: keeping the trunk off it raises the bound on some states (admissibly: above)
        xy = np.column_stack([per_sole.x, per_sole.y])
        levels, trunk = planner._obstacle_relaxation(graph, xy, per_sole.level)
        args = (graph, xy)
        rest = (np.asarray(per_sole.node_of_key, dtype=np.int64), goals.masks, planner.movement_bound, REACH,
                planner.lift_cost)
        kept, blind = StanceBound(*args, levels, *rest, trunk=trunk), StanceBound(*args, per_sole.level, *rest)
        assert trunk is not None and (kept.H > blind.H + 1e-6).any()
    over = [s for s in checked if h(s) > ctg[s] + 1e-6]
    assert not over, f"{len(over)} states where h exceeds the cost to go, e.g. {over[0]}: {h(over[0])} > {ctg[over[0]]}"
    # the backward search settled the start, so the search reads the stance bound alone; on the
    # states it settled that is never below the per-sole bound, which could not have raised them
    assert isinstance(h, StanceBound) and h.exact(start)
    settled = [s for s in checked if h.exact(s)]
    assert len(settled) >= 20, len(settled)
    assert all(h(s) >= per_sole(s) - 1e-6 for s in settled)
    assert all(whole(s) >= per_sole(s) - 1e-6 and whole(s) <= ctg[s] + 1e-6 for s in checked)
    # never below eq. (5)'s step count; over the whole map mostly above it
    assert all(per_sole(s) >= steps(s) - 1e-6 for s in checked)
    assert sum(whole(s) > steps(s) + 1e-6 for s in checked) > len(checked) / 2
    assert per_sole(start) == pytest.approx(whole(start), rel=1e-12)  # stopped past the start: exact there
    assert sum(h(s) > per_sole(s) + 1e-6 for s in checked) > len(checked) / 2  # the stance graph's, tighter still
    assert result.plan.plan_found and result.plan.cost == pytest.approx(ctg[start], rel=1e-9)  # ARA*'s optimum


def test_a_backward_search_cut_short_brings_the_per_sole_bound_back(oracle, monkeypatch):
    """Where the backward search stops before it settles the start (``max_settled``: a map too
    large), the search's heuristic is the larger of the stance bound and the per-sole bound:
    admissible, and never below either."""
    import functools

    import friction_walk.planning.planner as planner_module
    monkeypatch.setattr(planner_module, "StanceBound", functools.partial(StanceBound, max_settled=40))
    graph, goals, _ = _small_scene(oracle, 2)
    scenario = parse_scenario(_random_scenario(2))
    cfg = replace(CONFIG, terrain=replace(CONFIG.terrain, voxel_size=0.05), stance=replace(CONFIG.stance, yaw_count=16))
    planner = plan_on_cloud(ground_truth_cloud(scenario, cfg.cloud_spacing, cfg.eta), scenario, config=cfg,
                            oracle=oracle).planner
    start = (graph.extra_keys[0], graph.extra_keys[1])
    ctg = _true_cost_to_go(graph, start, goals)
    h = planner.heuristic(graph, scenario.start, scenario.goal, goals.masks)
    assert not isinstance(h, StanceBound)
    per_sole = planner.goal_bound(graph, scenario.start, scenario.goal)
    cut = StanceBound(graph, np.column_stack([per_sole.x, per_sole.y]), per_sole.level,
                      np.asarray(per_sole.node_of_key, dtype=np.int64), goals.masks, planner.movement_bound, REACH,
                      planner.lift_cost, max_settled=40)
    assert not cut.exact(start)
    assert all(per_sole(s) - 1e-6 <= h(s) <= ctg[s] + 1e-6 and h(s) >= cut(s) - 1e-6 for s in ctg)
    assert sum(h(s) > cut(s) + 1e-6 for s in ctg) > len(ctg) / 2  # the per-sole bound raised most


@pytest.mark.parametrize("stop_factor, max_settled", [(1.0, 10**9), (1.25, 40), (10.0, 10**9)])
def test_a_stance_bound_stopped_early_stays_a_lower_bound(oracle, stop_factor, max_settled):
    """Stopped at the start's cost, or after a few states, the states not settled take the frontier's
    cost: weaker, never above the true cost to go; run to the end it is the tightest."""
    graph, goals, stance_bound = _small_scene(oracle, 3)
    ctg = _true_cost_to_go(graph, (graph.extra_keys[0], graph.extra_keys[1]), goals)
    bound = stance_bound(stop_factor=stop_factor, max_settled=max_settled)
    assert all(bound(s) <= ctg[s] + 1e-6 for s in ctg)
    # tightness where the swing's origin does not matter: the bound knows no swing sweeps
    plain = [s for s in ctg if min(s) >= NONE]
    tight = sum(bound(s) >= 0.9 * ctg[s] for s in plain) / len(plain)
    assert (tight > 0.9) if stop_factor == 10.0 else (tight < 1.0), tight


def test_no_step_moves_the_centre_for_less_than_the_rate(oracle):
    """The backward search's heuristic toward the start is consistent: over random steps in the
    reach region (a right sole placed next to a left stance sole at the origin), the step table's
    bound is never below the rate times how far the centre (each sole moved the offset toward the
    other) moves."""
    bound = movement_bound(oracle, REACH, max_swing_travel(REACH))
    rate, o = centre_rate(bound)
    assert 0.0 < rate and 0.0 < o < 0.2
    x0, y0, a0, dx, dy, da = bound.step_grid
    rng = np.random.default_rng(7)
    n = 20000
    x = rng.uniform(*REACH.x, n)
    y, a = -rng.uniform(*REACH.y, n), -rng.uniform(*REACH.yaw, n)  # the mirror of a left sole's region
    shape = bound.step.shape
    ix = np.clip(np.floor((x - x0) / dx).astype(int), 0, shape[0] - 1)
    iy = np.clip(np.floor((y - y0) / dy).astype(int), 0, shape[1] - 1)
    ia = np.clip(np.floor((a - a0) / da).astype(int), 0, shape[2] - 1)
    cost = bound.step[ix, iy, ia].min(axis=1)
    moved = np.hypot(x - o * np.sin(a), y + o * np.cos(a) + o)
    finite = np.isfinite(cost)
    assert finite.mean() > 0.9
    assert (cost[finite] >= rate * moved[finite]).all()
    assert (cost[finite] / moved[finite]).min() < 1.2 * rate  # and the rate is nearly the least
    # a map whose soles stand at the levels up to ``top`` at most: its steps' rate, higher (slower)
    rates = []
    for top in range(len(bound.thresholds)):
        rate_top, o_top = centre_rate(bound, top)
        rates.append(rate_top)
        cost = bound.step[ix, iy, ia, :top + 1].min(axis=1)
        moved = np.hypot(x - o_top * np.sin(a), y + o_top * np.cos(a) + o_top)
        finite = np.isfinite(cost)
        assert (cost[finite] >= rate_top * moved[finite]).all()
    assert rates[-1] == pytest.approx(rate) and min(r for r in rates if r > 0) >= rate - 1e-9
    assert max(rates) > 1.1 * rate


def test_the_search_toward_the_start_settles_the_same_costs(oracle):
    """Run to the end, the A* toward the start and the plain Dijkstra give every state the same
    cost; stopped at the start's cost, the A* settles the start the same and stays a lower bound."""
    graph, goals, bound = _small_scene(oracle, 2)
    plain, toward = bound(stop_factor=1e9, to_start=False), bound(stop_factor=1e9, to_start=True)
    finite = np.isfinite(plain.H)
    assert finite.sum() > 300
    assert np.array_equal(finite, np.isfinite(toward.H))
    assert np.allclose(plain.H[finite], toward.H[finite], rtol=1e-12)
    early = bound(stop_factor=1.0, to_start=True)
    start = (graph.extra_keys[0], graph.extra_keys[1])
    assert early(start) == pytest.approx(plain(start), rel=1e-12)
    assert (early.H[finite] <= plain.H[finite] + 1e-6).all()
    assert (early.H[finite] < plain.H[finite] - 1e-6).any()  # it did stop early
    # the states it settled are flagged exact and carry the full search's cost; the rest do not
    exact = np.array([bool(early.exact((k, NONE)) if i % 2 == 0 else early.exact((NONE, k)))
                      for i, k in ((i, i // 2) for i in range(len(early.H)))])
    assert exact.any() and not exact.all() and early.exact(start)
    assert np.allclose(early.H[exact], plain.H[exact], rtol=1e-12)
    assert (early.H[finite & ~exact] < plain.H[finite & ~exact] + 1e-6).all()
    assert all(bool(plain.exact((k, NONE))) == bool(np.isfinite(plain.H[2 * k])) for k in range(len(plain.H) // 2))


def test_nodes_taken_as_zero_read_zero_at_every_yaw(oracle):
    """The node test behind both bounds (Terrain.mixture_friction_upper): a node it rules out gives every
    sole centred there friction 0 (the planner's own sole evaluation, all 32 yaws); next to water
    and a box (whose points are of no known material) it rules out a band around them."""
    data = {"name": "edges", "floor": [{"material": "wood", "x": [-0.5, 1.5], "y": [-0.6, 0.6]},
                                       {"material": "water", "x": [0.4, 0.7], "y": [-0.6, 0.0]}],
            "obstacles": [{"center": [1.0, 0.3, 0.1], "size": [0.2, 0.2, 0.2]}],
            "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
            "goal": {"left": [1.2, 0.1, 0.0], "right": [1.2, -0.1, 0.0]}}
    scenario = parse_scenario(data)
    planner = plan_on_cloud(ground_truth_cloud(scenario, CONFIG.cloud_spacing, CONFIG.eta), scenario, config=CONFIG,
                            oracle=oracle).planner
    extra = [Placement(*f.as_tuple()) for f in (scenario.start.left, scenario.start.right, scenario.goal.left,
                                                scenario.goal.right)]
    graph = StanceGraph(planner.terrain, oracle, CONFIG.stance, planner.sole, extra)
    nodes, count, upper = planner._nodes(scenario.start, scenario.goal, graph)
    n_cand = len(graph.terrain.candidates)
    ruled_out = np.flatnonzero((upper[:n_cand] == 0.0) & (count[:n_cand] > 0))
    assert 0.05 * n_cand < len(ruled_out) < 0.5 * n_cand
    yaw_count = CONFIG.stance.yaw_count
    for node in ruled_out[:: max(1, len(ruled_out) // 60)]:
        assert all(graph.friction(int(node) * yaw_count + j) == 0.0 for j in range(yaw_count)), nodes[node]
    material = scenario.material_at(nodes[:n_cand, 0], nodes[:n_cand, 1])
    wood, water = (scenario.material_at(np.array([x]), np.array([y]))[0] for x, y in ((0.0, 0.3), (0.55, -0.3)))
    on_water = np.flatnonzero(material == water)
    assert len(on_water) and np.isin(on_water, ruled_out).all()  # all of the water
    assert (material[ruled_out] == wood).any()  # and a band of wood along it, where a sole would touch it


def test_the_folded_successors_cost_what_their_transitions_cost(oracle):
    """Every edge of the folded graph the search runs (a lift from the start, a whole step, a goal
    placement) costs the oracle's transitions it stands for, on a scene whose box splits single
    supports: the lifted sole of each state is the one whose lift was paid for."""
    data = _random_scenario(1)
    data["start"] = {"left": [0.0, 0.1, 0.0], "right": [-0.08, -0.12, 0.0]}  # staggered: the two lifts differ
    scenario = parse_scenario(data)
    cfg = replace(CONFIG, terrain=replace(CONFIG.terrain, voxel_size=0.05), stance=replace(CONFIG.stance, yaw_count=16))
    planner = plan_on_cloud(ground_truth_cloud(scenario, cfg.cloud_spacing, cfg.eta), scenario, config=cfg,
                            oracle=oracle).planner
    graph = StanceGraph(planner.terrain, oracle, cfg.stance, planner.sole,
                        [Placement(*f.as_tuple()) for f in (scenario.start.left, scenario.start.right,
                                                             scenario.goal.left, scenario.goal.right)])
    goals = _Goals(graph, scenario.goal, cfg)
    start = (graph.extra_keys[0], graph.extra_keys[1])
    lifts = dict(graph.step_successors(start, goals.masks))
    assert len(lifts) == 2 and len(set(lifts.values())) == 2
    checked, frontier, seen = 0, [start], {start}
    while frontier and checked < 400:
        s = frontier.pop()
        for t, c in graph.step_successors(s, goals.masks):
            path = StanceGraph.unfold([s, t])
            want = sum(graph.transition(a, b).cost for a, b in zip(path, path[1:]))
            assert c == pytest.approx(want, rel=1e-9), (s, t)
            checked += 1
            if t not in seen:
                seen.add(t)
                frontier.append(t)
    assert checked >= 400
