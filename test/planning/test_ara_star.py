"""ARA* against Dijkstra on random weighted digraphs, its anytime bounds, and its budgets."""

from __future__ import annotations

import heapq
import math
from collections import defaultdict

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from friction_walk.planning.ara_star import (STOP_EXHAUSTED, STOP_EXPANSIONS, STOP_OPTIMAL, STOP_TIME, AraStarError,
                                             AraStarParams, _Search, ara_star)

TOL = 1e-9


class Graph:
    """A weighted digraph on 0..n-1 with a goal set; the search starts at 0."""

    def __init__(self, n: int, edges: list[tuple[int, int, float]], goals: set[int]) -> None:
        self.n, self.goals = n, goals
        self.out: dict[int, list[tuple[int, float]]] = defaultdict(list)
        back: dict[int, list[tuple[int, float]]] = defaultdict(list)
        for u, v, w in edges:
            self.out[u].append((v, w))
            back[v].append((u, w))
        self.to_goal = _dijkstra(goals, back)  # exact cost-to-go, by backward Dijkstra
        self.optimal = self.to_goal.get(0, math.inf)

    def successors(self, s: int):
        return self.out[s]

    def heuristic(self, scale: float):
        """scale × the true cost-to-go: consistent for scale ≤ 1; inf (a true dead end) stays inf."""
        return lambda s: scale * self.to_goal[s] if s in self.to_goal else (0.0 if scale == 0.0 else math.inf)

    def is_goal(self, s: int) -> bool:
        return s in self.goals

    def path_cost(self, path) -> float:
        total = 0.0
        for u, v in zip(path, path[1:]):
            total += min(w for t, w in self.out[u] if t == v)
        return total


def _dijkstra(sources, adjacency) -> dict[int, float]:
    dist = {s: 0.0 for s in sources}
    heap = [(0.0, s) for s in sources]
    while heap:
        d, u = heapq.heappop(heap)
        if d > dist[u]:
            continue
        for v, w in adjacency[u]:
            if d + w < dist.get(v, math.inf):
                dist[v] = d + w
                heapq.heappush(heap, (d + w, v))
    return dist


@st.composite
def graphs(draw) -> Graph:
    n = draw(st.integers(2, 24))
    node = st.integers(0, n - 1)
    weight = st.one_of(st.integers(0, 10).map(float), st.floats(0.0, 10.0, allow_nan=False))
    edges = draw(st.lists(st.tuples(node, node, weight), max_size=5 * n))
    if draw(st.booleans()):  # an expensive backbone, so that a path usually exists and shortcuts matter
        edges += [(i, i + 1, 10.0) for i in range(n - 1)]
    goals = draw(st.sets(node, min_size=1, max_size=3))
    return Graph(n, edges, goals)


scales = st.sampled_from([0.0, 0.5, 1.0])


def _check_path(g: Graph, res) -> None:
    assert res.path[0] == 0 and g.is_goal(res.path[-1])
    assert g.path_cost(res.path) == pytest.approx(res.cost, rel=TOL, abs=TOL)


@given(graphs(), scales)
def test_inflation_one_is_dijkstra_optimal(g, scale):
    res = ara_star(0, g.successors, g.heuristic(scale), g.is_goal, AraStarParams(initial_epsilon=1.0))
    if math.isinf(g.optimal):
        assert not res.found and res.stop == STOP_EXHAUSTED and res.reason
        assert res.path == () and math.isinf(res.cost)
        return
    assert res.found and res.optimal and res.stop == STOP_OPTIMAL and res.reason == ""
    assert res.cost == pytest.approx(g.optimal, rel=TOL, abs=TOL)
    assert res.lower_bound <= g.optimal + TOL
    _check_path(g, res)


