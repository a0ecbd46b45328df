"""The footstep planner's tightest bound of the cost to go: the stance graph itself, relaxed, solved
backwards from the goal once per plan (numba).

Why: per-sole bounds (planning/goal_bound.py) let each sole hop the longest a sole can travel in
one step cycle, 0.32 m, while a robot that keeps both soles in reach of each other sustains about
0.27 m; on a 2 m walk they stay ~20 % under the cost, and the search expands every near-equal
lateral and yaw variant within that slack. Here the states are the search's own: a single support
on a placement key (candidate position × global yaw, or a start/goal sole), with the same reach
region between consecutive stance soles. What is relaxed, so the result is a lower bound:

- a placement is usable where its node is (goal_bound: points under a sole there and a friction
  upper bound above the floor); the per-yaw terrain checks, the sole clearance and the obstacle
  boxes are not applied;
- a step costs at least ``MovementBound.step`` of the box its relative pose falls in (exact lower
  bounds of the tables' multilinear interpolation over 1 cm × 1 cm × 0.05 rad), at the friction
  level of the lower of the two soles' upper bounds; the final placement ``step_place``.

The goal states are single supports on a key that passes the goal test for its side with a goal
placement of the other side in reach: they cost that placement. Every path of the search maps to a
path of this graph costing no more, so its cost to go is admissible; ARA*'s test checks it.

The backward search is an A* toward the start (the reverse search of RRA*, Silver 2005): a plain
Dijkstra settles a disc around the goal as wide as the start is far, while the planner only asks
about states near the walk. Its heuristic bounds the cost of reaching a state from the start by
the distance its *centre* (the stance sole moved half a stance width toward the other sole) lies
from the start's, times the least cost per metre any relaxed step moves a centre (``centre_rate``:
about 0.77 of a straight walk's; taken at the map's highest friction level, 0.86 on wood).
That is 1-Lipschitz in the centre, so consistent, and every
settled state's cost is exact; a state not settled costs at least the frontier's f less its own
heuristic.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from friction_walk.planning.array_heap import new_indexed_heap, pop_indexed, push_or_lower
from friction_walk.planning.cell_boxes import box_holds_a_cell
from friction_walk.planning.lookup import flag_table, float_table
from friction_walk.planning.movement_bound import MovementBound
from friction_walk.planning.node_heights import TrunkClearance
from friction_walk.planning.reachability import buckets, rectangle_cells
from friction_walk.planning.support_bound import unsupported_at
from friction_walk.planning.terrain import _point_grid

TWO_PI = 2.0 * math.pi


@nb.njit(cache=True)
def _wrap(a):
    return (a + math.pi) % TWO_PI - math.pi


@nb.njit(cache=True)
def _to_start(x, y, c, sn, side, toward):
    """The heuristic toward the start of a single support: sole ``side`` (0 left) at (x, y) with its
    yaw's cosine and sine; ``toward`` = (rate, centre offset, start centre x, y, radius)."""
    o = toward[1] if side == 1 else -toward[1]  # the centre lies toward the lifted sole
    d = math.hypot(x - sn * o - toward[2], y + c * o - toward[3]) - toward[4]
    return toward[0] * d if d > 0.0 else 0.0


@nb.njit(cache=True)
def _box_index(x, y, a, grid, shape):
    """The step table's box of a relative pose (mirrored to a left stance), clamped to the table."""
    ix = min(max(int(math.floor((x - grid[0]) / grid[3])), 0), shape[0] - 1)
    iy = min(max(int(math.floor((y - grid[1]) / grid[4])), 0), shape[1] - 1)
    ia = min(max(int(math.floor((a - grid[2]) / grid[5])), 0), shape[2] - 1)
    return ix, iy, ia


