"""The footstep planner's terrain-aware bound of the cost to go: a Dijkstra from each goal sole
over the positions a sole could stand on (issue 18's "obstacles and friction" table).

Why: eq. (5) counts steps along the straight line to the goal, so a detour around a box or a
puddle, or a walk over ground that only slow steps can cross, looks as cheap to it as the open
floor, and the search expands every state the straight line makes look promising before it
believes the detour. Here each sole walks its own shortest route on the relaxed problem:

- nodes: the terrain's candidate positions and the start and goal soles; a node is usable when a
  sole there could stand (points under it and a friction upper bound above the oracle's floor, the
  no-plan proof's test), else it is a wall;
- a hop from i to j is one movement of that sole (travel |i - j| ≤ the longest a sole can travel in
  one step cycle) and costs at least ``MovementBound.movement`` at that travel, with the friction
  levels of i (the lift) and j (the placement); nodes within the goal tolerance cost 0 to go.

Every plan moves each sole along usable nodes by such hops, so D(side)(node) never exceeds what
that sole's moves still cost, and the sum over the two soles never exceeds the cost to go (each
movement is one sole's). In single support the lifted sole's lift is paid; what is left of its
movement is a placement within reach of the stance sole, then its own route from there.
"""

from __future__ import annotations

import math
from array import array

import numba as nb
import numpy as np

from friction_walk.planning.array_heap import new_indexed_heap, pop_indexed, push_or_lower
from friction_walk.planning.lookup import float_table, int_table, unknown_floats
from friction_walk.planning.movement_bound import MovementBound
from friction_walk.planning.reachability import buckets as _buckets, rectangle_cells


@nb.njit(cache=True)
def cost_to_go(x, y, level, source, max_travel, step, movement, target=-1, stop_factor=1.03, goal=(0.0, 0.0, -1.0)):
    """D[i]: least Σ movement[hop travel bin, level of the hop's start, level of its end] over
    chains of usable nodes (level ≥ 0) from i to a ``source`` node (D = 0 there); inf if none.

    With a ``target`` node (the sole's start), an A* toward it (consistent: the least cost per
    metre of any hop, ``hop_rate``, times the distance to the target) that stops once the target
    is settled and the frontier's f passes ``stop_factor`` × its cost: a node not settled then
    costs at least the frontier's f less its heuristic, and at least eq. (5)'s count of the hops
    to ``goal`` = (x, y, tolerance) at the least cost of a movement (the larger of the two), a
    lower bound still (the planner asks about nodes near the walk; the rest of a large map is
    never searched)."""
    n = len(x)
    dist = np.full(n, np.inf)
    if n == 0:
        return dist
    rate = hop_rate(movement, step) if target >= 0 else 0.0
    tx, ty = (x[target], y[target]) if target >= 0 else (0.0, 0.0)
    cx, cy, order, start, nx, ny, _, _ = _buckets(x, y, max_travel)
    hk, hv, where = new_indexed_heap(n, n + 16)
    size = 0
    for i in range(n):
        if source[i] and level[i] >= 0:
            dist[i] = 0.0
            hk, hv, size = push_or_lower(hk, hv, where, size, rate * math.hypot(x[i] - tx, y[i] - ty), i)
    n_bins = movement.shape[0]
    r2 = max_travel * max_travel
    closed = np.zeros(n, np.bool_)
    frontier = np.inf
    while size > 0:
        f, j, size = pop_indexed(hk, hv, where, size)
        if target >= 0 and closed[target] and f > stop_factor * dist[target]:
            frontier = f
            break
        closed[j] = True
        d = dist[j]
        lj = level[j]
        for ix in range(max(cx[j] - 1, 0), min(cx[j] + 2, nx)):
            for iy in range(max(cy[j] - 1, 0), min(cy[j] + 2, ny)):
                c = ix * ny + iy
                for t in range(start[c], start[c + 1]):
                    i = order[t]
                    li = level[i]
                    if li < 0 or i == j:
                        continue
                    dd = (x[i] - x[j]) ** 2 + (y[i] - y[j]) ** 2
                    if dd > r2:
                        continue
                    b = int(math.sqrt(dd) / step)
                    if b >= n_bins:
                        continue
                    nd = d + movement[b, li, lj]  # the sole moves i -> j: lifted at i, placed at j
                    if nd < dist[i]:
                        dist[i] = nd
                        if not closed[i]:  # settled: lowered by round-off only, as a lazy heap would leave it
                            key = nd + rate * math.hypot(x[i] - tx, y[i] - ty)
                            hk, hv, size = push_or_lower(hk, hv, where, size, key, i)
    if frontier < np.inf:  # stopped early: f* ≥ the frontier's f for every node not settled
        cheapest = movement.min()
        for i in range(n):
            if not closed[i] and level[i] >= 0:
                hops = math.ceil((math.hypot(x[i] - goal[0], y[i] - goal[1]) - goal[2]) / max_travel - 1e-9)
                dist[i] = max(frontier - rate * math.hypot(x[i] - tx, y[i] - ty), max(hops, 0) * cheapest)
    return dist