@given(graphs(), scales, st.sampled_from([1.5, 2.0, 5.0]), st.sampled_from([0.1, 0.5, 2.0]))
def test_anytime_solutions_respect_their_bounds_and_improve(g, scale, eps0, step):
    res = ara_star(0, g.successors, g.heuristic(scale), g.is_goal, AraStarParams(eps0, step))
    if math.isinf(g.optimal):
        assert not res.found and res.stop == STOP_EXHAUSTED
        return
    first = res.iterations[0]
    assert first.epsilon == eps0 and first.cost <= eps0 * g.optimal + TOL
    for it in res.iterations:
        assert it.complete
        assert 1.0 <= it.bound <= it.epsilon
        assert it.cost <= it.bound * g.optimal + TOL
    costs = [it.cost for it in res.iterations]
    assert all(b <= a for a, b in zip(costs, costs[1:]))  # never worse
    assert all(b <= a for a, b in zip([it.epsilon for it in res.iterations], [it.epsilon for it in res.iterations][1:]))
    assert [it.expansions for it in res.iterations] == sorted(it.expansions for it in res.iterations)
    assert res.optimal and res.cost == pytest.approx(g.optimal, rel=TOL, abs=TOL)
    _check_path(g, res)


@given(graphs(), scales, st.sampled_from([2.0, 5.0]))
def test_no_state_is_expanded_twice_in_one_improve_path(g, scale, eps0):
    """CLOSED/INCONS as in the paper: is_goal is called once per expansion; split those calls by search."""
    expanded: list[int] = []

    def is_goal(s):
        expanded.append(s)
        return g.is_goal(s)

    res = ara_star(0, g.successors, g.heuristic(scale), is_goal, AraStarParams(eps0, 0.5))
    assert len(expanded) == res.expansions
    ends = [it.expansions for it in res.iterations] or [res.expansions]
    begin = 0
    for end in ends:
        segment = expanded[begin:end]
        assert len(segment) == len(set(segment))
        begin = end


def test_a_state_improved_while_closed_waits_in_incons_for_the_next_search():
    """Points in the plane, edge costs ≥ their length, h = the distance to the goal (consistent).
    With ε = 3 the search closes 1 through the costly edge 0→1, then finds 0→2→1 cheaper: 1 goes
    to INCONS (not back to OPEN) and is expanded again only by the next search, with ε = 1."""
    pos = {0: (6, 1), 1: (2, 2), 2: (6, 2), 3: (0, 2)}
    out = {0: [(1, 7.0), (2, 1.0)], 1: [(0, 5.0)], 2: [(1, 5.0), (3, 8.0)], 3: []}
    h = lambda s: math.dist(pos[s], pos[3])  # noqa: E731
    expanded: list[int] = []

    def is_goal(s):
        expanded.append(s)
        return s == 3

    params = AraStarParams(initial_epsilon=3.0, epsilon_step=2.0)
    search = _Search(0, out.__getitem__, h, is_goal, params)
    assert search.improve_path() is None
    assert search.incons == {1} and search.g[1] == 6.0 and search.g_goal == 9.0
    assert expanded == [0, 1, 2, 3]

    expanded.clear()
    res = ara_star(0, out.__getitem__, h, is_goal, params)
    assert expanded == [0, 1, 2, 3, 1]  # the second search: OPEN ∪ INCONS = {1}; 3 stays consistent
    assert [(it.epsilon, it.cost) for it in res.iterations] == [(3.0, 9.0), (1.0, 9.0)]
    assert res.iterations[0].bound == pytest.approx(9.0 / (6.0 + 2.0))  # g(goal) / min(g + h) over INCONS
    assert res.optimal and res.path == (0, 2, 3)


def test_unreachable_goal_is_reported():
    res = ara_star(0, lambda s: [(s + 1, 1.0)] if s < 50 else [], lambda s: 0.0, lambda s: s == -1)
    assert not res.found and res.stop == STOP_EXHAUSTED and res.expansions == 51
    assert "unreachable" in res.reason and math.isinf(res.lower_bound) and res.iterations == ()


def test_start_that_is_a_goal():
    res = ara_star("here", lambda s: [("there", 1.0)], lambda s: 0.0, lambda s: s == "here")
    assert res.found and res.optimal and res.path == ("here",) and res.cost == 0.0


