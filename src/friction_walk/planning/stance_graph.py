"""The stance graph of the paper (section IV-A): stances are sets of contacts, transitions
alternate double support → single support → double support.

- Removing a contact of a double-support stance gives one successor per foot.
- Adding a contact to a single-support stance does a range search around the foot in contact and
  tries every yaw of a global discrete set: positions are the terrain's candidates (the cloud
  voxel-downsampled) plus the exact start and goal placements.
- Feasibility: the new sole within the reach region of the stance sole (the robot's empirical
  stance limits), no overlap of the two soles, the soles' and the trunk's bounding boxes free of
  obstacle points, the sole supported by the terrain.
- Cost: the oracle's, under the chance constraint RCOF ≤ Q for every contact of both stances, with
  Q the friction quantile under each sole (zero friction ⇒ no transition).

A state is ``(left, right)``, each a placement key (candidate index × yaw count + yaw index, or an
index past those for the exact start/goal placements) or negative when that foot is not in
contact: -1 (``NONE``) where it does not matter where the lifted sole came from, ``lifted(k)``
= -2 - k where it does. Swings must clear the obstacles: where the box bounding the lifted sole's
origin and every landing beside the stance sole is free (obstacle_boxes.landing_region), no swing
can meet one and the state forgets the origin; otherwise it keeps it and each landing is checked
on the exact sweep from there (obstacle_boxes.sweeps_free). Far from obstacles the graph is the
stance graph of the paper; near them a single support is split by where its swing began.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from friction_walk.planning.cell_boxes import CellCounts
from friction_walk.planning.config import StanceParams
from friction_walk.planning.lookup import float_table
from friction_walk.planning.obstacle_boxes import ObstacleBoxes, landing_region
from friction_walk.planning.oracle import Oracle, TransitionCost
from friction_walk.planning.step_geometry import evaluate_keys, landing_keys, step_mask
from friction_walk.planning.support_bound import support_geometry, support_state, surely_unsupported
from friction_walk.planning.terrain import Terrain

State = tuple[int, int]
NONE = -1


def lifted(origin: int) -> int:
    """The state entry of a sole in the air that lifted from placement ``origin``."""
    return -2 - origin


def origin_of(entry: int) -> int:
    """The lift-off placement of a lifted sole's state entry, or NONE where the state forgets it."""
    return -2 - entry if entry < NONE else NONE


@dataclass(frozen=True)
class Placement:
    x: float
    y: float
    yaw: float


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


class _Poses:
    """(x, y, yaw) of a placement key as Python floats, from tables made in one copy each
    (planning/lookup.py: a list of tuples for every key cost more than the lab search)."""

    def __init__(self, xs: np.ndarray, ys: np.ndarray, yaws: np.ndarray) -> None:
        self._x, self._y, self._yaw = float_table(xs), float_table(ys), float_table(yaws)

    def __getitem__(self, key: int) -> tuple[float, float, float]:
        return self._x[key], self._y[key], self._yaw[key]


def _pairs(left: np.ndarray, right: np.ndarray, cost: np.ndarray) -> list[tuple[State, float]]:
    """(state, cost) pairs, the search's successors, from per-step left and right entries."""
    return list(zip(zip(left.tolist(), right.tolist()), cost.tolist()))


class _Expanded:
    """The single supports of one stance sole expanded so far: their g and which of the stance's
    landings their swing reaches (StanceGraph.step_successors' dominance test)."""

    def __init__(self, n: int) -> None:
        self.full_g = math.inf  # the least g of one that reaches every landing
        self.g = np.zeros(0)
        self.clear = np.zeros((0, n), bool)

    def dominated(self, g: float, clear: np.ndarray | None) -> bool:
        """Was a state expanded at no larger g whose landings include these (None: all)?"""
        if self.full_g <= g:
            return True
        if clear is None or not self.g.size:
            return False
        return bool(np.any((self.g <= g) & ~(clear & ~self.clear).any(axis=1)))

    def add(self, g: float, clear: np.ndarray | None) -> None:
        if clear is None:
            self.full_g = min(self.full_g, g)
        else:
            self.g, self.clear = np.append(self.g, g), np.vstack([self.clear, clear])


