"""The footstep planner: ARA* over the stance graph on a friction cloud, with the oracle's costs
and the admissible heuristic of eq. (5).

When there is no plan, the result says why in words a person can act on: the start or goal stance
cannot be stood on (and what is under it), every route needs more friction than the surfaces
offer (the same search with friction ignored finds one), no sequence of steps connects start and
goal at all, or the time budget ran out.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import replace

import numpy as np

from friction_walk.cloud import FrictionCloud
from friction_walk.materials import NO_LABEL, MaterialTable, load_materials
from friction_walk.perception.friction import FrictionMixture, pixel_friction
from friction_walk.planning.ara_star import STOP_EXHAUSTED, AraStarParams, ara_star
from friction_walk.planning.config import PlannerConfig
from friction_walk.planning.footsteps import FootPlacement, FootstepPlan, PlannedStance
from friction_walk.planning.goal_bound import GoalBound
from friction_walk.planning.lookup import flag_table
from friction_walk.planning.movement_bound import movement_bound
from friction_walk.planning.oracle import Oracle
from friction_walk.planning.reachability import connected_labels
from friction_walk.planning.stance_graph import NONE, Placement, StanceGraph, State
from friction_walk.planning.node_heights import NodeHeights, TrunkClearance
from friction_walk.planning.stance_bound import StanceBound
from friction_walk.planning.start_region import fill_start_region
from friction_walk.planning.terrain import FrictionCapSource, Terrain
from friction_walk.scenario import Stance

Pose2 = tuple[float, float, float]


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def max_swing_travel(reach, samples: int = 201) -> float:
    """The longest distance a sole can travel in one step cycle.

    Before the step the swing sole lies where the stance sole was placed relative to it (the
    region seen from the other foot) or where it was placed relative to the stance sole (the
    region itself); after it, in the region. For a fixed relative yaw both sets are rectangles, so
    the farthest pair is a pair of corners; the yaw is sampled finely and the arc a corner sweeps
    between samples is added, so the bound is never short of the true maximum.
    """
    corners = np.array([(x, y) for x in reach.x for y in reach.y])  # the left sole in the right sole's frame
    a = np.linspace(*reach.yaw, samples)
    c, s = np.cos(a)[:, None], np.sin(a)[:, None]
    # the right sole placed at p = (x, -y), yaw -a in the left sole's frame: the left sole is then
    # at -Rot(a) p in the right sole's frame
    x, y = corners[:, 0][None, :], corners[:, 1][None, :]
    inverse = np.stack([-(c * x + s * y), -s * x + c * y], axis=-1).reshape(-1, 2)
    before = np.vstack([corners, inverse])
    d = np.sqrt(((before[:, None, :] - corners[None, :, :]) ** 2).sum(-1)).max()
    radius = float(np.hypot(corners[:, 0], corners[:, 1]).max())
    return float(d + radius * (a[1] - a[0]) if samples > 1 else d)


class FootstepPlanner:
    """Plans on one terrain (a cloud): build once, ``plan`` many start/goal pairs."""

    def __init__(self, cloud: FrictionCloud, oracle: Oracle, config: PlannerConfig, sole: tuple[float, float],
                 blind: bool = False, fill_start: bool = False, materials: MaterialTable | None = None,
                 caps: FrictionCapSource | None = None) -> None:
        """``fill_start``: the cloud comes from the robot's camera, which cannot see the ground its
        own body hides around the start stance; assume it (planning/start_region.py). ``materials``:
        the friction p.d.f.s of the cloud's classes (default config/materials.yaml). ``caps``: what
        experience says of places (a friction memory), at most that friction under a sole."""
        self.cloud, self.oracle, self.config, self.sole, self.blind = cloud, oracle, config, sole, blind
        self.fill_start = fill_start
        self.materials = materials or load_materials()
        self.caps = caps
        self.terrain = Terrain(cloud, config.terrain, self.materials, caps)
        reach = config.stance.reach
        self.max_step = max_swing_travel(reach)
        self.reach_radius = max(math.hypot(x, y) for x in reach.x for y in reach.y)
        self.lift_cost, self.place_cost = oracle.min_step_costs(reach)
        self.k = (self.lift_cost + self.place_cost) / self.max_step  # eq. (5): cost per meter of foot travel
        # the materials' own quantiles are friction levels of the bounds: on ground whose Q is one of
        # them (a single material under the sole) the bound loses nothing to the levels
        q = pixel_friction(np.eye(len(self.materials)), config.eta, FrictionMixture.from_materials(self.materials))
        frictions = tuple(sorted(float(v) for v in np.unique(q.quantile) if v > 0)) + (config.blind_friction,)
        self.movement_bound = movement_bound(oracle, reach, self.max_step, frictions)

    def _material_near(self, x: float, y: float) -> str:
        pts = self.terrain.points
        if len(pts) == 0:
            return "nothing"
        flat = self.cloud.flat_valid() if self.cloud.organized else self.cloud
        i = int(np.argmin((flat.xyz[:, 0] - x) ** 2 + (flat.xyz[:, 1] - y) ** 2))
        m = int(flat.material[i])
        return "no known material" if m == NO_LABEL else self.materials[m].name

    def plan(self, start: Stance, goal: Stance, search: AraStarParams | None = None,
             lift_first: str | None = None, stood_friction: tuple[float, float] | None = None) -> FootstepPlan:
        """The footstep plan from ``start`` to ``goal``. ``lift_first`` ("l" or "r"): the sole the
        first step lifts (a replan of a walking robot: its weight is already shifting off that
        sole; reversing that within one double support threw the robot over); None: either, and
        the robot stands on the start soles now, so they are read without the friction margin
        (StanceGraph.stands_on). A walking replan's start soles may not have landed yet: they keep
        the margin, like every other placement. ``stood_friction`` (left, right): the Q its last
        plan read under each start sole the robot stands on (NaN, inf or <= 0: not known), halted
        or, walking, a sole down now that stays down until the start (receding_horizon.
        kept_sole_friction). Nothing can come between a loaded sole and the floor, so that ground
        is as it was planned, while the camera now sees around the sole at best: a known value is
        the sole's friction (a halted robot beside a towel read the towel into the hidden ground
        under its own sole)."""
        if lift_first not in (None, "l", "r"):
            raise ValueError(f"lift_first must be 'l', 'r' or None, got {lift_first!r}")
        t0 = time.perf_counter()
        cfg = self.config
        # the heuristic is admissible but not consistent (a lift can lower it by more than the lift
        # costs: the single-support bounds let the lifted sole land anywhere in the reach region of
        # the stance sole), so ARA* proves its bound by g(goal) / min(g + h) alone
        search = replace(search or cfg.search, consistent_heuristic=False)
        extra = [Placement(*f.as_tuple()) for f in (start.left, start.right, goal.left, goal.right)]
        terrain = self.terrain
        filled, added = (fill_start_region(self.cloud, start, self.sole, cfg.start_margin, cfg.cloud_spacing,
                                           radius=cfg.start_radius, eta=cfg.eta, materials=self.materials)
                         if self.fill_start else (self.cloud, 0))
        if added:  # the camera could not see around the feet: plan on the remembered ground there
            terrain = Terrain(filled, cfg.terrain, self.materials, self.caps)
        graph = StanceGraph(terrain, self.oracle, cfg.stance, self.sole, extra,
                            cfg.blind_friction if self.blind else None)
        s_l, s_r, g_l, g_r = graph.extra_keys
        start_state: State = (s_l, s_r)
        assumed = set()
        for key, planned in zip((s_l, s_r), stood_friction or (math.nan, math.nan)):
            known = 0.0 < planned < math.inf  # NaN compares False
            if self.fill_start and graph.assume_stood_on(key, cfg.start_radius) and not known:
                assumed.add(key)  # its feet hide the ground under them from the camera
            elif known or lift_first is None:  # the robot stands there: what its plan read, or no margin
                graph.stands_on(key, float(planned) if known else None)

        def fail(reason: str, **extra_fields) -> FootstepPlan:
            return FootstepPlan(False, reason=reason, planning_time_s=time.perf_counter() - t0, extra=extra_fields)

        floor = self.oracle.friction_floor()
        for name, key, pose in (("start left", s_l, start.left), ("start right", s_r, start.right),
                                ("goal left", g_l, goal.left), ("goal right", g_r, goal.right)):
            where = f"{name} foot at ({pose.x:.2f}, {pose.y:.2f})"
            if not graph.contact_ok(key):
                return fail(f"{where} cannot be stood on: {graph.reason(key) or 'unsupported'}")
            q = graph.friction(key)
            if q <= floor and "start" in name and self.fill_start:
                seen = (f"on the ground seen within {cfg.start_radius:.2f} m of it" if key in assumed
                        else "under it")
                return fail(f"perception reads no usable friction where the robot stands: the {where} reads "
                            f"friction quantile {q:.2f} {seen} (mostly {self._material_near(pose.x, pose.y)}), "
                            f"below the {floor:.2f} needed to push off; the segmentation is unsure of this "
                            "ground: look again from another head pose, or plan from a better model")
            if q <= floor:
                return fail(f"{where} is on {self._material_near(pose.x, pose.y)} with friction quantile {q:.2f}, "
                            f"below the {floor:.2f} needed to stand: choose a "
                            f"{'start' if 'start' in name else 'goal'} on traversable ground")
        for name, (l, r) in (("start", (s_l, s_r)), ("goal", (g_l, g_r))):
            if not graph.double_support_ok(l, r):
                return fail(f"the {name} stance is not a feasible double support (feet too far apart, "
                            "overlapping, or the trunk would hit an obstacle)")

        lifted = None if lift_first is None else (0 if lift_first == "l" else 1)
        at_goal = self.goal_masks(graph, goal)
        already = bool(at_goal[0][s_l] and at_goal[1][s_r])
        if not already and not graph.can_step_from(start_state, lifted):
            which = {None: "either sole", 0: "the left sole", 1: "the right sole"}[lifted]
            if not self.blind and graph.can_step_from(start_state, lifted, self.config.blind_friction):
                return fail("every route needs more friction than the surfaces offer: the robot is boxed in where "
                            f"it stands: every landing within one step of {which} lifted from the start stance "
                            f"touches ground whose friction quantile is below the RCOF of even the slowest step")
            return fail(f"no sequence of steps connects start and goal: no step from the start stance with {which} "
                        "lifted lands on ground the sole can stand on within the robot's reach")
        nodes = self._nodes(start, goal, graph)
        blocked = self._disconnected(start, goal, graph, None if self.blind else floor, nodes)
        if blocked:
            if not self.blind and not self._disconnected(start, goal, graph, None, nodes):
                return fail("every route needs more friction than the surfaces offer: the "
                            f"{blocked} foot cannot get from start to goal over ground with friction quantile "
                            f"above {floor:.2f}")
            return fail(f"no sequence of steps connects start and goal: the {blocked} foot's goal lies beyond "
                        "gaps, obstacles or the edge of the map")

        heuristic = self.heuristic(graph, start, goal, at_goal, nodes)
        goal_l, goal_r = flag_table(at_goal[0]), flag_table(at_goal[1])

        def is_goal(s: State) -> bool:
            left, right = s
            return left >= 0 and right >= 0 and goal_l[left] and goal_r[right]

        def successors(s: State, g: float):
            out = graph.step_successors(s, at_goal, g)
            if lifted is not None and s == start_state:  # the first step lifts that sole
                out = [(t, c) for t, c in out if t[lifted] < 0]
            return out

        result = ara_star(start_state, successors, heuristic, is_goal, search, successors_take_g=True)
        figures = {"iterations": [{"epsilon": it.epsilon, "bound": it.bound, "cost": it.cost, "time_s": it.time,
                                   "expansions": it.expansions} for it in result.iterations],
                   "planner": "blind" if self.blind else "friction"}
        if not result.found:
            if result.stop == STOP_EXHAUSTED:
                reason = self._why_exhausted(start, goal, search)
            else:
                reason = (f"the time budget of {search.time_budget} s ran out before a plan was found "
                          f"({result.expansions} expansions): raise search.time_budget")
            return FootstepPlan(False, cost=math.inf, expansions=result.expansions,
                                planning_time_s=time.perf_counter() - t0, reason=reason, extra=figures)
        stances = self._stances(graph, graph.unfold(list(result.path)))
        return FootstepPlan(True, tuple(stances), result.cost, result.epsilon, result.expansions,
                            time.perf_counter() - t0, extra=figures)

    def goal_masks(self, graph: StanceGraph, goal: Stance) -> tuple[np.ndarray, np.ndarray]:
        """Per side, a mask over all keys: that sole is at its goal (the goal test is per sole).
        A grid key's position is its candidate's and its yaw one of the yaw set, so the tests run
        per candidate and per yaw (the same operations on the same values as per key)."""
        cfg = self.config
        cand, n_grid, n_yaw = graph.terrain.candidates, graph.n_grid, graph.params.yaw_count
        out = []
        for foot in (goal.left, goal.right):
            near = np.hypot(cand[:, 0] - foot.x, cand[:, 1] - foot.y) <= cfg.goal_position_tolerance
            turned = np.abs(_wrap(graph.pyaw[:n_yaw] - foot.yaw)) <= cfg.goal_yaw_tolerance
            extra = ((np.hypot(graph.px[n_grid:] - foot.x, graph.py[n_grid:] - foot.y) <= cfg.goal_position_tolerance)
                     & (np.abs(_wrap(graph.pyaw[n_grid:] - foot.yaw)) <= cfg.goal_yaw_tolerance))
            out.append(np.concatenate([(near[:, None] & turned[None, :]).ravel(), extra]))
        return tuple(out)

    def heuristic(self, graph: StanceGraph, start: Stance, goal: Stance, at_goal: tuple[np.ndarray, np.ndarray],
                  nodes: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None):
        """The search's heuristic: the relaxed stance graph's cost to go (planning/stance_bound.py),
        and where its backward search could not settle the start (a map larger than its
        ``max_settled``), the larger of that and the per-sole terrain bound (planning/goal_bound.py,
        never below eq. (5)'s step count); both are admissible, 0 on goal states.

        Why the per-sole bound is left out once the start is settled: a settled state's stance
        bound is its exact relaxed cost, and the per-sole bound was larger there in none of ~40 k
        heuristic calls over the bench and lab scenes; on the states left to the frontier's bound
        it changed no expansion of any plan of the seven shipped scenes and five bench walks
        (2026-12-25), while its two Dijkstras took 10-20 % of an open-floor plan (lab 14 ms, 4 m
        90 ms, 8 m 170 ms on the AVX-512 EPYC). ``StanceBound.exact`` of the start tells."""
        per_sole = self.goal_bound(graph, start, goal, nodes)
        xy = np.column_stack([per_sole.x, per_sole.y])
        levels, trunk = self._obstacle_relaxation(graph, xy, per_sole.level)
        # keys no sole can take at their yaw: zero friction under it, or too little floor under it
        # (the map's edge, a hole: tested where the backward search reaches them)
        stance = StanceBound(graph, xy, levels, np.asarray(per_sole.node_of_key, dtype=np.int64), at_goal,
                             self.movement_bound, self.config.stance.reach, self.lift_cost, trunk=trunk,
                             unusable=graph.surely_frictionless(self.oracle.friction_floor()),
                             support=graph.support_test())
        exact = stance.exact
        if exact((graph.extra_keys[0], graph.extra_keys[1])):
            return stance

        def h(s: State) -> float:
            b = stance(s)
            if exact(s):
                return b
            a = per_sole(s)
            return a if a > b else b
        return h

    def _obstacle_relaxation(self, graph: StanceGraph, xy: np.ndarray, level: np.ndarray):
        """Per-side node levels ((2, N), -1 where that side's sole cannot get to) and the trunk
        clearance the relaxed stance graph keeps to near obstacles (planning/node_heights.py), or
        ``level`` and None on a map without obstacles. ``xy``: the nodes (grid, then the start and
        goal soles, which keep their own heights)."""
        boxes = graph.obstacle_boxes
        if not len(boxes):
            return level, None
        p = graph.params
        heights = NodeHeights.of(xy, graph.terrain, self.sole, p.obstacle_height, graph, usable=level >= 0)
        n = len(xy)
        levels = np.vstack([level, level]).astype(np.int64)
        levels[:, ~heights.feasible] = -1
        reached = np.zeros(n, bool)
        for side in range(2):
            mine = heights.reachable(xy, level >= 0, n - 4 + side, self.max_step, p.obstacle_height, p.swing_height)
            levels[side, ~mine] = -1
            reached |= mine
        if not reached.any():
            return levels, None
        trunk = TrunkClearance.of(boxes.points, float(heights.low[reached].min()), float(heights.high[reached].max()),
                                  p.trunk_box)
        return levels, trunk

    @staticmethod
    def _sole_goal_distances(graph: StanceGraph, goal: Stance) -> tuple[np.ndarray, np.ndarray]:
        """Per side (0 left, 1 right), the horizontal distance of every key's sole to that side's goal."""
        return tuple(np.hypot(graph.px - foot.x, graph.py - foot.y) for foot in (goal.left, goal.right))

    def _goal_distances(self, graph: StanceGraph, goal: Stance, distances: tuple[np.ndarray, np.ndarray] | None = None):
        """(dist, landing_dist)(key, side): the distance of the sole at ``key`` to the goal of
        ``side`` (0 left, 1 right; ``_sole_goal_distances``, given or computed), and a lower bound
        of that distance for a sole of ``side`` placed next to the stance sole at ``key`` (it lands
        in the reach region: within the region's half-diagonal of its centre, left of a right stance
        sole, mirrored for the other)."""
        gx, gy = (goal.left.x, goal.right.x), (goal.left.y, goal.right.y)
        reach = self.config.stance.reach
        rx, ry = (reach.x[0] + reach.x[1]) / 2.0, (reach.y[0] + reach.y[1]) / 2.0
        half_diagonal = math.hypot(reach.x[1] - reach.x[0], reach.y[1] - reach.y[0]) / 2.0
        as_lists = tuple(d.tolist() for d in (distances or self._sole_goal_distances(graph, goal)))

        def dist(key: int, side: int) -> float:
            return as_lists[side][key]

        def landing_dist(key: int, side: int) -> float:
            x, y, yaw = graph.px[key], graph.py[key], graph.pyaw[key]
            oy = ry if side == 0 else -ry
            c, sn = math.cos(yaw), math.sin(yaw)
            return math.hypot(x + c * rx - sn * oy - gx[side], y + sn * rx + c * oy - gy[side]) - half_diagonal
        return dist, landing_dist

    def _heuristic(self, dist, landing_dist, tol: float, n_keys: int):
        """h of eq. (5), strengthened by counting whole steps; admissible either way, but not
        consistent. The search no longer uses it: it is the paper's bound, kept as the reference the
        search's heuristic is tested never to fall below (test/planning/test_goal_bound.py).

        A step cycle (lift, then place) moves one sole by at most ``max_step`` and costs at least
        lift + place, so a sole d away from its goal (beyond the tolerance) needs at least
        ceil(d / max_step) cycles: h = (n_left + n_right)·(lift + place) ≥ k·d_xy, the paper's bound.
        In single support the placement still to come is counted, and the lifted sole lands in the
        reach region of the stance sole: at most ``reach_radius`` from it and within the region's
        half-diagonal of its centre (``landing_dist``; the larger count of the two holds). The step
        counts are cached per key and sole: a sole's count does not depend on the other sole.
        """
        step, cycle, place, reach = self.max_step, self.lift_cost + self.place_cost, self.place_cost, self.reach_radius
        ceil = math.ceil
        # own[side][key]: cycles for the sole at key to reach its goal; other[side][key]: for the
        # lifted sole (goal ``side``) that lands in the reach region of the stance sole at key
        own: tuple[list[int | None], ...] = ([None] * n_keys, [None] * n_keys)
        other: tuple[list[int | None], ...] = ([None] * n_keys, [None] * n_keys)

        def steps(d: float) -> int:
            return ceil(d / step - 1e-9) if d > 0.0 else 0

        def n_own(key: int, side: int) -> int:
            c = own[side][key]
            if c is None:
                c = own[side][key] = steps(dist(key, side) - tol)
            return c

        def n_other(key: int, side: int) -> int:
            c = other[side][key]
            if c is None:
                c = other[side][key] = max(steps(dist(key, side) - reach - tol), steps(landing_dist(key, side) - tol))
            return c

        def heuristic(s: State) -> float:
            left, right = s
            if left >= 0 and right >= 0:
                return cycle * (n_own(left, 0) + n_own(right, 1))
            if left >= 0:
                return place + cycle * (n_own(left, 0) + n_other(left, 1))
            return place + cycle * (n_own(right, 1) + n_other(right, 0))
        return heuristic

    def _nodes(self, start: Stance, goal: Stance, graph: StanceGraph) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The positions a sole may take (the terrain's candidates, then the start and goal soles:
        (N, 2)), the number of points a sole there could rest on, and an upper bound of the friction
        it could read: under the minimum rule at most the lowest quantile within the sole's inscribed
        circle, under the sole mixture at most the highest quantile within the grown sole's reach,
        and 0 where the ground is zero-friction enough to zero the sole at every yaw
        (``Terrain.mixture_friction_upper``); the start and goal soles read their own, checked in full."""
        feet = [start.left, start.right, goal.left, goal.right]
        nodes = np.vstack([graph.terrain.candidates[:, :2], [[f.x, f.y] for f in feet]])
        terrain = graph.terrain
        if terrain.sole_friction == "mixture":  # 0 where certain at every yaw: cloth, water, no known material
            margin = self.config.stance.friction_margin
            upper, count = terrain.mixture_friction_upper(
                nodes, min(self.sole) / 2.0 + margin, math.hypot(self.sole[0] / 2.0 + margin, self.sole[1] / 2.0 + margin),
                count_radius=self.sole[1] / 2.0)
        else:
            count, upper, _ = terrain.friction_within(nodes, self.sole[1] / 2.0)  # upper: the lowest
        count[-4:] = np.maximum(count[-4:], 1)
        upper[-4:] = [graph.true_friction(k) for k in graph.extra_keys]
        return nodes, count, upper

    def _disconnected(self, start: Stance, goal: Stance, graph: StanceGraph, min_friction: float | None,
                      nodes: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> str:
        """A quick proof that no plan exists: a foot whose goal cannot be reached from its start by
        jumps of at most one step's travel between usable positions ("left"/"right"), else "".

        Over-approximates usable positions (``_nodes``: points under the sole and, when
        ``min_friction`` is given, a friction bound above it), so it never rejects a feasible request.
        """
        xy, count, upper = nodes if nodes is not None else self._nodes(start, goal, graph)
        usable = (count > 0) & (True if min_friction is None else upper > min_friction)
        usable[-4:] = True  # start and goal soles were checked in full already
        idx = np.flatnonzero(usable)
        label = connected_labels(xy[idx], self.max_step)
        where = {int(v): i for i, v in enumerate(idx)}
        m = len(xy)
        for side, a, b in (("left", m - 4, m - 2), ("right", m - 3, m - 1)):
            if label[where[a]] != label[where[b]]:
                return side
        return ""

    def goal_bound(self, graph: StanceGraph, start: Stance, goal: Stance,
                   nodes: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                   toward_start: bool = True) -> GoalBound:
        """The terrain-aware bound of the cost to go (planning/goal_bound.py) on ``graph``'s nodes;
        ``toward_start``: each sole's search is an A* toward its start, stopped just past it (False:
        the whole map, as tight as it gets everywhere)."""
        xy, count, upper = nodes if nodes is not None else self._nodes(start, goal, graph)
        if self.blind:
            upper = np.full(len(xy), self.config.blind_friction)
        n_cand, n_yaw, n_grid = len(graph.terrain.candidates), graph.params.yaw_count, graph.n_grid

        def node_of_key(keys: np.ndarray) -> np.ndarray:
            return np.where(keys < n_grid, keys // n_yaw, n_cand + keys - n_grid)

        def position_keys(key: int) -> np.ndarray:
            if key >= n_grid:
                return np.array([key])
            first = key - key % n_yaw
            return np.arange(first, first + n_yaw)
        reach = self.config.stance.reach
        return GoalBound(xy, upper, count > 0, ((goal.left.x, goal.left.y), (goal.right.x, goal.right.y)),
                         self.config.goal_position_tolerance, self.movement_bound, self.max_step,
                         (*reach.x, *reach.y), (graph.px, graph.py, graph.pyaw), node_of_key, position_keys,
                         (n_cand, n_cand + 1) if toward_start else (-1, -1))  # the start soles' nodes (``_nodes``)

    def _why_exhausted(self, start: Stance, goal: Stance, search: AraStarParams) -> str:
        if self.blind:
            return ("no sequence of steps connects start and goal (obstacles, gaps or the edge of the map "
                    "are in the way)")
        blind = copy.copy(self)  # same terrain and constants, friction ignored
        blind.blind = True
        plan = blind.plan(start, goal, replace(search, initial_epsilon=max(search.initial_epsilon, 3.0)))
        if plan.plan_found:
            return ("every route needs more friction than the surfaces offer: the steps that connect start and "
                    "goal cross surfaces whose friction quantile is below the RCOF of even the slowest step")
        return plan.reason

    def _stances(self, graph: StanceGraph, path: list[State]) -> list[PlannedStance]:
        out = []
        for i, s in enumerate(path):
            if i + 1 < len(path):
                timing = graph.transition(s, path[i + 1]).timing
            else:  # the final stance: settle with the fastest timing the friction allows
                timing = graph.transition(s, s).timing if graph.transition(s, s) else (0.5, 0.5)

            def foot(key: int) -> FootPlacement | None:
                if key == NONE:
                    return None
                x, y, yaw = graph.placement(key)
                return FootPlacement(x, y, yaw, graph.height(key), graph.true_friction(key))
            out.append(PlannedStance(foot(s[0]), foot(s[1]), timing))
        return out