@nb.njit(cache=True)
def _relative_in_reach(ax, ay, ayaw, bx, by, byaw, stance_left, reach):
    """B's pose in the frame of stance sole A mirrored to a left stance (x, y, yaw) and whether it is
    in the reach region (``reach`` = x0, x1, y0, y1, yaw0, yaw1 of a left sole next to a right one)."""
    c, s = math.cos(ayaw), math.sin(ayaw)
    dx, dy = bx - ax, by - ay
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    da = _wrap(byaw - ayaw)
    if stance_left:  # B is a right sole: its mirror image is a left sole next to a right one
        mx, my, ma = lx, -ly, -da
    else:
        mx, my, ma = lx, ly, da
    ok = reach[0] <= mx <= reach[1] and reach[2] <= my <= reach[3] and reach[4] <= ma <= reach[5]
    return lx, -my, -ma, ok  # in the left-stance frame of the tables: y < 0


@nb.njit(cache=True)
def _step_from(a, b, side_a, kx, ky, kyaw, reach, grid, shape, step, levels_min, la, lb, d):
    """d + the step's bound when the sole at ``a`` (side ``side_a``) can put the other down at ``b``, else inf
    (``step`` with axes (level, yaw, x, y) boxes, ``shape`` the (x, y, yaw, ...) box counts)."""
    x, y, ang, ok = _relative_in_reach(kx[a], ky[a], kyaw[a], kx[b], ky[b], kyaw[b], side_a == 0, reach)
    if not ok:
        return np.inf
    ix, iy, ia = _box_index(x, y, ang, grid, shape)
    return d + step[levels_min[la, lb], ia, ix, iy]


@nb.njit(cache=True)
def _predecessors(bx, by, c, sn, side_a, reach, node_x, node_y, node_level, order, start, nx, ny, x0, y0, cell,
                  grid, shape, out_node, out_i, out_j):
    """The usable grid nodes where sole ``side_a``, at the yaw of cosine ``c`` and sine ``sn``, may
    stand to put the other sole down at (bx, by) (in the reach rectangle of the node's frame), with
    the step table's x and y box of that offset: written to ``out_*``; returns how many, or -1 when
    the arrays are full (the caller grows them and asks again)."""
    ry0, ry1 = (-reach[3], -reach[2]) if side_a == 0 else (reach[2], reach[3])
    ix0, ix1, iy0, iy1 = rectangle_cells(bx, by, c, sn, reach[0], reach[1], ry0, ry1, -1.0, x0, y0, cell)
    at = 0
    for ix in range(max(ix0, 0), min(ix1 + 1, nx)):
        for iy in range(max(iy0, 0), min(iy1 + 1, ny)):
            cb = ix * ny + iy
            for t in range(start[cb], start[cb + 1]):
                node = order[t]  # grid nodes only: their arrays are small, the keys' are not
                if node_level[node] < 0:
                    continue
                dx, dy = bx - node_x[node], by - node_y[node]  # b in the frame of the node at this yaw
                lx, ly = c * dx + sn * dy, -sn * dx + c * dy
                if lx < reach[0] or lx > reach[1] or ly < ry0 or ly > ry1:
                    continue
                if at == len(out_node):
                    return -1
                bi, bj, _ = _box_index(lx, ly if side_a == 0 else -ly, 0.0, grid, shape)
                out_node[at], out_i[at], out_j[at] = node, bi, bj
                at += 1
    return at


@nb.njit(cache=True)
def _grow(a):
    return np.concatenate((a, np.empty(len(a), a.dtype)))


@nb.njit(cache=True)
def _clear_at(x, y, clearance, cgrid):
    """``clearance`` at (x, y) (inf off the grid: no obstacle point of the band near)."""
    nxc, nyc = clearance.shape
    i = int(math.floor((x - cgrid[0]) / cgrid[2]))
    j = int(math.floor((y - cgrid[1]) / cgrid[2]))
    if i < 0 or j < 0 or i >= nxc or j >= nyc:
        return np.inf
    return clearance[i, j]


