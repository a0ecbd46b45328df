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
index past those for the exact start/goal placements) or -1 when that foot is not in contact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from friction_walk.planning.config import StanceParams
from friction_walk.planning.obstacle_boxes import ObstacleBoxes, swing_passing_zone
from friction_walk.planning.oracle import Oracle, TransitionCost
from friction_walk.planning.step_geometry import evaluate_keys, landing_keys, step_mask
from friction_walk.planning.terrain import Terrain

State = tuple[int, int]
NONE = -1


@dataclass(frozen=True)
class Placement:
    x: float
    y: float
    yaw: float


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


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
        zx0, zx1, zy0, zy1 = swing_passing_zone(reach, self._swept_half)
        self._passing_zone = {"r": (zx0, zx1, zy0, zy1), "l": (zx0, zx1, -zy1, -zy0)}  # by the swing sole's side
        # Python mirrors for the per-expansion paths (numpy scalar indexing costs ~10x a list's)
        self._pose = list(zip(xs.tolist(), ys.tolist(), yaws.tolist()))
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
        self._search_pool = np.empty(max(1 << 16, 2 * len(terrain.points)), np.int64)  # one search fits, always
        self._search_used = np.zeros(1, np.int64)
        self._sole_half = terrain.sole_half_sizes(sole[0], sole[1], params.friction_margin)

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

    # -- obstacle boxes -----------------------------------------------------------------------
    def _trunk_free(self, left: int, right: int) -> bool:
        return bool(self._trunks_free(np.array([left]), np.array([right]))[0])

    def _trunks_free(self, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """Mask over the double supports (left[i], right[i]): the trunk box above them is free."""
        return self._boxes.trunks_free(left, right, self.px, self.py, self.pyaw, self._height, self.params.trunk_box)

    def _landing_free(self, stance: int, keys: np.ndarray, side: str) -> np.ndarray:
        """Mask over ``keys`` (the ``side`` sole's next placements beside ``stance``): the second
        half of the swing there, from the zone it passes beside the stance sole to where it lands,
        is clear (obstacle_boxes.swing_passing_zone; ``_lifts_free`` checks the first half)."""
        p = self.params
        return self._boxes.hulls_free(np.full(keys.size, stance), keys, self.px, self.py, self.pyaw, self._height,
                                      self._passing_zone[side], self._swept_half, p.obstacle_height, p.swing_height)

    def _lifts_free(self, stances: np.ndarray, lifted: np.ndarray, side: str) -> np.ndarray:
        """Mask over the pairs (stances[i], lifted[i]): lifting the ``side`` sole at ``lifted[i]``
        beside the sole at ``stances[i]``, the first half of its swing, up to the zone it passes
        beside that sole, is clear."""
        p = self.params
        return self._boxes.hulls_free(stances, lifted, self.px, self.py, self.pyaw, self._height,
                                      self._passing_zone[side], self._swept_half, p.obstacle_height, p.swing_height)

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

    def double_support_ok(self, left: int, right: int) -> bool:
        """Is (left, right) a feasible double support (used to check the start and goal stances)?"""
        if not (self.contact_ok(left) and self.contact_ok(right)):
            return False
        ok = self._step_ok(right, np.array([left]), "l")[0]
        return bool(ok and self._trunk_free(left, right))

    # -- the graph ------------------------------------------------------------------------------
    def transition(self, s: State, t: State) -> TransitionCost | None:
        keys = {k for k in (*s, *t) if k != NONE}
        q = min(self.friction(k) for k in keys)
        p = [None if k == NONE else self._pose[k] for k in (*s, *t)]
        return self.oracle.transition(p[0], p[1], p[2], p[3], q)

    def _placements_with_friction(self, stance: int, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``placements_for``'s keys, the friction of each double support they make (the lower sole's)
        and their (x, y, yaw) rows."""
        keys = self.placements_for(stance, side)
        if self._has_obstacles and keys.size:
            keys = keys[self._landing_free(stance, keys, side)]
        fr = np.full(keys.size, self.blind_friction) if self.blind_friction is not None else self._friction[keys]
        fr = np.minimum(fr, self.friction(stance))
        return keys, fr, self._poses[keys]

    def successors(self, s: State) -> list[tuple[State, float]]:
        """(next state, cost) pairs. Not kept: only about a tenth of the calls repeat a state (the
        anytime searches re-expand few), and keeping them took 40 % more memory on a 2 m search."""
        left, right = s
        if left != NONE and right != NONE:  # lift either foot: the contacts of both stances are s's
            q = min(self.friction(left), self.friction(right))
            on_left, on_right = self.oracle.lift_costs(self._pose[left], self._pose[right], q)
            if self._has_obstacles:  # the lifted sole's swing must clear the obstacles beside the stance
                ends = np.array([left]), np.array([right])
                if on_left != math.inf and not self._lifts_free(ends[0], ends[1], "r")[0]:
                    on_left = math.inf
                if on_right != math.inf and not self._lifts_free(ends[1], ends[0], "l")[0]:
                    on_right = math.inf
            out = []
            if on_left != math.inf:
                out.append(((left, NONE), on_left))
            if on_right != math.inf:
                out.append(((NONE, right), on_right))
            return out
        stance, side = (left, "r") if left != NONE else (right, "l")
        keys, fr, new = self._placements_with_friction(stance, side)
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

    def step_successors(self, s: State, at_goal: tuple[np.ndarray, np.ndarray]) -> list[tuple[State, float]]:
        """``successors`` with the double supports between steps folded in (the search the planner runs).

        A double support reached by placing a sole has two successors: lift the sole just placed,
        which returns to the single support it came from at a positive cost (never on a shortest
        path), or lift the other one. So a single support's successors here are the single supports
        one whole step on (place, then lift the old stance sole: cost place + lift), and the double
        supports where both soles are at their goals (``at_goal``: per side, a mask over all keys),
        where the search ends. Every other double support (the start) keeps ``successors``. Shortest
        paths are the same as ``successors``' (``unfold`` gives back their double supports), with ~20x
        fewer expansions: the ones the search spent on a double support's two lifts, one at a time.
        """
        left, right = s
        if left != NONE and right != NONE:
            return self.successors(s)
        stance, side = (left, "r") if left != NONE else (right, "l")
        keys, fr, new = self._placements_with_friction(stance, side)
        if keys.size == 0:
            return []
        place, lift = self.oracle.step_costs(self._pose[stance], "l" if side == "r" else "r", new, fr)
        new_side = 1 if side == "r" else 0
        if not at_goal[1 - new_side][stance] and not self._has_obstacles:  # most expansions: one step on
            keep = np.isfinite(place) & np.isfinite(lift)
            keys, cost = keys[keep].tolist(), (place[keep] + lift[keep]).tolist()
            return [((NONE, k), c) for k, c in zip(keys, cost)] if side == "r" else \
                [((k, NONE), c) for k, c in zip(keys, cost)]
        goal = at_goal[new_side][keys] if at_goal[1 - new_side][stance] else np.zeros(keys.size, bool)
        keep = np.isfinite(place) & (goal | np.isfinite(lift))
        keys, place, lift, goal = keys[keep], place[keep], lift[keep], goal[keep]
        if self._has_obstacles and keys.size:
            stance_keys = np.full(keys.size, stance)
            free = self._trunks_free(stance_keys, keys) if side == "r" else self._trunks_free(keys, stance_keys)
            # the old stance sole lifts next (unless the goal is reached): its swing's first half
            free &= goal | self._lifts_free(keys, stance_keys, "l" if side == "r" else "r")
            keys, place, lift, goal = keys[free], place[free], lift[free], goal[free]
        out = []
        for k, p, c, g in zip(keys.tolist(), place.tolist(), lift.tolist(), goal.tolist()):
            ds = (stance, k) if side == "r" else (k, stance)
            if g:
                out.append((ds, p))
            else:
                out.append((((NONE, k) if side == "r" else (k, NONE)), p + c))
        return out

    @staticmethod
    def unfold(path: list[State]) -> list[State]:
        """A ``step_successors`` path with its folded double supports put back: between single
        supports on the left sole a and the right sole b, the double support (a, b)."""
        out: list[State] = []
        for i, s in enumerate(path):
            out.append(s)
            if i + 1 < len(path):
                t = path[i + 1]
                if (s[0] == NONE) != (s[1] == NONE) and (t[0] == NONE) != (t[1] == NONE):
                    out.append((s[0], t[1]) if s[0] != NONE else (t[0], s[1]))
        return out