@nb.njit(cache=True)
def hop_rate(movement, step):
    """The least cost per metre of any hop: min over travel bins b (hops of length < (b+1)·step)
    and levels of movement[b] / ((b+1)·step), so rate × |i − j| ≤ a hop's cost (a consistent
    A* heuristic: rate × distance)."""
    best = np.inf
    for b in range(movement.shape[0]):
        for l in range(movement.shape[1]):
            for p in range(movement.shape[2]):
                v = movement[b, l, p]
                if v < np.inf:
                    best = min(best, v / ((b + 1) * step))
    return best if best < np.inf else 0.0


@nb.njit(cache=True)
def landing_bound(kx, ky, kyaw, mirror, reach, x, y, level, dist, place, order, start, nx, ny, x0, y0, cell):
    """M per stance sole pose (kx, ky, kyaw): least place[level j] + dist[j] over usable nodes j in
    the reach region of that sole (``reach`` = x0, x1, y0, y1 of the lifted sole in the stance
    sole's frame, its lateral offset mirrored when ``mirror`` < 0): where the lifted sole can be
    put down, and its route on from there. Nodes bucketed by ``_buckets`` with side ``cell``."""
    out = np.full(len(kx), np.inf)
    for k in range(len(kx)):
        c, s = math.cos(kyaw[k]), math.sin(kyaw[k])
        ly0, ly1 = (reach[2], reach[3]) if mirror > 0 else (-reach[3], -reach[2])
        ix0, ix1, iy0, iy1 = rectangle_cells(kx[k], ky[k], c, s, reach[0], reach[1], ly0, ly1, 1.0, x0, y0, cell)
        best = np.inf
        for ix in range(max(ix0, 0), min(ix1 + 1, nx)):
            for iy in range(max(iy0, 0), min(iy1 + 1, ny)):
                b = ix * ny + iy
                for t in range(start[b], start[b + 1]):
                    j = order[t]
                    if level[j] < 0 or dist[j] == np.inf:
                        continue
                    dx, dy = x[j] - kx[k], y[j] - ky[k]
                    lx, ly = c * dx + s * dy, -s * dx + c * dy
                    if mirror < 0:
                        ly = -ly
                    if lx < reach[0] or lx > reach[1] or ly < reach[2] or ly > reach[3]:
                        continue
                    v = place[level[j]] + dist[j]
                    if v < best:
                        best = v
        out[k] = best
    return out