class StanceGraph:
    """Placements, their terrain evaluation (lazy, cached), and the successor function."""

    def __init__(self, terrain: Terrain, oracle: Oracle, params: StanceParams, sole: tuple[float, float],
                 extra: list[Placement], blind_friction: float | None = None) -> None:
        self.terrain, self.oracle, self.params, self.sole = terrain, oracle, params, sole
        self.blind_friction = blind_friction
        self.yaws = _wrap(np.arange(params.yaw_count) * (2.0 * np.pi / params.yaw_count))
        cand = terrain.candidates
        self.n_grid = len(cand) * params.yaw_count
        xs = np.concatenate([np.repeat(cand[:, 0], params.yaw_count), [p.x for p in extra]])
        ys = np.concatenate([np.repeat(cand[:, 1], params.yaw_count), [p.y for p in extra]])
        yaws = np.concatenate([np.tile(self.yaws, len(cand)), [p.yaw for p in extra]])
        self.px, self.py, self.pyaw = xs, ys, yaws
        n = len(xs)
        self._valid = np.full(n, -1, np.int8)  # -1 = not evaluated yet
        self._friction = np.zeros(n)
        self._height = np.zeros(n)
        self._diagnosis = np.zeros((n, 5))  # count, fit, support, slope, roughness (Terrain.reject)
        self.extra_keys = list(range(self.n_grid, n))
        reach = params.reach
        self._reach_radius = math.hypot(max(abs(reach.x[0]), abs(reach.x[1])), reach.y[1])
        obstacle = terrain.points[terrain.points[:, 2] > params.obstacle_height] if len(terrain.points) else np.zeros((0, 3))
        self._boxes = ObstacleBoxes(obstacle)
        self._has_obstacles = len(obstacle) > 0
        self._foot_free = np.full(n, -1, np.int8)
        g = params.foot_clearance
        self._swept_half = (sole[0] / 2.0 + g, sole[1] / 2.0 + g)
        zx0, zx1, zy0, zy1 = landing_region(reach, self._swept_half)
        self._landing_region = {"r": (zx0, zx1, zy0, zy1), "l": (zx0, zx1, -zy1, -zy0)}  # by the swing sole's side
        # Python mirrors for the per-expansion paths (numpy scalar indexing costs ~10x a list's)
        self._pose = _Poses(xs, ys, yaws)
        self._cos, self._sin = np.cos(yaws), np.sin(yaws)
        self._poses = np.column_stack([xs, ys, yaws])  # (x, y, yaw) rows, as the oracle takes them
        hl, hw = sole[0] / 2.0, sole[1] / 2.0
        self._probe = np.array([[hl, hw], [hl, -hw], [-hl, hw], [-hl, -hw], [hl, 0], [-hl, 0], [0, hw], [0, -hw], [0, 0]])
        self._reach = np.array([*reach.x, *reach.y, *reach.yaw], float)
        self._near: dict[int, np.ndarray] = {}  # candidates within reach of a position (grid: by candidate)
        self._extra = np.array(self.extra_keys, np.int64)
        # the range searches of evaluated positions (grid candidates, then extra keys), kept: the
        # search asks for new yaws at a position many times (step_geometry.evaluate_keys)
        self._search_start = np.full(len(cand) + len(extra), -1, np.int64)
        self._search_length = np.zeros(len(cand) + len(extra), np.int64)
        self._search_pool = np.empty(self._pool_size(terrain, len(cand) + len(extra), sole, params.friction_margin),
                                     np.int64)
        self._search_used = np.zeros(1, np.int64)
        self._sole_half = terrain.sole_half_sizes(sole[0], sole[1], params.friction_margin)
        # near obstacles: the folded steps of each stance sole, and the sweeps and g of the single
        # supports on it expanded so far (step_successors)
        self._steps: dict[tuple[int, str], tuple[list[tuple[State, float]], np.ndarray]] = {}
        self._expanded: dict[tuple[int, str], _Expanded] = {}

    # -- placements -------------------------------------------------------------------------
    def placement(self, key: int) -> tuple[float, float, float]:
        return (float(self.px[key]), float(self.py[key]), float(self.pyaw[key]))

    def _evaluate(self, keys: np.ndarray) -> None:
        """Terrain evaluation of the placements not yet evaluated (step_geometry.evaluate_keys): only
        the yaws asked for (the search tries about a third of the yaw set at a position, a few from
        each of several stances)."""
        todo = keys[self._valid[keys] < 0]
        if todo.size == 0:
            return
        todo = np.unique(todo)
        evaluate_keys(todo, self.n_grid, self.params.yaw_count, self.px, self.py, self._cos, self._sin, self._valid,
                      self._friction, self._height, self._diagnosis, *self._sole_half, self.params.friction_margin,
                      self.terrain.kernel_data, self._searches())

    @staticmethod
    def _pool_size(terrain: Terrain, positions: int, sole: tuple[float, float], margin: float) -> int:
        """Room for the range searches of every position at the cloud's mean density (1.5x, at most
        256 MB of address space: a larger map doubles it as it fills), and for one search of the
        whole cloud, always: allocated once (np.empty touches no page until it is written):
        doubling it as it filled took 8 % of a lab plan's search (py-spy)."""
        pts = terrain.points
        if not len(pts):
            return 1 << 16
        area = max(float(np.ptp(pts[:, 0]) * np.ptp(pts[:, 1])), 1e-4)
        reach = math.hypot(sole[0] / 2.0 + margin, sole[1] / 2.0 + margin)
        expected = len(pts) * min(math.pi * reach * reach / area, 1.0)
        return int(max(1 << 16, 2 * len(pts), min(1.5 * positions * expected, 1 << 25)))

    def _searches(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The kept range searches (pool, used, start, length); the pool doubles once more than half of
        it is used, so a call starts with room for at least one search of the whole cloud."""
        if self._search_used[0] > len(self._search_pool) // 2:
            self._search_pool = np.concatenate([self._search_pool, np.empty(len(self._search_pool), np.int64)])
        return self._search_pool, self._search_used, self._search_start, self._search_length

    def reason(self, key: int) -> str:
        """Why the sole at ``key`` cannot be stood on, in words ("" when it can)."""
        self._evaluate(np.array([key]))
        if self._valid[key] == 1:
            return ""
        n, fit, support, slope, roughness = self._diagnosis[key].tolist()
        return self.terrain.reject(int(n), bool(fit), support, slope, roughness)

    def assume_stood_on(self, key: int, radius: float) -> bool:
        """The robot stands on this placement now: accept it even where the camera cannot see under
        the sole (its own feet hide it). Its friction is that of the ground seen within ``radius``
        of it by the terrain's sole rule (Terrain.region_friction), its height the median height
        there (0 when nothing is seen). Returns whether it was assumed (False: judged on its own points)."""
        self._evaluate(np.array([key]))
        if self._valid[key] == 1:
            return False
        n, q = self.terrain.region_friction(self.px[key], self.py[key], radius)
        pts = self.terrain.points
        near = np.hypot(pts[:, 0] - self.px[key], pts[:, 1] - self.py[key]) <= radius if n else np.zeros(0, bool)
        self._valid[key] = 1
        self._friction[key] = q if n else 0.0
        self._height[key] = float(np.median(pts[near, 2])) if n else 0.0
        return True

    def stands_on(self, key: int, friction: float | None = None) -> None:
        """The robot stands on this placement now (a start sole): read its friction on the sole
        alone, without the friction margin. The margin keeps a step from landing beside a slippery
        strip that the cloud's spacing may hide; this sole has landed and holds the robot's weight.
        Read with the margin, a robot halted beside a towel read the towel's border as its own
        ground and was refused every replan, although it stood on wood. Everything else about the
        sole (support, slope, height) is read on the sole alone anyway. Nor does the border of
        zero-friction regions (terrain ``zero_border``) veto it: only what lies under it does. A
        step that lands back on this very placement reads the same: it is ground the robot has
        stood on. ``friction``: what is known of that ground otherwise (the Q the robot's last
        plan read there), taken as is where the sole can be stood on."""
        self._evaluate(np.array([key]))
        if friction is not None:
            if self._valid[key] == 1:
                self._friction[key] = friction
        elif self._valid[key] == 1 and (self.params.friction_margin > 0.0 or self.terrain.params.zero_border > 0.0):
            own = self.terrain.sole_arrays(self.px[key], self.py[key], [self.pyaw[key]], *self.sole, standing=True)
            self._friction[key] = float(own.friction[0])

    def unseen(self, key: int) -> bool:
        """Does the cloud say too little under the sole to judge it: no points, too few to fit
        its plane, or too little of the sole supported on a plane that is flat and smooth
        enough (what the camera has not seen, not what it has seen wrong)? False for a sole it
        can be stood on."""
        self._evaluate(np.array([key]))
        if self._valid[key] == 1:
            return False
        n, fit, support, slope, roughness = self._diagnosis[key].tolist()
        p = self.terrain.params
        return n == 0 or not fit or (support < p.min_support and slope <= p.max_slope and roughness <= p.max_roughness)

    def hold(self, key: int, friction: float, height: float) -> None:
        """Take the placement as stood on, with this Q and height, whatever the cloud shows there
        (planning/plan_check.py: a running plan's sole that is down, or one the map cannot see)."""
        self._valid[key] = 1
        self._friction[key] = friction
        self._height[key] = height
        self._foot_free[key] = -1  # its box was tested at the old height, if at all

    def step_obstruction(self, origin: int, landing: int, left: int, right: int) -> str:
        """Why the swing from placement ``origin`` (NONE: not known) to ``landing``, making the double
        support (left, right), is not clear of the obstacles as the search tests each step (the
        landing sole's box, the swing's sweep, the trunk box); "" when it is."""
        if not self._has_obstacles:
            return ""
        p, g = self.params, self.params.foot_clearance
        keys = np.array([landing], np.int64)
        if not self._boxes.feet_free(keys, self._foot_free, self.px, self.py, self.pyaw, self._height,
                                     self.sole[0] + 2 * g, self.sole[1] + 2 * g, p.obstacle_height, p.swing_height)[0]:
            return "an obstacle stands where the sole lands"
        if origin != NONE and not self._sweeps_free(origin, keys)[0]:
            return "an obstacle stands in the swing's way"
        if not self._trunk_free(left, right):
            return "an obstacle stands in the trunk's way"
        return ""

    def surely_frictionless(self, floor: float) -> np.ndarray:
        """Mask over all keys: the sole's friction rectangle at that grid key surely holds a point
        that by itself gives it a friction ≤ ``floor`` (Terrain.decisive_points; a cell of 5 mm
        wholly inside the rectangle, planning/cell_boxes.py), so no transition puts a sole there.
        Without evaluating the keys: what the relaxed stance graph leaves out per yaw (a node
        beside water is usable turned away from it, not at the yaws the walk needs). False for
        the blind planner (it reads no friction) and for the start and goal keys."""
        out = np.zeros(len(self.px), bool)
        if self.blind_friction is not None or not len(self.terrain.points):
            return out
        pts = self.terrain.points[self.terrain.decisive_points(floor), :2]
        if not len(pts):
            return out
        hl, hw = (h + self.params.friction_margin for h in self._sole_half)
        reach = math.hypot(hl, hw)
        counts = CellCounts.of(pts, 0.005, reach)
        cand = self.terrain.candidates[:, :2]
        near = np.isfinite(cKDTree(pts).query(cand, distance_upper_bound=reach + 0.01)[0])
        nodes = np.flatnonzero(near)
        keys = (nodes[:, None] * self.params.yaw_count + np.arange(self.params.yaw_count)).ravel()
        out[keys] = counts.keys_hold(self.px, self.py, self.pyaw, keys, hl - 1e-9, hw - 1e-9)
        return out

    def support_test(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, object]:
        """(state, geometry, points, grid): planning/support_bound.py's test of the grid keys whose
        sole surely has too few support cells holding a point (the map's edge, holes), as the
        relaxed stance graph runs it on the keys it reaches; ``state`` (by grid key) keeps the
        answers. Without evaluating the keys, like ``surely_frictionless``."""
        data = self.terrain.kernel_data
        n_yaw = self.params.yaw_count
        nodes = self.terrain.candidates[:, :2] if self.n_grid else np.zeros((0, 2))
        reach = math.hypot(*self._sole_half)
        state = support_state(nodes, n_yaw, self.terrain.points[:, :2], reach)
        return (state, support_geometry(*self._sole_half, data.support_cell, data.min_support, n_yaw),
                data.points, data.grid)

    def surely_unsupported(self) -> np.ndarray:
        """Mask over all keys: ``support_test`` run on every grid key near an edge or a hole (False
        for the others and for the start and goal keys)."""
        out = np.zeros(len(self.px), bool)
        if not self.n_grid or not len(self.terrain.points):
            return out
        state, geometry, points, grid = self.support_test()
        out[:self.n_grid] = surely_unsupported(np.arange(self.n_grid), state, self.px, self.py, self.pyaw, geometry,
                                               points, grid)
        return out

    def contact_ok(self, key: int) -> bool:
        self._evaluate(np.array([key]))
        return bool(self._valid[key] == 1)

    def friction(self, key: int) -> float:
        """Q under the sole (the blind planner's assumed friction where it plans blind)."""
        self._evaluate(np.array([key]))
        return self.blind_friction if self.blind_friction is not None else float(self._friction[key])

    def true_friction(self, key: int) -> float:
        self._evaluate(np.array([key]))
        return float(self._friction[key])

    def height(self, key: int) -> float:
        self._evaluate(np.array([key]))
        return float(self._height[key])

    def placement_heights(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per grid node (candidate index): whether a sole can be placed there at some yaw of the
        set (the terrain test, and its swing foot's box free of obstacles), and the least and the
        greatest height of those placements (inf / -inf where none). Every yaw is evaluated (and
        kept for the search, which evaluates the keys it meets)."""
        n_yaw = self.params.yaw_count
        keys = (np.asarray(nodes, dtype=np.int64)[:, None] * n_yaw + np.arange(n_yaw)).ravel()
        self._evaluate(keys)
        ok = self._valid[keys] == 1
        if self._has_obstacles and ok.any():
            clear, p = self.params.foot_clearance, self.params
            at = np.flatnonzero(ok)
            free = self._boxes.feet_free(keys[at], self._foot_free, self.px, self.py, self.pyaw, self._height,
                                         self.sole[0] + 2 * clear, self.sole[1] + 2 * clear, p.obstacle_height,
                                         p.swing_height)
            ok[at[~free]] = False
        h = self._height[keys].reshape(-1, n_yaw)
        ok = ok.reshape(-1, n_yaw)
        return ok.any(axis=1), np.where(ok, h, np.inf).min(axis=1), np.where(ok, h, -np.inf).max(axis=1)

    # -- obstacle boxes -----------------------------------------------------------------------
    @property
    def obstacle_boxes(self) -> ObstacleBoxes:
        """The terrain's obstacle points (above ``obstacle_height``), ready for box tests."""
        return self._boxes

    def _trunk_free(self, left: int, right: int) -> bool:
        return bool(self._trunks_free(np.array([left]), np.array([right]))[0])

    def _trunks_free(self, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """Mask over the double supports (left[i], right[i]): the trunk box above them is free."""
        return self._boxes.trunks_free(left, right, self.px, self.py, self.pyaw, self._height, self.params.trunk_box)

    def _sweeps_free(self, origin: int, keys: np.ndarray) -> np.ndarray:
        """Mask over ``keys``: the swing from placement ``origin`` to each clears the obstacles
        ``obstacle_height`` to ``swing_height`` up (the whole-body swing's height, config/wholebody.yaml),
        the sole grown by the clearance."""
        p = self.params
        return self._boxes.sweeps_free(np.full(keys.size, origin), keys, self.px, self.py, self.pyaw, self._height,
                                       self._swept_half, p.obstacle_height, p.swing_height)

    def _single_supports(self, stances: np.ndarray, origins: np.ndarray, side: str) -> np.ndarray:
        """The state entries of the ``side`` sole lifted from ``origins[i]`` beside ``stances[i]``:
        NONE where every swing from there beside that stance is clear (the box bounding the origin
        sole and the landing region is free), else ``lifted(origin)``: its landings are then
        checked on their exact sweeps."""
        if not self._has_obstacles:
            return np.full(stances.size, NONE, np.int64)
        clear = self._boxes.hulls_free(stances, origins, self.px, self.py, self.pyaw, self._landing_region[side],
                                       self._swept_half)
        return np.where(clear, NONE, -2 - origins)

    # -- feasibility of a double support --------------------------------------------------------
    def _step_ok(self, stance: int, keys: np.ndarray, new_side: str) -> np.ndarray:
        """Mask of ``keys`` (placements of the ``new_side`` sole) in the reach region of the stance
        sole (given for the left sole relative to the right one, mirrored) whose sole keeps
        ``foot_clearance`` from it (corner and edge points of each rectangle tested against the
        other, grown by the clearance): planning/step_geometry.py."""
        yaw = self.pyaw[stance]
        g = self.params.foot_clearance
        return step_mask(stance, keys, self.px, self.py, self.pyaw, self._cos, self._sin, math.cos(yaw), math.sin(yaw),
                         1.0 if new_side == "l" else -1.0, self._reach, self._probe,
                         self.sole[0] / 2.0 + g, self.sole[1] / 2.0 + g)

    def placements_for(self, stance: int, new_side: str) -> np.ndarray:
        """Keys where the ``new_side`` sole may be put next to the ``stance`` sole (all checks but
        the oracle): the candidates within reach of the stance position (one range search per
        position, cached), then step_geometry.landing_keys."""
        pos = stance // self.params.yaw_count if stance < self.n_grid else stance
        near = self._near.get(pos)
        if near is None:
            near = self._near[pos] = self.terrain.candidates_near(self.px[stance], self.py[stance],
                                                                  self._reach_radius).astype(np.int64)
        yaw = self._pose[stance][2]
        g = self.params.foot_clearance
        keys = landing_keys(stance, near, self.yaws, self.n_grid, self._extra, self.px, self.py, self.pyaw,
                            self._cos, self._sin, math.cos(yaw), math.sin(yaw), 1.0 if new_side == "l" else -1.0,
                            self._reach, self._probe, self.sole[0] / 2.0 + g, self.sole[1] / 2.0 + g, self._valid,
                            self._friction, self._height, self._diagnosis, *self._sole_half,
                            self.params.friction_margin, self.terrain.kernel_data, self._searches())
        if not self._has_obstacles:
            return keys
        clear, p = self.params.foot_clearance, self.params
        return keys[self._boxes.feet_free(keys, self._foot_free, self.px, self.py, self.pyaw, self._height,
                                          self.sole[0] + 2 * clear, self.sole[1] + 2 * clear, p.obstacle_height,
                                          p.swing_height)]

    def can_step_from(self, s: State, lifted: int | None = None, friction: float | None = None) -> bool:
        """Might the double support ``s`` lift a sole (side ``lifted``, 0 left / 1 right, when
        given) and land it anywhere? False proves that no plan leaves ``s``: the swing sweeps, the
        trunk and the lift after the landing are left out, so a True may still have no step.
        ``friction``: read every sole at this friction instead of the graph's (the blind planner's
        value tells a robot boxed in by slippery ground from one boxed in by its reach).

        Why: a replan from a stance that the new map boxes in (a towel dropped beside the foot the
        robot just put down) is refused here in milliseconds instead of after the heuristic's
        set-up and a blind plan for the reason, and while the robot walks the time of that answer
        decides whether it can still halt before that stance."""
        left, right = s
        q = min(self.friction(left), self.friction(right)) if friction is None else friction
        on_left, on_right = self.oracle.lift_costs(self._pose[left], self._pose[right], q)
        for stance, side, lift, lifted_side in ((left, "r", on_left, 1), (right, "l", on_right, 0)):
            if lift == math.inf or (lifted is not None and lifted != lifted_side):
                continue
            keys = self.placements_for(stance, side)
            if keys.size == 0:
                continue
            fr = self._friction[keys] if friction is None else np.full(keys.size, friction)
            fr = np.minimum(fr, self.friction(stance) if friction is None else friction)
            costs = self.oracle.placement_costs(self._pose[stance], "l" if side == "r" else "r", self._poses[keys], fr)
            if np.isfinite(costs).any():
                return True
        return False

    def double_support_ok(self, left: int, right: int) -> bool:
        """Is (left, right) a feasible double support (used to check the start and goal stances)?
        Either sole may have been the one placed: the reach region is not its own inverse, and a
        stance the search made by placing the right sole (a replan's start, mid-walk) has the right
        sole in reach of the left one, not necessarily the other way round."""
        if not (self.contact_ok(left) and self.contact_ok(right)):
            return False
        ok = self._step_ok(right, np.array([left]), "l")[0] or self._step_ok(left, np.array([right]), "r")[0]
        return bool(ok and self._trunk_free(left, right))

    # -- the graph ------------------------------------------------------------------------------
    def transition(self, s: State, t: State) -> TransitionCost | None:
        keys = {k for k in (*s, *t) if k >= 0}
        q = min(self.friction(k) for k in keys)
        p = [None if k < 0 else self._pose[k] for k in (*s, *t)]
        return self.oracle.transition(p[0], p[1], p[2], p[3], q)

    def _placements_with_friction(self, stance: int, side: str, origin: int) -> tuple[np.ndarray, np.ndarray,
                                                                                       np.ndarray]:
        """``placements_for``'s keys that the swing from ``origin`` (NONE: an open stance, any swing
        is clear) reaches clear of obstacles, the friction of each double support they make (the
        lower sole's) and their (x, y, yaw) rows."""
        keys = self.placements_for(stance, side)
        if origin != NONE and keys.size:
            keys = keys[self._sweeps_free(origin, keys)]
        fr = np.full(keys.size, self.blind_friction) if self.blind_friction is not None else self._friction[keys]
        fr = np.minimum(fr, self.friction(stance))
        return keys, fr, self._poses[keys]

    def successors(self, s: State) -> list[tuple[State, float]]:
        """(next state, cost) pairs. Not kept: only about a tenth of the calls repeat a state (the
        anytime searches re-expand few), and keeping them took 40 % more memory on a 2 m search."""
        left, right = s
        if left >= 0 and right >= 0:  # lift either foot: the contacts of both stances are s's
            q = min(self.friction(left), self.friction(right))
            on_left, on_right = self.oracle.lift_costs(self._pose[left], self._pose[right], q)
            out = []
            if on_left != math.inf:  # on the left sole: the right one swings beside it
                out.append(((left, int(self._single_supports(np.array([left]), np.array([right]), "r")[0])), on_left))
            if on_right != math.inf:
                out.append(((int(self._single_supports(np.array([right]), np.array([left]), "l")[0]), right), on_right))
            return out
        stance, side, origin = (left, "r", origin_of(right)) if left >= 0 else (right, "l", origin_of(left))
        keys, fr, new = self._placements_with_friction(stance, side, origin)
        if keys.size == 0:
            return []
        costs = self.oracle.placement_costs(self._pose[stance], "l" if side == "r" else "r", new, fr)
        finite = costs != math.inf
        keys, costs = keys[finite].tolist(), costs[finite].tolist()
        out = [((stance, k), c) for k, c in zip(keys, costs)] if side == "r" else \
            [((k, stance), c) for k, c in zip(keys, costs)]
        if not self._has_obstacles or not out:
            return out
        free = self._trunks_free(np.array([t[0] for t, _ in out]), np.array([t[1] for t, _ in out])).tolist()
        return [e for e, ok in zip(out, free) if ok]

    def step_successors(self, s: State, at_goal: tuple[np.ndarray, np.ndarray],
                        g: float | None = None) -> list[tuple[State, float]]:
        """``successors`` with the double supports between steps folded in (the search the planner runs).

        A double support reached by placing a sole has two successors: lift the sole just placed,
        which returns to the single support it came from at a positive cost (never on a shortest
        path), or lift the other one. So a single support's successors here are the single supports
        one whole step on (place, then lift the old stance sole: cost place + lift), and the double
        supports where both soles are at their goals (``at_goal``: per side, a mask over all keys;
        the same arrays for every call on one graph), where the search ends. Every other double
        support (the start) keeps ``successors``. Shortest paths are the same as ``successors``'
        (``unfold`` gives back their double supports), with ~20x fewer expansions: the ones the
        search spent on a double support's two lifts, one at a time.

        Near obstacles the single supports of one stance sole differ only by where their swing
        began, which rules out some landings: their successors and costs are the stance's, kept,
        less those. Given the state's ``g`` (ara_star's ``successors_take_g``), a state is
        dominated, and yields nothing, when a state of the same stance sole was expanded before at
        no larger g with every landing it has: expanding it could lower no g.
        """
        left, right = s
        if left >= 0 and right >= 0:
            return self.successors(s)
        stance, side, origin = (left, "r", origin_of(right)) if left >= 0 else (right, "l", origin_of(left))
        if not self._has_obstacles:
            return _pairs(*self._step_entries(stance, side, at_goal)[1:])
        seen = self._expanded.get((stance, side)) if g is not None else None
        if seen is not None and seen.full_g <= g:
            return []  # dominated by a state here with every landing (known before the sweeps)
        steps = self._steps.get((stance, side))
        if steps is None:  # kept: the single supports on this sole, one per swing origin, expand it again
            steps = self._steps[(stance, side)] = self._step_entries(stance, side, at_goal)
        keys, left_keys, right_keys, cost = steps
        clear = None if origin == NONE else self._sweeps_free(origin, keys)
        if clear is not None and clear.all():
            clear = None
        if g is not None:
            if seen is None:
                seen = self._expanded[(stance, side)] = _Expanded(keys.size)
            if seen.dominated(g, clear):
                return []
            seen.add(g, clear)
        if clear is None:
            return _pairs(left_keys, right_keys, cost)
        return _pairs(left_keys[clear], right_keys[clear], cost[clear])

    def _step_entries(self, stance: int, side: str, at_goal: tuple[np.ndarray, np.ndarray]
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The folded steps from the single support on ``stance`` with the ``side`` sole lifted,
        for any swing origin (the sweeps are the caller's): the keys where the sole lands, and per
        step the next state's left and right entries and the cost."""
        keys, fr, new = self._placements_with_friction(stance, side, NONE)
        if keys.size == 0:
            return keys, keys, keys, np.zeros(0)
        place, lift = self.oracle.step_costs(self._pose[stance], "l" if side == "r" else "r", new, fr)
        new_side = 1 if side == "r" else 0
        goal = at_goal[new_side][keys] if at_goal[1 - new_side][stance] else np.zeros(keys.size, bool)
        keep = np.isfinite(place) & (goal | np.isfinite(lift))
        keys, place, lift, goal = keys[keep], place[keep], lift[keep], goal[keep]
        # the old stance sole lifts next (unless the goal is reached), beside the one just placed
        air = np.full(keys.size, NONE, np.int64)
        if self._has_obstacles and keys.size:
            stance_keys = np.full(keys.size, stance)
            free = self._trunks_free(stance_keys, keys) if side == "r" else self._trunks_free(keys, stance_keys)
            keys, place, lift, goal = keys[free], place[free], lift[free], goal[free]
            air = self._single_supports(keys, np.full(keys.size, stance), "l" if side == "r" else "r")
        other = np.where(goal, stance, air)  # a goal double support, or the old stance sole in the air
        cost = np.where(goal, place, place + lift)
        return (keys, other, keys, cost) if side == "r" else (keys, keys, other, cost)

    @staticmethod
    def unfold(path: list[State]) -> list[State]:
        """A ``step_successors`` path with its folded double supports put back: between single
        supports on the left sole a and the right sole b, the double support (a, b). A lifted
        sole is NONE in the result, wherever the search kept its lift-off."""
        path = [(max(a, NONE), max(b, NONE)) for a, b in path]
        out: list[State] = []
        for i, s in enumerate(path):
            out.append(s)
            if i + 1 < len(path):
                t = path[i + 1]
                if (s[0] == NONE) != (s[1] == NONE) and (t[0] == NONE) != (t[1] == NONE):
                    out.append((s[0], t[1]) if s[0] != NONE else (t[0], s[1]))
        return out
