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
from scipy.spatial import cKDTree

from friction_walk.planning.config import StanceParams
from friction_walk.planning.oracle import Oracle, TransitionCost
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
        self.reasons: dict[int, str] = {}
        self.extra_keys = list(range(self.n_grid, n))
        self._cand_tree = cKDTree(cand[:, :2]) if len(cand) else None
        reach = params.reach
        self._reach_radius = math.hypot(max(abs(reach.x[0]), abs(reach.x[1])), reach.y[1])
        obstacle = terrain.points[terrain.points[:, 2] > params.obstacle_height] if len(terrain.points) else np.zeros((0, 3))
        self._obstacles = obstacle
        self._obstacle_tree = cKDTree(obstacle[:, :2]) if len(obstacle) else None
        self._foot_free = np.full(n, -1, np.int8)

    # -- placements -------------------------------------------------------------------------
    def placement(self, key: int) -> tuple[float, float, float]:
        return (float(self.px[key]), float(self.py[key]), float(self.pyaw[key]))

    def _evaluate(self, keys: np.ndarray) -> None:
        """Terrain evaluation of the placements not yet evaluated (by candidate, all needed yaws at once)."""
        todo = keys[self._valid[keys] < 0]
        if todo.size == 0:
            return
        length, width = self.sole
        for k in todo:
            if self._valid[k] >= 0:
                continue
            c = self.terrain.evaluate_foot(self.px[k], self.py[k], self.pyaw[k], length, width)
            ok = c.valid
            self._valid[k] = 1 if ok else 0
            if ok and self.params.friction_margin > 0:  # friction over the sole grown by the margin
                g = 2.0 * self.params.friction_margin
                grown = self.terrain.evaluate_foot(self.px[k], self.py[k], self.pyaw[k], length + g, width + g)
                c = grown if np.isfinite(grown.friction) and grown.friction < c.friction else c
            self._friction[k] = c.friction if np.isfinite(c.friction) else 0.0
            self._height[k] = c.height if np.isfinite(c.height) else 0.0
            if not ok:
                self.reasons[int(k)] = c.reason

    def assume_stood_on(self, key: int, radius: float) -> None:
        """The robot stands on this placement now: accept it even where the camera cannot see under
        the sole (its own feet hide it). Its friction is the lowest quantile seen within ``radius``
        of it, its height the median height there (0 when nothing is seen)."""
        self._evaluate(np.array([key]))
        if self._valid[key] == 1:
            return
        pts, fr = self.terrain.points, self.terrain.friction
        near = np.hypot(pts[:, 0] - self.px[key], pts[:, 1] - self.py[key]) <= radius if len(pts) else np.zeros(0, bool)
        self._valid[key] = 1
        self._friction[key] = float(fr[near].min()) if near.any() else 0.0
        self._height[key] = float(np.median(pts[near, 2])) if near.any() else 0.0
        self.reasons.pop(int(key), None)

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
    def _box_free(self, cx: float, cy: float, yaw: float, length: float, width: float, z0: float, z1: float) -> bool:
        if self._obstacle_tree is None:
            return True
        idx = self._obstacle_tree.query_ball_point([cx, cy], math.hypot(length, width) / 2.0)
        if not idx:
            return True
        p = self._obstacles[idx]
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = p[:, 0] - cx, p[:, 1] - cy
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        inside = (np.abs(lx) <= length / 2) & (np.abs(ly) <= width / 2) & (p[:, 2] >= z0) & (p[:, 2] <= z1)
        return not bool(inside.any())

    def _foot_box_free(self, key: int) -> bool:
        if self._foot_free[key] < 0:
            clear = self.params.foot_clearance
            h = self._height[key]
            free = self._box_free(self.px[key], self.py[key], self.pyaw[key], self.sole[0] + 2 * clear,
                                  self.sole[1] + 2 * clear, h + self.params.obstacle_height, h + self.params.swing_height)
            self._foot_free[key] = 1 if free else 0
        return bool(self._foot_free[key])

    def _trunk_free(self, left: int, right: int) -> bool:
        if self._obstacle_tree is None:
            return True
        length, width, height, bottom = self.params.trunk_box
        cx = (self.px[left] + self.px[right]) / 2.0
        cy = (self.py[left] + self.py[right]) / 2.0
        yaw = math.atan2(math.sin(self.pyaw[left]) + math.sin(self.pyaw[right]),
                         math.cos(self.pyaw[left]) + math.cos(self.pyaw[right]))
        z = (self._height[left] + self._height[right]) / 2.0
        return self._box_free(cx, cy, yaw, length, width, z + bottom, z + bottom + height)

    # -- feasibility of a double support --------------------------------------------------------
    def _in_reach(self, stance: int, keys: np.ndarray, new_side: str) -> np.ndarray:
        """Mask of ``keys`` (placements of the ``new_side`` sole) reachable from the stance sole."""
        reach = self.params.reach
        c, s = math.cos(self.pyaw[stance]), math.sin(self.pyaw[stance])
        dx, dy = self.px[keys] - self.px[stance], self.py[keys] - self.py[stance]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        if new_side == "r":
            ly = -ly  # the region is given for the left sole relative to the right one
        dyaw = _wrap(self.pyaw[keys] - self.pyaw[stance]) * (1.0 if new_side == "l" else -1.0)
        return ((lx >= reach.x[0]) & (lx <= reach.x[1]) & (ly >= reach.y[0]) & (ly <= reach.y[1])
                & (dyaw >= reach.yaw[0]) & (dyaw <= reach.yaw[1]))

    def _soles_apart(self, stance: int, keys: np.ndarray) -> np.ndarray:
        """Mask of ``keys`` whose sole keeps ``foot_clearance`` from the stance sole (corner and edge
        points of each rectangle tested against the other, grown by the clearance)."""
        hl, hw = self.sole[0] / 2.0, self.sole[1] / 2.0
        g = self.params.foot_clearance
        probe = np.array([[hl, hw], [hl, -hw], [-hl, hw], [-hl, -hw], [hl, 0], [-hl, 0], [0, hw], [0, -hw], [0, 0]])

        def inside(ax, ay, ayaw, bx, by, byaw):
            # probe points of rectangles B (arrays) in the frame of rectangle A (arrays), test inside A grown by g
            cb, sb = np.cos(byaw)[:, None], np.sin(byaw)[:, None]
            wx = bx[:, None] + cb * probe[:, 0] - sb * probe[:, 1]
            wy = by[:, None] + sb * probe[:, 0] + cb * probe[:, 1]
            ca, sa = np.cos(ayaw)[:, None], np.sin(ayaw)[:, None]
            dx, dy = wx - ax[:, None], wy - ay[:, None]
            lx, ly = ca * dx + sa * dy, -sa * dx + ca * dy
            return ((np.abs(lx) <= hl + g) & (np.abs(ly) <= hw + g)).any(axis=1)

        n = len(keys)
        sx, sy, syaw = (np.full(n, v) for v in (self.px[stance], self.py[stance], self.pyaw[stance]))
        kx, ky, kyaw = self.px[keys], self.py[keys], self.pyaw[keys]
        return ~(inside(sx, sy, syaw, kx, ky, kyaw) | inside(kx, ky, kyaw, sx, sy, syaw))

    def _placements_near(self, stance: int) -> np.ndarray:
        if self._cand_tree is None:
            grid = np.zeros(0, int)
        else:
            idx = np.array(self._cand_tree.query_ball_point([self.px[stance], self.py[stance]], self._reach_radius), int)
            grid = (idx[:, None] * self.params.yaw_count + np.arange(self.params.yaw_count)).ravel()
        return np.concatenate([grid, np.array(self.extra_keys, int)])

    def placements_for(self, stance: int, new_side: str) -> np.ndarray:
        """Keys where the ``new_side`` sole may be put next to the ``stance`` sole (all checks but the oracle)."""
        keys = self._placements_near(stance)
        keys = keys[self._in_reach(stance, keys, new_side)]
        keys = keys[self._soles_apart(stance, keys)]
        self._evaluate(keys)
        keys = keys[self._valid[keys] == 1]
        return np.array([k for k in keys if self._foot_box_free(int(k))], int)

    def double_support_ok(self, left: int, right: int) -> bool:
        """Is (left, right) a feasible double support (used to check the start and goal stances)?"""
        if not (self.contact_ok(left) and self.contact_ok(right)):
            return False
        ok = self._in_reach(right, np.array([left]), "l")[0] and self._soles_apart(right, np.array([left]))[0]
        return bool(ok and self._trunk_free(left, right))

    # -- the graph ------------------------------------------------------------------------------
    def transition(self, s: State, t: State) -> TransitionCost | None:
        keys = {k for k in (*s, *t) if k != NONE}
        q = min(self.friction(k) for k in keys)
        p = [None if k == NONE else self.placement(k) for k in (*s, *t)]
        return self.oracle.transition(p[0], p[1], p[2], p[3], q)

    def successors(self, s: State):
        left, right = s
        if left != NONE and right != NONE:
            for t in ((left, NONE), (NONE, right)):
                tc = self.transition(s, t)
                if tc is not None:
                    yield t, tc.cost
            return
        stance, side = (left, "r") if left != NONE else (right, "l")
        keys = self.placements_for(stance, side)
        if keys.size == 0:
            return
        fr = np.full(keys.size, self.blind_friction) if self.blind_friction is not None else self._friction[keys]
        fr = np.minimum(fr, self.friction(stance))
        new = np.stack([self.px[keys], self.py[keys], self.pyaw[keys]], axis=1)
        costs = self.oracle.placement_costs(self.placement(stance), "l" if side == "r" else "r", new, fr)
        for k, c in zip(keys.tolist(), costs.tolist()):
            if c == math.inf:
                continue
            t = (stance, k) if side == "r" else (k, stance)
            if self._trunk_free(t[0], t[1]):
                yield t, c