def _grid(side: int):
    """4-connected side×side grid with a wall; Manhattan heuristic. ~side² states."""
    wall = {(side // 2, y) for y in range(side - 1)}

    def succ(s):
        x, y = s
        for t in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if 0 <= t[0] < side and 0 <= t[1] < side and t not in wall:
                yield t, 1.0

    goal = (side - 1, 0)
    return (0, 0), succ, lambda s: abs(s[0] - goal[0]) + abs(s[1] - goal[1]), goal.__eq__


def test_time_budget_too_small_reports_no_plan_within_the_budget():
    res = ara_star(*_grid(200), params=AraStarParams(time_budget=0.0))
    assert not res.found and res.stop == STOP_TIME
    assert "time budget" in res.reason and "before any path" in res.reason
    res = ara_star(*_grid(200), params=AraStarParams(initial_epsilon=1.0, time_budget=0.005))
    # a 40 000-cell optimal search takes ~0.17 s here (0.04 s on a 4x faster machine): the clock stops it
    # (how close to its budget: bench/bench_ara_star.py, a benchmark, not a timed test)
    assert res.stop == STOP_TIME and not res.found and res.expansions > 0


@pytest.mark.parametrize("limit", [0, 10, 300, 2000, 6000])
def test_expansion_limit_gives_no_plan_or_a_bounded_one(limit):
    start, succ, h, goal = _grid(40)
    optimal = ara_star(start, succ, h, goal, AraStarParams(initial_epsilon=1.0)).cost
    res = ara_star(start, succ, h, goal, AraStarParams(3.0, 0.5, max_expansions=limit))
    assert res.expansions <= limit
    if not res.found:
        assert res.stop == STOP_EXPANSIONS and "before any path" in res.reason
        return
    assert res.lower_bound <= optimal + TOL
    assert res.cost <= res.epsilon * optimal + TOL
    if res.stop == STOP_EXPANSIONS:
        assert res.epsilon > 1.0 and "proven within" in res.reason
    costs = [it.cost for it in res.iterations]
    assert costs == sorted(costs, reverse=True) and costs[-1] == res.cost


def test_some_limit_gives_a_suboptimal_plan_with_its_bound():
    start, succ, h, goal = _grid(40)
    full = ara_star(start, succ, h, goal, AraStarParams(3.0, 0.5))
    assert full.optimal and len(full.iterations) >= 2
    limit = full.iterations[0].expansions + 1
    res = ara_star(start, succ, h, goal, AraStarParams(3.0, 0.5, max_expansions=limit))
    assert res.found and not res.optimal and res.stop == STOP_EXPANSIONS
    assert res.cost <= res.epsilon * full.cost + TOL and res.epsilon <= 3.0


def test_dead_ends_with_infinite_heuristic_are_pruned():
    succ = {0: [(1, 1.0), (2, 1.0)], 1: [(3, 1.0)], 2: [(4, 1.0)], 3: [], 4: []}
    h = {0: 2.0, 1: math.inf, 2: 1.0, 3: math.inf, 4: 0.0}
    res = ara_star(0, succ.__getitem__, h.__getitem__, lambda s: s == 4)
    assert res.path == (0, 2, 4) and res.expansions == 3


def test_bad_input_raises():
    with pytest.raises(AraStarError, match="initial_epsilon"):
        AraStarParams(initial_epsilon=0.5)
    with pytest.raises(AraStarError, match="epsilon_step"):
        AraStarParams(epsilon_step=0.0)
    with pytest.raises(AraStarError, match="costs ≥ 0"):
        ara_star(0, lambda s: [(1, -1.0)], lambda s: 0.0, lambda s: s == 1)
    with pytest.raises(AraStarError, match="costs ≥ 0"):
        ara_star(0, lambda s: [(1, math.nan)], lambda s: 0.0, lambda s: s == 1)


@settings(max_examples=30)
@given(st.integers(5, 30), st.integers(0, 2**32 - 1))
def test_grid_with_random_obstacles_matches_dijkstra(side, seed):
    import random

    rnd = random.Random(seed)
    blocked = {(rnd.randrange(side), rnd.randrange(side)) for _ in range(side * side // 4)} - {(0, 0)}
    goal = (side - 1, side - 1)
    diag = math.sqrt(2.0)

    def succ(s):
        x, y = s
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                t = (x + dx, y + dy)
                if (dx or dy) and 0 <= t[0] < side and 0 <= t[1] < side and t not in blocked:
                    yield t, diag if dx and dy else 1.0

    def octile(s):
        dx, dy = abs(s[0] - goal[0]), abs(s[1] - goal[1])
        return max(dx, dy) + (diag - 1.0) * min(dx, dy)

    back = defaultdict(list)
    for x in range(side):
        for y in range(side):
            for t, w in succ((x, y)):
                back[t].append(((x, y), w))
    optimal = _dijkstra([goal], back).get((0, 0), math.inf) if goal not in blocked else math.inf
    res = ara_star((0, 0), succ, octile, goal.__eq__, AraStarParams(2.5, 0.5))
    assert res.found == math.isfinite(optimal)
    if res.found:
        assert res.cost == pytest.approx(optimal, rel=TOL) and res.iterations[0].cost <= 2.5 * optimal + TOL


def test_an_inconsistent_heuristic_needs_the_ratio_bound():
    """0 -> 1 -> 3 -> 4 costs 1 + 4 + 5, 0 -> 2 -> 3 -> 4 costs 2 + 1 + 5. h(2) = 6 is exact and
    h = 0 elsewhere: admissible, but not consistent on 0 -> 2, so 3 is closed through 1 first and
    its better g through 2 waits in INCONS. Taking the ε part of the bound (a consistent h) the first
    search would be called optimal at 10; with ``consistent_heuristic=False`` the next search at
    ε = 1 expands 3 again and returns 8."""
    g = Graph(5, [(0, 1, 1.0), (0, 2, 2.0), (1, 3, 4.0), (2, 3, 1.0), (3, 4, 5.0)], {4})
    h = {0: 0.0, 1: 0.0, 2: 6.0, 3: 0.0, 4: 0.0}.__getitem__
    assumed = ara_star(0, g.successors, h, g.is_goal, AraStarParams(initial_epsilon=1.0))
    assert assumed.cost == pytest.approx(10.0) and assumed.epsilon == 1.0  # wrong: it takes h for consistent
    honest = ara_star(0, g.successors, h, g.is_goal, AraStarParams(initial_epsilon=1.0, consistent_heuristic=False))
    assert honest.cost == pytest.approx(8.0) and honest.optimal and honest.stop == STOP_OPTIMAL
    assert honest.path == (0, 2, 3, 4)
    assert honest.iterations[0].cost == pytest.approx(10.0) and honest.iterations[0].bound > 1.0


@st.composite
def admissible_heuristics(draw, g: Graph):
    """Any fraction in [0, 1] of the true cost-to-go per state: admissible, usually inconsistent."""
    fractions = draw(st.lists(st.floats(0.0, 1.0), min_size=g.n, max_size=g.n))
    return lambda s: fractions[s] * g.to_goal[s] if s in g.to_goal else math.inf


@given(st.data(), graphs(), st.sampled_from([1.0, 2.0, 5.0]))
def test_an_admissible_inconsistent_heuristic_still_ends_optimal(data, g, eps0):
    h = data.draw(admissible_heuristics(g))
    res = ara_star(0, g.successors, h, g.is_goal, AraStarParams(eps0, 0.5, consistent_heuristic=False))
    if math.isinf(g.optimal):
        assert not res.found and res.stop == STOP_EXHAUSTED
        return
    assert res.found and res.optimal
    assert res.cost == pytest.approx(g.optimal, rel=TOL, abs=TOL)
    for it in res.iterations:  # every bound reported holds
        assert it.cost <= it.bound * g.optimal + 1e-6
    _check_path(g, res)