@nb.njit(cache=True)
def _trunk_blocked(ax, ay, ca, sa, bx, by, cb, sb, clearance, cgrid, prefix):
    """Whether the double support with soles at (ax, ay) and (bx, by), headings of cosine and sine
    (ca, sa), (cb, sb), surely has an obstacle in its trunk box. First the discs the box holds
    (radius its half smaller side, centres on its longer axis through the soles' midpoint, up to
    ``cgrid[4]`` from it; the axis across the mean heading when ``cgrid[5]``): one that holds an
    obstacle point of the trunk's height band blocks it. ``clearance``: distance to the nearest
    such point on the grid ``cgrid`` = x0, y0, cell, threshold (the radius less a cell diagonal),
    offset, across, open, length, width; an empty grid: never. Then, with ``open`` ≥ 0 and a point
    within ``open`` of the midpoint, the box itself (``length`` × ``width`` at the mean heading, as
    the stance graph tests it, 1 nm smaller against rounding): a grid cell wholly inside it that
    holds a point (``prefix``) blocks it."""
    if clearance.shape[0] == 0:
        return False
    mx, my = (ax + bx) / 2.0, (ay + by) / 2.0
    near = _clear_at(mx, my, clearance, cgrid)
    if near < cgrid[3]:
        return True
    if 0.0 <= cgrid[6] <= near:  # no point within the box's reach (nor its discs')
        return False
    hx, hy = ca + cb, sa + sb  # the mean heading
    norm = math.hypot(hx, hy)
    if norm < 1e-9:
        return False
    if cgrid[4] > 0.0:
        ux, uy = (-hy / norm, hx / norm) if cgrid[5] > 0.5 else (hx / norm, hy / norm)
        for k in range(1, 5):  # discs along the axis, 1/4 of the offset apart
            t = cgrid[4] * k / 4.0
            if (_clear_at(mx + t * ux, my + t * uy, clearance, cgrid) < cgrid[3]
                    or _clear_at(mx - t * ux, my - t * uy, clearance, cgrid) < cgrid[3]):
                return True
    if cgrid[6] < 0.0:
        return False
    return box_holds_a_cell(mx, my, hx / norm, hy / norm, cgrid[7] / 2.0 - 1e-9, cgrid[8] / 2.0 - 1e-9, prefix,
                            cgrid)


@nb.njit(cache=True)
def _state_of(key, side, n_grid, n_yaw, n_cand):
    """The search's own index of the single support (key, side): grid states ordered by side, then
    yaw, then node, so the predecessors of a state (nearby nodes at one yaw) lie close in memory;
    the start and goal soles after them."""
    if key < n_grid:
        return (side * n_yaw + key % n_yaw) * n_cand + key // n_yaw
    return 2 * n_grid + 2 * (key - n_grid) + side