class GoalBound:
    """Per goal sole, the cost-to-go over the nodes, and per stance sole placement the bound of the
    lifted sole's landing (computed for a position's yaws when the search first asks);
    ``__call__`` gives the bound of a search state (left key, right key), -1 = not in contact.
    The two Dijkstras run when first needed (``dist``): the planner reads the nodes' positions and
    levels of every plan, the bound itself only where the stance bound is weak (planner.heuristic)."""

    #: [m] side of the node buckets the landing search scans
    CELL = 0.08

    def __init__(self, xy: np.ndarray, friction_upper: np.ndarray, usable: np.ndarray,
                 goals: tuple[tuple[float, float], tuple[float, float]], tolerance: float,
                 bound: MovementBound, max_travel: float, reach: tuple[float, float, float, float],
                 keys: tuple[np.ndarray, np.ndarray, np.ndarray], node_of_key, position_keys,
                 starts: tuple[int, int] = (-1, -1)) -> None:
        """``xy`` (N, 2) node positions, ``friction_upper`` (N,) an upper bound of the friction a
        sole there can read, ``usable`` (N,) where a sole could stand at all; ``goals`` the left and
        right goal positions; ``reach`` (x0, x1, y0, y1) of the left sole in the right sole's frame;
        ``keys`` the (x, y, yaw) arrays of the search's placement keys, ``node_of_key(keys)`` their
        nodes (an array) and ``position_keys(key)`` the keys at a key's position (filled together);
        ``starts`` the left and right start soles' nodes: each sole's Dijkstra is an A* toward its
        start, stopped just past it (``cost_to_go``; -1: the whole map)."""
        x, y = (np.ascontiguousarray(xy[:, i], dtype=np.float64) for i in (0, 1))
        level = bound.levels(friction_upper)
        level[~np.asarray(usable, bool)] = -1
        self.level, self.x, self.y = level, x, y
        self._searches = (goals, starts, tolerance, float(max_travel), bound)
        self._dists: list[np.ndarray] | None = None
        self._dist: list | None = None
        self._buckets = _buckets(x, y, self.CELL)[2:] if len(x) else None
        self._place = bound.place
        self._reach = np.array(reach, dtype=np.float64)
        self._keys = keys
        n_keys = len(keys[0])
        self._landing = (unknown_floats(n_keys), unknown_floats(n_keys))  # by the lifted sole's side
        #: the node of each placement key (planning/lookup.py: the search indexes it per state)
        self.node_of_key = int_table(node_of_key(np.arange(n_keys)))
        self._position_keys = position_keys

    @property
    def dist(self) -> list[np.ndarray]:
        """Per goal sole (left, right), D over the nodes (``cost_to_go``), computed on first use."""
        if self._dists is None:
            goals, starts, tolerance, max_travel, bound = self._searches
            x, y, level = self.x, self.y, self.level
            self._dists = [cost_to_go(x, y, level, np.hypot(x - gx, y - gy) <= tolerance, max_travel,
                                      bound.travel_step, bound.movement, int(target), 1.03,
                                      (float(gx), float(gy), float(tolerance)))
                           for (gx, gy), target in zip(goals, starts)]
            self._dist = [float_table(d) for d in self._dists]
        return self._dists

    def landing(self, key: int, lifted: int) -> float:
        """The landing bound of the ``lifted`` sole (0 left, 1 right) next to the stance sole at ``key``."""
        cache = self._landing[lifted]
        v = cache[key]
        if v != v:  # not computed yet
            ks = self._position_keys(key)  # consecutive keys (a grid position's yaws) or one
            lo, hi = int(ks[0]), int(ks[-1]) + 1
            kx, ky, kyaw = (a[lo:hi] for a in self._keys)
            m = landing_bound(kx, ky, kyaw, 1.0 if lifted == 0 else -1.0, self._reach, self.x, self.y, self.level,
                              self.dist[lifted], self._place, *self._buckets, self.CELL)
            cache[lo:hi] = array("d", m.tobytes())
            v = cache[key]
        return v

    def __call__(self, state: tuple[int, int]) -> float:
        left, right = state
        if self._dist is None:
            _ = self.dist  # the Dijkstras, on first use
        node, d = self.node_of_key, self._dist
        if left >= 0 and right >= 0:
            return d[0][node[left]] + d[1][node[right]]
        if left >= 0:
            m = self._landing[1][left]
            return d[0][node[left]] + (m if m == m else self.landing(left, 1))
        m = self._landing[0][right]
        return d[1][node[right]] + (m if m == m else self.landing(right, 0))
