"""Sound bounds on the height a sole placed at a node can have, and on where each sole can get to,
for the relaxed stance graph (planning/stance_bound.py) near obstacles.

Why: the relaxed graph knows nodes, not the soles' fitted planes. Without heights it lets a sole
stand on a box's top and the trunk pass through the box, so around a box its bound stayed a
quarter under the cost (1 m around a 0.4 m box: h(start)/C* = 0.76, 89 k expansions, 9 s).

**Height.** A valid placement's plane (planning/terrain.py, fitted without a height hint) lies
within ``max_roughness`` (perpendicular) of every point under the sole and slopes at most
``max_slope``. The disc of the sole's half width about its centre lies under the sole at every
yaw, so the plane's height h at the centre is within δ = max_roughness / cos(max_slope) +
tan(max_slope) · r of every point of that disc: h ∈ [max z − δ, min z + δ]. Where the disc's points
span more than 2δ no placement there is valid at any yaw (the edge of a box, its side).

**Landing.** Each swing is checked on a sweep that holds the landing sole, from
``above`` over the lower of its two placements to ``top`` over the higher
(stance_graph._sweeps_free; a swing whose hull holds no obstacle point at all is free either way).
An obstacle point in the landing's disc lies at most δ over the landing, so under the sweep's top
when δ < ``top``; the sweep is then free only if the point lies below the lower placement +
``above``. So a sole lands where its disc holds obstacle points up to z only from a placement
higher than z − ``above``: a sole on the floor never gets onto a box's top. Each sole's placements
start at its start sole, and consecutive ones lie within a step's travel: the nodes it can reach
are a flood fill from there (``reachable``).

Near obstacles, where the disc bound cannot tell a sole on the floor beside a box from one over
its edge, the nodes are judged exactly instead (every yaw: the terrain test and the swing foot's
box). **Trunk boxes** (``TrunkClearance``): a double support whose trunk box surely holds an
obstacle point of its height band is left out of the relaxed graph too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from friction_walk.planning.cell_boxes import CellCounts
from friction_walk.planning.reachability import buckets
from friction_walk.planning.terrain import _point_grid, _points_within

#: [m] nodes this near an obstacle point are judged exactly (``NodeHeights.of``): where the swing
#: foot's box over a sole (0.28 × 0.17 m at the default sole and clearance: half-diagonal 0.164 m)
#: may hold one, which the disc bound cannot tell
NEAR = 0.17


@nb.njit(cache=True)
def _disc_heights(xy, r, points, grid, obstacle_above):
    """Per position: (min z, max z) of the points within ``r`` horizontally (+inf, -inf without
    any), and the highest of them above ``obstacle_above`` (-inf without any)."""
    n = len(xy)
    lo, hi, obst = np.full(n, np.inf), np.full(n, -np.inf), np.full(n, -np.inf)
    for i in range(n):
        idx = _points_within(xy[i, 0], xy[i, 1], r, points, grid)
        for p in idx:
            z = points[p, 2]
            lo[i] = min(lo[i], z)
            hi[i] = max(hi[i], z)
            if z > obstacle_above:
                obst[i] = max(obst[i], z)
    return lo, hi, obst


@nb.njit(cache=True)
def _any_within(xy, r, points, grid):
    """Per position: whether a point lies within ``r`` horizontally."""
    out = np.zeros(len(xy), np.bool_)
    for i in range(len(xy)):
        out[i] = len(_points_within(xy[i, 0], xy[i, 1], r, points, grid)) > 0
    return out


@nb.njit(cache=True)
def _flood(x, y, usable, ceiling, obst, above, source, travel, order, start, nx, ny, x0, y0, cell):
    """Nodes a sole reaches from ``source`` by hops of at most ``travel`` between usable nodes, a
    hop from i to j taken only when ceiling[i] + above > obst[j]."""
    n = len(x)
    seen = np.zeros(n, np.bool_)
    if not usable[source]:
        return seen
    stack = np.empty(n, np.int64)
    stack[0], top = source, 1
    seen[source] = True
    t2 = travel * travel
    while top > 0:
        top -= 1
        i = stack[top]
        ix0 = max(int(math.floor((x[i] - travel - x0) / cell)), 0)
        ix1 = min(int(math.floor((x[i] + travel - x0) / cell)), nx - 1)
        iy0 = max(int(math.floor((y[i] - travel - y0) / cell)), 0)
        iy1 = min(int(math.floor((y[i] + travel - y0) / cell)), ny - 1)
        for cx in range(ix0, ix1 + 1):
            for cy in range(iy0, iy1 + 1):
                b = cx * ny + cy
                for t in range(start[b], start[b + 1]):
                    j = order[t]
                    if seen[j] or not usable[j]:
                        continue
                    dx, dy = x[j] - x[i], y[j] - y[i]
                    if dx * dx + dy * dy > t2 or not ceiling[i] + above > obst[j]:
                        continue
                    seen[j] = True
                    stack[top] = j
                    top += 1
    return seen


@dataclass(frozen=True)
class NodeHeights:
    """Per node: the heights a sole there may have (``low`` ≤ h ≤ ``high``; ``feasible`` False
    where none), and the highest obstacle point under its disc (-inf: none)."""

    low: np.ndarray
    high: np.ndarray
    feasible: np.ndarray
    obstacle: np.ndarray
    delta: float = 0.0  # [m] the largest distance of a valid sole's centre height from a point of its disc

    @classmethod
    def of(cls, xy: np.ndarray, terrain, sole: tuple[float, float], obstacle_above: float, graph=None,
           near: float = NEAR, usable: np.ndarray | None = None) -> "NodeHeights":
        """At the positions ``xy`` (N, 2) on ``terrain`` (its points and roughness / slope limits),
        for a sole of ``sole`` (length, width) [m]; obstacles: points above ``obstacle_above`` [m]
        (stance_graph: ``obstacle_height``). With ``graph`` (the StanceGraph whose grid nodes, then
        its start and goal soles if ``xy`` goes on past them, are ``xy``), the grid nodes within ``near`` [m] of an obstacle
        point are judged exactly instead (``StanceGraph.placement_heights``: every yaw, the terrain
        test and the swing foot's box), where only that tells a sole on the floor beside an
        obstacle from one over it, only those of ``usable`` (a mask; default all), the others being
        out already; and the start and goal soles, checked in full, keep their own heights."""
        p = terrain.params
        r = min(sole) / 2.0
        delta = p.max_roughness / math.cos(p.max_slope) + math.tan(p.max_slope) * r
        xy = np.ascontiguousarray(xy, dtype=np.float64).reshape(-1, 2)
        if not len(terrain.points):
            none = np.full(len(xy), np.inf)
            return cls(-none, none, np.ones(len(xy), bool), -none, delta)
        zmin, zmax, obst = _disc_heights(xy, r, terrain.points, terrain.kernel_data.grid, float(obstacle_above))
        low, high = zmax - delta, zmin + delta
        empty = ~np.isfinite(zmin)  # no point in the disc: nothing to bound by (the node's count says 0)
        low[empty], high[empty] = -np.inf, np.inf
        feasible = low <= high
        if graph is None:
            return cls(low, high, feasible, obst, delta)
        n_grid = graph.n_grid // graph.params.yaw_count
        for i, key in enumerate(graph.extra_keys[:max(len(xy) - n_grid, 0)], start=n_grid):
            low[i] = high[i] = graph.height(key)
            feasible[i] = True
        obstacles = graph.obstacle_boxes.points
        if len(obstacles):
            todo = feasible[:n_grid] if usable is None else feasible[:n_grid] & np.asarray(usable, bool)[:n_grid]
            close = np.flatnonzero(todo)
            close = close[_any_within(xy[close], float(near), obstacles, _point_grid(obstacles[:, :2]))]
            if len(close):
                ok, lo, hi = graph.placement_heights(close)
                feasible[close] = ok
                low[close], high[close] = np.where(ok, lo, np.inf), np.where(ok, hi, -np.inf)
        return cls(low, high, feasible, obst, delta)


    def reachable(self, xy: np.ndarray, usable: np.ndarray, source: int, travel: float, above: float,
                  top: float) -> np.ndarray:
        """Mask of the nodes a sole starting at node ``source`` can be placed on (module docstring:
        landing), moving at most ``travel`` [m] a step over ``usable`` nodes; ``above``, ``top``:
        the swing sweep's band over its lower and its higher placement (``obstacle_height``,
        ``swing_height``). Where δ ≥ ``top`` the landing rule does not hold: every usable,
        feasible node connected by such steps."""
        xy = np.ascontiguousarray(xy, dtype=np.float64).reshape(-1, 2)
        if not self.delta < top:
            above = np.inf
        x, y = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
        cell = max(float(travel), 0.05)
        _, _, order, start, nx, ny, x0, y0 = buckets(x, y, cell)
        ok = np.ascontiguousarray(np.asarray(usable, bool) & self.feasible)
        return _flood(x, y, ok, self.high, self.obstacle, float(above), int(source), float(travel), order, start, nx,
                      ny, x0, y0, cell)


@dataclass(frozen=True)
class TrunkClearance:
    """How far each point of a grid lies from the nearest obstacle point that surely meets a trunk
    box there: stance_bound's test of a relaxed step's double support.

    The trunk box (stance_graph: ``trunk_box`` = length, width, height, bottom over the soles' mean
    height, at their mean heading) holds the discs of half its smaller side centred on its longer
    axis up to ``offset`` from the soles' midpoint (stance_bound._trunk_blocked). A
    point inside that disc whose height lies in the box's band for every height the two soles may
    have (``NodeHeights``: between the highest ``high`` + bottom and the lowest ``low`` + bottom +
    height over the nodes the soles can reach) blocks the double support for sure. On a grid of
    ``cell`` the distances are between cell centres, so a midpoint counts as blocked when its cell
    lies nearer than the disc's radius less a cell diagonal (``threshold``).

    Where the discs leave a double support open but a point of the band lies within the box's
    half diagonal of the midpoint, the box itself (the search's, obstacle_boxes._trunks_free) is
    tested on the grid: it is blocked when a cell wholly inside it holds a point (``prefix``,
    planning/cell_boxes.py). The discs alone miss the box's corners: around a 0.4 m box the
    bound stayed 13 % under the cost (h(start)/C* = 0.87, 17 k expansions); with the box test on
    5 mm cells 0.92 (1.5 k; issue 18)."""

    distance: np.ndarray  # (nx, ny) [m] from each cell centre to the nearest such point's cell; (0, 0): none
    x0: float
    y0: float
    cell: float
    threshold: float
    offset: float = 0.0  # [m] the box holds discs of the radius centred up to this far along its longer axis
    across: bool = True  # that axis runs across the heading (the box is wider than long)
    length: float = 0.0  # [m] the trunk box, along the heading and across it
    width: float = 0.0
    #: (nx, ny + 1) occupied cells below each row, per column (prefix[i, j] = cells 0..j-1 of column i
    #: holding a point): the box test's; (0, 1) without it (discs only)
    prefix: np.ndarray = field(default_factory=lambda: np.zeros((0, 1), np.int32))

    @classmethod
    def of(cls, obstacles: np.ndarray, low: float, high: float, trunk_box: tuple[float, float, float, float],
           cell: float = 0.005) -> "TrunkClearance":
        """``obstacles`` (K, 3) the stance graph's obstacle points; ``low``, ``high`` [m] the least
        and greatest height a sole may have."""
        from scipy.ndimage import distance_transform_edt

        length, width, height, bottom = trunk_box
        radius = min(length, width) / 2.0
        threshold = radius - math.sqrt(2.0) * cell
        offset, across = abs(width - length) / 2.0, width >= length
        pts = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
        band = pts[(pts[:, 2] >= high + bottom) & (pts[:, 2] <= low + bottom + height)] if len(pts) else pts
        if not len(band) or threshold <= 0.0 or not np.isfinite(low + high):
            return cls(np.zeros((0, 0)), 0.0, 0.0, cell, threshold, offset, across)
        pad = math.hypot(length, width) / 2.0 + 2.0 * cell  # off the grid: no point within the box's reach
        x0, y0 = band[:, 0].min() - pad, band[:, 1].min() - pad
        nx = int(math.ceil((band[:, 0].max() + pad - x0) / cell)) + 1
        ny = int(math.ceil((band[:, 1].max() + pad - y0) / cell)) + 1
        counts = CellCounts.on(band[:, :2], float(x0), float(y0), float(cell), nx, ny)
        occupied = np.diff(counts.prefix, axis=1) > 0
        return cls(distance_transform_edt(~occupied) * cell, float(x0), float(y0), float(cell), float(threshold),
                   offset, across, float(length), float(width), counts.prefix)

    def grid(self) -> np.ndarray:
        """(x0, y0, cell, threshold, offset, across, open, length, width), as stance_bound's compiled
        test takes it: a midpoint whose cell lies at least ``open`` from every point's cell (the box's
        half diagonal plus a cell diagonal) has none in its box; ``open`` is -1 without ``prefix``."""
        exact = self.prefix.shape[0] > 0
        open_ = math.hypot(self.length, self.width) / 2.0 + math.sqrt(2.0) * self.cell if exact else -1.0
        return np.array([self.x0, self.y0, self.cell, self.threshold, self.offset, float(self.across), open_,
                         self.length, self.width], dtype=np.float64)