@nb.njit(cache=True)
def stance_cost_to_go(kx, ky, kyaw, key_level, n_grid, n_yaw, cos_yaw, sin_yaw, node_x, node_y, node_level, order,
                      start, nx, ny, x0, y0, cell, goal_left, goal_right, reach, step, step_place, grid, levels_min,
                      stop_states, stop_factor, max_settled, toward, clearance, cgrid, prefix, sstate, sgeo, spoints,
                      sgrid):
    """(H, exact, settled): H[2·key + side], the least relaxed cost from a single support on ``key``
    (side 0: the left sole stands there, 1: the right) to a goal double support, inf if none;
    exact[2·key + side], whether the search settled that state (H is then that cost itself, not
    the frontier's bound); and how many states the search settled. Grid keys are node·n_yaw +
    yaw index (yaw index·2π/n_yaw, cosines and sines given), the grid nodes (positions ``node_x``,
    ``node_y``, levels ``node_level[side]``: the keys' own at node·n_yaw + j, -1 where that side's
    sole cannot stand) bucketed by ``buckets`` (cell ``cell``); ``key_level[side]`` likewise per key;
    keys ≥ n_grid (start and goal soles) are checked at every step. A step whose double support
    surely has an obstacle in its trunk box (``_trunk_blocked`` on ``clearance``, ``cgrid`` and
    ``prefix``) is left out. ``step`` is the step table with its axes as (level, yaw box, x box,
    y box) (``StanceBound``: the boxes one yaw reads lie together). A grid key whose sole surely
    lacks support (``unsupported_at`` on ``sstate``, ``sgeo``, ``spoints``, ``sgrid``; an empty
    ``sstate``: none) is left out, tested when its state is first popped (the test costs a range
    search: most states pushed are never popped) and dropped then, before it lowers any bound.
    ``levels_min[a, b]`` = level of the lower of two soles. The search stops once every state of
    ``stop_states`` (as 2·key + side) is settled and the frontier's f passes ``stop_factor`` × the
    largest of their costs, or after ``max_settled`` states (a large open map). ``toward`` (rate, centre offset,
    start centre x, y, radius; module docstring) orders the search as an A* toward the start
    (rate 0: a plain Dijkstra). A state not settled then gets the frontier's f less its heuristic
    toward the start (no path through it costs less: the heuristic is consistent), a lower bound
    still, weaker the farther it lies from the walk; the planner's search rarely strays there."""
    n_keys = len(kx)
    n_cand = n_grid // n_yaw if n_yaw else 0
    n_states = 2 * n_keys
    base = 2 * n_grid  # the first start/goal state
    # the search's arrays by its own state index (_state_of); H goes back to 2·key + side at the end
    G = np.full(n_states, np.inf)
    level = np.empty(n_states, np.int64)
    for key in range(n_keys):
        for side in range(2):
            level[_state_of(key, side, n_grid, n_yaw, n_cand)] = key_level[side, key]
    hk, hv, where = new_indexed_heap(n_states, 1 << 16)
    checks = len(sstate) > 0  # the support test of keys near an edge (planning/support_bound.py)
    size = 0
    stop_at = 0.0
    # seeds: the stance sole at its goal, the other put down at its goal within reach
    gl, gr = np.flatnonzero(goal_left), np.flatnonzero(goal_right)
    for side in range(2):
        mine, other = (gl, gr) if side == 0 else (gr, gl)
        for a in mine:
            if key_level[side, a] < 0 or (checks and a < n_grid and unsupported_at(a, sstate, kx, ky, kyaw, sgeo,
                                                                                   spoints, sgrid)):
                continue
            best = np.inf
            for b in other:
                if key_level[1 - side, b] < 0 or b == a:
                    continue
                x, y, ang, ok = _relative_in_reach(kx[a], ky[a], kyaw[a], kx[b], ky[b], kyaw[b], side == 0, reach)
                if not ok:
                    continue
                ix, iy, ia = _box_index(x, y, ang, grid, step_place.shape)
                c = step_place[ix, iy, ia, levels_min[key_level[side, a], key_level[1 - side, b]]]
                best = min(best, c)
            st = _state_of(a, side, n_grid, n_yaw, n_cand)
            if best < G[st]:
                G[st] = best
                f = best + _to_start(kx[a], ky[a], math.cos(kyaw[a]), math.sin(kyaw[a]), side, toward)
                hk, hv, size = push_or_lower(hk, hv, where, size, f, st)
    stops = np.empty(len(stop_states), np.int64)
    for i in range(len(stop_states)):
        stops[i] = _state_of(stop_states[i] // 2, stop_states[i] % 2, n_grid, n_yaw, n_cand)
    trunks = clearance.shape[0] > 0
    yaw_step = TWO_PI / n_yaw
    yaw_reach = max(abs(reach[4]), abs(reach[5]))
    n_extra = n_keys - n_grid
    shape = step_place.shape  # (x, y, yaw, level) boxes
    frontier = np.inf
    closed = np.zeros(n_states, np.bool_)
    # one predecessor list at a time (node, x box, y box)
    pool_node = np.empty(256, np.int32)
    pool_i = np.empty(256, np.int16)
    pool_j = np.empty(256, np.int16)
    grid_yaw = kyaw[:n_yaw] if n_grid else np.zeros(n_yaw)  # the grid's yaws (every grid node has them all)
    settled = done = 0
    while size > 0:
        f, st, size = pop_indexed(hk, hv, where, size)
        if (settled == len(stops) and f > stop_factor * stop_at) or done >= max_settled:
            frontier = f  # the rest keep the frontier's bound
            break
        if st < base:
            node_b = st % n_cand
            side_b = (st // n_cand) // n_yaw
            b = node_b * n_yaw + (st // n_cand) % n_yaw
            # a key near an edge is tested once it is reached: no sole there, no step
            if checks and unsupported_at(b, sstate, kx, ky, kyaw, sgeo, spoints, sgrid):
                level[st] = -1  # never pushed again; its bound stays the frontier's
                G[st] = np.inf
                continue
        else:
            b, side_b = n_grid + (st - base) // 2, (st - base) % 2
        closed[st] = True
        d = G[st]
        done += 1
        for i in range(len(stops)):
            if st == stops[i]:
                settled += 1
                stop_at = d if settled == 1 else max(stop_at, d)
        side_a = 1 - side_b  # the predecessor stands on the other sole and puts b down
        bx, by, byaw, lb = kx[b], ky[b], kyaw[b], level[st]
        cb, sb = math.cos(byaw), math.sin(byaw)
        levels_a = node_level[side_a]
        j_lo = int(math.ceil((byaw - yaw_reach - 1e-9) / yaw_step))
        j_hi = int(math.floor((byaw + yaw_reach + 1e-9) / yaw_step))
        for jj in range(j_lo, j_hi + 1):
            j = jj % n_yaw
            c, sn = cos_yaw[j], sin_yaw[j]
            # the yaw of b relative to a predecessor at the grid's j-th yaw: in the reach, and its box
            da = _wrap(byaw - grid_yaw[j])
            if side_a == 0:  # in the tables' left-stance frame; the reach yaws mirrored
                if -da < reach[4] or -da > reach[5]:
                    continue
            elif da < reach[4] or da > reach[5]:
                continue
            _, _, bk = _box_index(0.0, 0.0, da if side_a == 0 else -da, grid, shape)
            # the predecessors at this yaw: where the sole a can stand to put b down (not kept: a list
            # per grid node, yaw and side was read by ~1.1 of b's states, A* settles few yaws a node)
            while True:
                end = _predecessors(bx, by, c, sn, side_a, reach, node_x, node_y, levels_a, order, start, nx, ny,
                                    x0, y0, cell, grid, shape, pool_node, pool_i, pool_j)
                if end >= 0:
                    break
                pool_node, pool_i, pool_j = _grow(pool_node), _grow(pool_i), _grow(pool_j)
            row = (side_a * n_yaw + j) * n_cand  # the predecessors' states: row + node
            for t in range(end):
                node = pool_node[t]
                sa_ = row + node
                if node * n_yaw + j == b or level[sa_] < 0:  # the node is usable, but not at this yaw
                    continue
                nd = d + step[levels_min[level[sa_], lb], bk, pool_i[t], pool_j[t]]  # the key's own level
                # the trunk only where the step would lower the bound: most steps do not
                if nd < G[sa_] and not (trunks and _trunk_blocked(node_x[node], node_y[node], c, sn, bx, by,
                                                                  cb, sb, clearance, cgrid, prefix)):
                    G[sa_] = nd
                    if not closed[sa_]:  # settled: lowered by round-off only, as a lazy heap would leave it
                        nf = nd + _to_start(node_x[node], node_y[node], c, sn, side_a, toward)
                        hk, hv, size = push_or_lower(hk, hv, where, size, nf, sa_)
        for e in range(n_extra):  # the start and goal soles, at their own yaws
            a = n_grid + e
            sa_ = base + 2 * e + side_a
            la = level[sa_]
            if la < 0 or a == b:
                continue
            nd = _step_from(a, b, side_a, kx, ky, kyaw, reach, grid, shape, step, levels_min, la, lb, d)
            if nd < G[sa_] and not (trunks and _trunk_blocked(kx[a], ky[a], math.cos(kyaw[a]),
                                                              math.sin(kyaw[a]), bx, by, cb, sb, clearance,
                                                              cgrid, prefix)):
                G[sa_] = nd
                if not closed[sa_]:
                    nf = nd + _to_start(kx[a], ky[a], math.cos(kyaw[a]), math.sin(kyaw[a]), side_a, toward)
                    hk, hv, size = push_or_lower(hk, hv, where, size, nf, sa_)
    H = np.empty(n_states)
    exact = np.zeros(n_states, np.bool_)
    for k in range(n_keys):
        for side in range(2):
            i = _state_of(k, side, n_grid, n_yaw, n_cand)
            if closed[i]:
                H[2 * k + side] = G[i]
                exact[2 * k + side] = True
                continue
            if frontier == np.inf:  # the search ran out: the relaxed graph does not reach the goal from here
                H[2 * k + side] = np.inf
                continue
            # not settled: at least the frontier's f less the way from the start
            if k < n_grid:
                j = k % n_yaw
                c, sn = cos_yaw[j], sin_yaw[j]
            else:
                c, sn = math.cos(kyaw[k]), math.sin(kyaw[k])
            H[2 * k + side] = max(frontier - _to_start(kx[k], ky[k], c, sn, side, toward), 0.0)
    return H, exact, done


#: the step tables with their axes as (level, yaw, x, y) boxes, by bound (kept with it)
_BY_YAW: dict[int, tuple[MovementBound, np.ndarray]] = {}


def _step_by_yaw(bound: MovementBound) -> np.ndarray:
    """``bound.step`` with its axes as (level, yaw box, x box, y box), made once per bound: the
    backward search reads one yaw box and level for a whole list of predecessors."""
    kept = _BY_YAW.get(id(bound))
    if kept is None or kept[0] is not bound:
        kept = _BY_YAW[id(bound)] = (bound, np.ascontiguousarray(bound.step.transpose(3, 2, 0, 1)))
    return kept[1]


#: centre_rate's answers by bound and highest level (kept with the bound: a process has one per
#: oracle and reach)
_CENTRE_RATES: dict[tuple[int, int], tuple[MovementBound, tuple[float, float]]] = {}


def centre_rate(bound: MovementBound, top: int | None = None) -> tuple[float, float]:
    """``_centre_rate`` of a bound over the friction levels up to ``top`` (None: all), computed
    once (~20 ms, as much as a lab plan's backward search)."""
    key = (id(bound), -1 if top is None else int(top))
    kept = _CENTRE_RATES.get(key)
    if kept is None:
        kept = _CENTRE_RATES[key] = (bound, _centre_rate(bound, top))
    return kept[1]


def _centre_rate(bound: MovementBound, top: int | None = None, offsets=np.arange(0.0, 0.2001, 0.01)
                 ) -> tuple[float, float]:
    """(rate, offset): the centre offset (along the sole's lateral axis, toward the other sole) that
    gives the largest least cost per metre of centre motion over the relaxed steps, and that rate.
    Per box of the step table its least cost (over the friction levels up to ``top``: a map whose
    soles stand at those levels at most takes no faster step) is divided by an upper bound of how
    far the centre moves: from (0, -o) of a left stance sole to B + R(yaw_B)·(0, o), at the box's
    centre plus its half-diagonal plus o × half its yaw width (1 mm more for the border's clamp)."""
    if bound.step is None:
        return 0.0, 0.0
    x0, y0, a0, dx, dy, da = bound.step_grid
    nx, ny, na, _ = bound.step.shape
    x, y, a = np.meshgrid(x0 + (np.arange(nx) + 0.5) * dx, y0 + (np.arange(ny) + 0.5) * dy,
                          a0 + (np.arange(na) + 0.5) * da, indexing="ij")
    cost = bound.step[..., :None if top is None else top + 1].min(axis=3)
    ok = np.isfinite(cost)
    if not ok.any():
        return 0.0, 0.0
    best = (0.0, 0.0)
    for o in offsets:
        moved = (np.hypot(x - o * np.sin(a), y + o * np.cos(a) + o) + math.hypot(dx, dy) / 2.0 + o * da / 2.0
                 + 1e-3)
        rate = float((cost[ok] / moved[ok]).min())
        if rate > best[0]:
            best = (rate, float(o))
    return best


class StanceBound:
    """``stance_cost_to_go`` over a stance graph's keys; ``__call__`` gives a search state's bound."""

    #: [m] side of the node buckets the predecessor search scans
    CELL = 0.05

    def __init__(self, graph, node_xy: np.ndarray, node_level: np.ndarray, node_of_key: np.ndarray,
                 at_goal: tuple[np.ndarray, np.ndarray], bound: MovementBound, reach, lift_min: float,
                 stop_factor: float = 1.0, max_settled: int = 600_000, to_start: bool = True,
                 trunk: TrunkClearance | None = None, unusable: np.ndarray | None = None,
                 support: tuple | None = None) -> None:
        """``graph``: the StanceGraph (keys, yaws); ``node_level`` (N,) friction level of each node
        (-1: unusable), or (2, N) per side (-1 where that side's sole cannot be: planning/node_heights.py),
        ``node_of_key`` (n_keys,); ``trunk``: the steps whose double support surely has an
        obstacle in its trunk box are left out (None: none); ``unusable``: a mask over keys
        where no sole can stand whatever its node's level (StanceGraph.surely_frictionless; None:
        none); ``support``: StanceGraph.support_test, whose keys where a sole surely lacks support
        are left out when the search reaches them (None: not tested); ``at_goal`` the planner's
        per-side goal masks over keys; ``reach`` the ReachRegion (left relative to right); ``lift_min`` the cheapest lift;
        ``stop_factor``: the backward search stops once the frontier passes this × the start's
        single supports' costs (``stance_cost_to_go``): the states beyond take a bound from the
        frontier.
        The bound is ~1 % under the true cost to go on open floors (5 mm × 0.025 rad step boxes), so
        the search need not look beyond the start; most of a map behind the start or off to the side
        is never settled. Measured with bench_planner (AVX-512 EPYC, medians of 5, two runs each):
        1.0 against 1.03 keeps the expansions within 6 % (box 1368 / 1287, the rest within 3) and
        plans 15-25 % faster on the long walks (8 m 1.2 against 1.6 s, 2 m around water 0.50-0.54
        against 0.63-0.64 s), the box alike (0.64-0.68 / 0.68-0.70 s); 1.03 against 1.1 had kept the
        expansions on 2 m and 4 m walks with the bound 30 % faster. ``max_settled`` caps the search
        (about 3 s on a slow 2-core machine). ``to_start``: the backward search is an A* toward the
        start (module docstring); False: a plain Dijkstra, the same costs where either settles."""
        n_cand = graph.n_grid // graph.params.yaw_count
        x, y = (np.ascontiguousarray(node_xy[:n_cand, i], dtype=np.float64) for i in (0, 1))  # grid nodes
        cell = self.CELL
        if n_cand:
            _, _, order, start, nx, ny, x0, y0 = buckets(x, y, cell)
        else:
            order, start, nx, ny, x0, y0 = np.zeros(0, np.int64), np.zeros(1, np.int64), 0, 0, 0.0, 0.0
        node_level = np.asarray(node_level)
        if node_level.ndim == 1:
            node_level = np.vstack([node_level, node_level])
        key_level = np.ascontiguousarray(node_level[:, node_of_key], dtype=np.int64)
        if unusable is not None:
            key_level[:, unusable] = -1
        n_l = len(bound.thresholds)
        levels_min = np.minimum.outer(np.arange(n_l), np.arange(n_l)).astype(np.int64)
        reach_arr = np.array([*reach.x, *reach.y, *reach.yaw], dtype=np.float64)
        n_yaw = graph.params.yaw_count
        angles = np.arange(n_yaw) * (2.0 * math.pi / n_yaw)
        s_l, s_r = graph.extra_keys[0], graph.extra_keys[1]
        grid_level = np.ascontiguousarray(node_level[:, :n_cand], dtype=np.int64)
        if trunk is not None:
            clearance, cgrid, prefix = trunk.distance, trunk.grid(), trunk.prefix
        else:
            clearance, cgrid, prefix = np.zeros((0, 0)), np.zeros(9), np.zeros((0, 1), np.int32)
        # the rate at the map's highest level: a wood floor takes no step as fast as the tables' fastest
        top = int(key_level.max()) if key_level.size and key_level.max() >= 0 else None
        toward = self._toward(graph, s_l, s_r, bound, top) if to_start else np.zeros(5)
        self.H, exact, self.settled = stance_cost_to_go(
                                   graph.px, graph.py, graph.pyaw, key_level, graph.n_grid, n_yaw, np.cos(angles),
                                   np.sin(angles), x, y, grid_level, order, start, nx, ny, x0, y0, cell,
                                   np.ascontiguousarray(at_goal[0]), np.ascontiguousarray(at_goal[1]), reach_arr,
                                   _step_by_yaw(bound), bound.step_place, np.array(bound.step_grid), levels_min,
                                   np.array([2 * s_r + 1, 2 * s_l], dtype=np.int64), float(stop_factor),
                                   int(max_settled), toward, np.ascontiguousarray(clearance, dtype=np.float64),
                                   cgrid, np.ascontiguousarray(prefix, dtype=np.int32), *self._support(support))
        self._H = float_table(self.H)
        self._exact = flag_table(exact)
        self._at_goal = (flag_table(at_goal[0]), flag_table(at_goal[1]))
        self._lift_min = lift_min

    @staticmethod
    def _support(support: tuple | None) -> tuple:
        """The kernel's (sstate, sgeo, spoints, sgrid): ``support`` or a test of nothing."""
        if support is not None:
            return support
        return np.zeros(0, np.int8), np.zeros(6), np.zeros((1, 3)), _point_grid(np.zeros((1, 2)))

    @staticmethod
    def _toward(graph, s_l: int, s_r: int, bound: MovementBound, top: int | None = None) -> np.ndarray:
        """(rate, offset, start centre x, y, radius): the start's two single supports (left on s_l,
        right on s_r) have their centres within the radius of the centre, so their heuristic is 0;
        the rate over the levels up to ``top``, the highest of any key (None: all)."""
        rate, o = centre_rate(bound, top)
        centres = []
        for key, side in ((s_l, 0), (s_r, 1)):
            sign = o if side == 1 else -o
            yaw = graph.pyaw[key]
            centres.append((graph.px[key] - math.sin(yaw) * sign, graph.py[key] + math.cos(yaw) * sign))
        (ax, ay), (bx, by) = centres
        return np.array([rate, o, (ax + bx) / 2.0, (ay + by) / 2.0, math.hypot(ax - bx, ay - by) / 2.0])

    def exact(self, state: tuple[int, int]) -> bool:
        """Whether ``__call__(state)`` reads only states the backward search settled (their relaxed
        cost itself, not the frontier's weaker bound): 1 or 0 (the search's hot path tests it)."""
        left, right = state
        e = self._exact
        if left >= 0 and right >= 0:
            return e[2 * right + 1] and e[2 * left]
        return e[2 * left] if left >= 0 else e[2 * right + 1]

    def __call__(self, state: tuple[int, int]) -> float:
        left, right = state
        H = self._H
        if left >= 0 and right >= 0:  # a double support: the start, or a goal (h = 0 there)
            if self._at_goal[0][left] and self._at_goal[1][right]:
                return 0.0
            return self._lift_min + min(H[2 * right + 1], H[2 * left])
        if left >= 0:
            return H[2 * left]
        return H[2 * right + 1]
