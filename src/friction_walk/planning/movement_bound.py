"""Lower bounds of what one movement of a sole costs, from the oracle: the per-step costs of the
footstep planner's terrain heuristic (planning/goal_bound.py).

A *movement* of sole B is its lift from a double support (A, B_prev) and its placement next to the
stance sole A: cost LIFT(B_prev in A's frame) + PLACE(B in A's frame), travel |B - B_prev|. Every
plan's cost is the sum of its soles' movements (the last placement of each sole ends one).

Why couple cost and travel: the cheapest lift and the cheapest placement are short steps, while a
long walk is made of long ones; the step-count bound of eq. (5) multiplies the cheapest costs by
the longest travel and so stays ~30 % under a long walk's cost. ``movement[b, l, p]`` is instead
the least cost of a movement that travels at least ``b · travel_step``, so a Dijkstra that charges
each hop by its length stays a lower bound and is tight for long steps.

How it stays a bound: the reach region (where A may lie relative to B_prev, and B relative to A) is
cut into small boxes; per box the cost is bounded below by the least table entry among the grid
points of the cells it overlaps (an interpolated cost is a convex combination of its corners, a
clamped pose reads the border; at friction level ``l`` only the timing pairs whose f_RCOF ≤ that
level's threshold count, and a feasible interpolated entry needs every corner to fit), and per
pair of boxes the travel is bounded above (interval arithmetic on the rotation). Friction enters
as a level: a quantile Q reads the first threshold ≥ Q (more timings allowed: a lower cost).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from friction_walk.planning.oracle import ReachRegion

#: [m] resolution of the travel axis of ``MovementBound.movement``
TRAVEL_STEP = 0.005
#: a box's part in an oracle cell that comes this close (in cell widths) to a face reaches it
FACE_SNAP = 1e-9


@dataclass(frozen=True)
class MovementBound:
    """Least costs of a movement and of a placement, by travel and friction level."""

    travel_step: float  # [m]
    thresholds: np.ndarray  # (L,) ascending friction thresholds; the last is inf (any timing)
    movement: np.ndarray  # (T, L, L): least lift + place cost of a movement travelling ≥ b·travel_step, by
    #                       the friction levels of its lift and of its placement; inf beyond the longest
    place: np.ndarray  # (L,) least cost of a placement by friction level
    floor: float  # no transition at a friction ≤ this
    # per box of the new sole B in the frame of a left stance sole A (grid ``step_grid`` = x0, y0,
    # yaw0, box sizes dx, dy, dyaw; B's offsets mirrored for a right stance sole) and friction level
    # (of the lower of the two soles): the least cost of putting B down (``step_place``) and of the
    # whole folded step, B put down then A lifted (``step``): planning/stance_bound.py
    step: np.ndarray | None = None  # (nx, ny, nyaw, L)
    step_place: np.ndarray | None = None  # (nx, ny, nyaw, L)
    step_grid: tuple[float, float, float, float, float, float] | None = None

    def levels(self, friction: np.ndarray) -> np.ndarray:
        """(N,) level of each friction upper bound: the first threshold ≥ it; -1 where ≤ ``floor``."""
        friction = np.asarray(friction, dtype=np.float64)
        lvl = np.searchsorted(self.thresholds, friction, side="left").astype(np.int64)
        lvl = np.minimum(lvl, len(self.thresholds) - 1)
        lvl[~(friction > self.floor)] = -1
        return lvl


def constant_bound(lift: float, place: float, max_travel: float, floor: float,
                   reach: ReachRegion | None = None) -> MovementBound:
    """The bound for an oracle that only gives its cheapest lift and placement (the physical model):
    every movement up to ``max_travel`` costs at least their sum, whatever the friction; every step
    in ``reach`` (when given) at least that too."""
    n = int(max_travel / TRAVEL_STEP) + 2
    movement = np.full((n, 1, 1), lift + place)
    movement[n - 1] = math.inf
    steps = {}
    if reach is not None:
        size = (reach.x[1] - reach.x[0], reach.y[1] - reach.y[0], reach.yaw[1] - reach.yaw[0])
        steps = dict(step=np.full((1, 1, 1, 1), lift + place), step_place=np.full((1, 1, 1, 1), place),
                     step_grid=(reach.x[0], -reach.y[1], -reach.yaw[1], *(max(v, 1e-9) for v in size)))
    return MovementBound(TRAVEL_STEP, np.array([math.inf]), movement, np.array([place]), floor, **steps)


@nb.njit(cache=True)
def _cell_range(axis, lo, hi):
    """Cells (index of their lower grid point) that [lo, hi] overlaps, the interval clamped to the
    axis as the oracle clamps poses."""
    n = len(axis)
    if n == 1:
        return 0, 0
    lo, hi = min(max(lo, axis[0]), axis[n - 1]), min(max(hi, axis[0]), axis[n - 1])
    i0 = 0
    while i0 < n - 2 and axis[i0 + 1] <= lo:
        i0 += 1
    i1 = i0
    while i1 < n - 2 and axis[i1 + 1] < hi:
        i1 += 1
    return i0, i1


@nb.njit(cache=True)
def _face_bound(cost, rcof, t, i, ni, j, nj, k, nk, lo3, hi3, threshold):
    """The least cost at timing ``t`` over the box's part in a cell (weights ``lo3``..``hi3`` of the
    upper corners) where not every corner fits ``threshold``: the oracle weighs only the corners of
    nonzero weight and takes their largest f_RCOF, so a pose is feasible only on a face of the cell
    (some axes at weight 0 or 1) that the box reaches and whose corners all fit. On such a face the
    cost is multilinear in the free axes, so its least value over the box's part there is at one
    of that part's vertices (the least of the face's corners was up to 10 % lower where a box
    touches a cell only at a face: a step's relative yaw of 0, on the tables' grid line, issue 18).
    inf when the box reaches no such face (it lies inside the cell, away from the fitting corners)."""
    best = np.inf
    for mx in range(3):  # per axis: 0 = the lower face (weight 0), 1 = the upper face, 2 = anywhere
        if (mx == 0 and lo3[0] > 0.0) or (mx == 1 and hi3[0] < 1.0):
            continue
        for my in range(3):
            if (my == 0 and lo3[1] > 0.0) or (my == 1 and hi3[1] < 1.0):
                continue
            for ma in range(3):
                if (ma == 0 and lo3[2] > 0.0) or (ma == 1 and hi3[2] < 1.0):
                    continue
                fixed = (mx, my, ma)
                ok = True
                for ci in range(2):
                    for cj in range(2):
                        for ck in range(2):
                            if not _on_face(fixed, ci, cj, ck):
                                continue
                            cv, rv = cost[ni if ci else i, nj if cj else j, nk if ck else k, t], \
                                rcof[ni if ci else i, nj if cj else j, nk if ck else k, t]
                            if not (math.isfinite(cv) and rv <= threshold):
                                ok = False
                if not ok:
                    continue
                best = min(best, _least_at_vertices(cost, t, i, ni, j, nj, k, nk, lo3, hi3, fixed))
    return best


@nb.njit(cache=True)
def _least_at_vertices(cost, t, i, ni, j, nj, k, nk, lo3, hi3, fixed):
    """The least multilinear interpolation of the cell's costs at timing ``t`` over the vertices of
    the box's part (weights ``lo3``..``hi3`` of the upper corners) on the face ``fixed`` (per axis
    0/1: weight fixed there, 2: free; (2, 2, 2): the whole cell), from the face's corners alone."""
    best = np.inf
    for vx in range(2 if fixed[0] == 2 else 1):
        for vy in range(2 if fixed[1] == 2 else 1):
            for va in range(2 if fixed[2] == 2 else 1):
                w0 = (hi3[0] if vx else lo3[0]) if fixed[0] == 2 else float(fixed[0])
                w1 = (hi3[1] if vy else lo3[1]) if fixed[1] == 2 else float(fixed[1])
                w2 = (hi3[2] if va else lo3[2]) if fixed[2] == 2 else float(fixed[2])
                c = 0.0
                for ci in range(2):
                    fx = w0 if ci else 1.0 - w0
                    for cj in range(2):
                        fy = w1 if cj else 1.0 - w1
                        for ck in range(2):
                            fa = w2 if ck else 1.0 - w2
                            if _on_face(fixed, ci, cj, ck) and fx * fy * fa > 0.0:
                                c += fx * fy * fa * cost[ni if ci else i, nj if cj else j, nk if ck else k, t]
                best = min(best, c)
    return best


@nb.njit(cache=True)
def _on_face(fixed, ci, cj, ck):
    """Is corner (ci, cj, ck) of a cell on the face ``fixed`` (per axis 0/1: that side, 2: free)?"""
    return ((fixed[0] == 2 or fixed[0] == ci) and (fixed[1] == 2 or fixed[1] == cj)
            and (fixed[2] == 2 or fixed[2] == ck))


@nb.njit(cache=True)
def _box_lower_bounds(ax, ay, aa, cost, rcof, thresholds, boxes):
    """(N, L): per box (x0, x1, y0, y1, a0, a1) and friction level, a lower bound of the oracle's
    cost anywhere in the box (``cost``, ``rcof``: one kind's tables, (x, y, yaw, timing)).

    Per oracle cell the box overlaps and timing pair: where all 8 corners fit the level (finite,
    f_RCOF ≤ threshold) the cost is multilinear in the cell, so its least value over the box's part
    in the cell is at one of that part's vertices; where only some fit, see ``_face_bound``."""
    n_l, n_t = len(thresholds), cost.shape[3]
    out = np.full((len(boxes), n_l), np.inf)
    lo3, hi3 = np.empty(3), np.empty(3)
    for b in range(len(boxes)):
        bx0, bx1 = min(max(boxes[b, 0], ax[0]), ax[-1]), min(max(boxes[b, 1], ax[0]), ax[-1])
        by0, by1 = min(max(boxes[b, 2], ay[0]), ay[-1]), min(max(boxes[b, 3], ay[0]), ay[-1])
        ba0, ba1 = min(max(boxes[b, 4], aa[0]), aa[-1]), min(max(boxes[b, 5], aa[0]), aa[-1])
        i0, i1 = _cell_range(ax, bx0, bx1)
        j0, j1 = _cell_range(ay, by0, by1)
        k0, k1 = _cell_range(aa, ba0, ba1)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                for k in range(k0, k1 + 1):
                    ni, nj, nk = min(i + 1, len(ax) - 1), min(j + 1, len(ay) - 1), min(k + 1, len(aa) - 1)
                    # the box's part in this cell, as weights of the upper corners
                    for d, (axis, c0, c1, v0, v1) in enumerate(((ax, i, ni, bx0, bx1), (ay, j, nj, by0, by1),
                                                                (aa, k, nk, ba0, ba1))):
                        span = axis[c1] - axis[c0]
                        if span <= 0.0:
                            lo3[d], hi3[d] = 0.0, 0.0
                        else:
                            lo3[d] = min(max((v0 - axis[c0]) / span, 0.0), 1.0)
                            hi3[d] = min(max((v1 - axis[c0]) / span, 0.0), 1.0)
                            # a box edge a rounding error off a grid line reaches the face there: the
                            # oracle drops corners of weight ≤ 1e-12, so a pose on the line weighs the
                            # face alone (cheaper timings can fit there than in the cell)
                            if lo3[d] < FACE_SNAP:
                                lo3[d] = 0.0
                            if hi3[d] > 1.0 - FACE_SNAP:
                                hi3[d] = 1.0
                    for t in range(n_t):
                        r_max, fit_min = 0.0, np.inf  # the cell's largest f_RCOF; least cost per level below
                        all_finite = True
                        for ci in (i, ni):
                            for cj in (j, nj):
                                for ck in (k, nk):
                                    cv, rv = cost[ci, cj, ck, t], rcof[ci, cj, ck, t]
                                    if not (math.isfinite(cv) and math.isfinite(rv)):
                                        all_finite = False
                                    elif rv > r_max:
                                        r_max = rv
                        vertex_min = (_least_at_vertices(cost, t, i, ni, j, nj, k, nk, lo3, hi3, (2, 2, 2))
                                      if all_finite else np.inf)
                        for lv in range(n_l):
                            if all_finite and r_max <= thresholds[lv]:
                                bound = vertex_min
                            else:
                                bound = _face_bound(cost, rcof, t, i, ni, j, nj, k, nk, lo3, hi3, thresholds[lv])
                            if bound < out[b, lv]:
                                out[b, lv] = bound
    return out


def _split(lo: float, hi: float, size: float) -> np.ndarray:
    """(n, 2) consecutive intervals of at most ``size`` covering [lo, hi]."""
    n = max(1, int(math.ceil((hi - lo) / size - 1e-9)))
    e = np.linspace(lo, hi, n + 1)
    return np.column_stack([e[:-1], e[1:]])


def _boxes(xs: np.ndarray, ys: np.ndarray, ans: np.ndarray) -> np.ndarray:
    """(nx·ny·na, 6) boxes (x0, x1, y0, y1, a0, a1): every combination of the intervals."""
    ix, iy, ia = (g.ravel() for g in np.meshgrid(np.arange(len(xs)), np.arange(len(ys)), np.arange(len(ans)),
                                                 indexing="ij"))
    return np.column_stack([xs[ix], ys[iy], ans[ia]])


@nb.njit(cache=True)
def _movement_table(cu, ru, lift_lb, cv, rv, place_lb, step, n_bins):
    """movement[b, l, p] = min over box pairs (u, v) whose travel can reach b·step of
    lift_lb[u, l] + place_lb[v, p]; per u, the placements' bound by reachable travel bin first."""
    n_l = lift_lb.shape[1]
    out = np.full((n_bins, n_l, n_l), np.inf)
    best_v = np.empty((n_bins, n_l))
    for u in range(len(cu)):
        best_v[:] = np.inf
        for v in range(len(cv)):
            d = math.hypot(cv[v, 0] - cu[u, 0], cv[v, 1] - cu[u, 1]) + ru[u] + rv[v]  # ≥ any travel of the pair
            b = min(int(d / step), n_bins - 1)
            for p in range(n_l):
                if place_lb[v, p] < best_v[b, p]:
                    best_v[b, p] = place_lb[v, p]
        for b in range(n_bins - 2, -1, -1):  # travel ≥ b·step: every pair whose bin is ≥ b
            for p in range(n_l):
                if best_v[b + 1, p] < best_v[b, p]:
                    best_v[b, p] = best_v[b + 1, p]
        for b in range(n_bins):
            for l in range(n_l):
                for p in range(n_l):
                    c = lift_lb[u, l] + best_v[b, p]
                    if c < out[b, l, p]:
                        out[b, l, p] = c
    return out


def table_bound(tables, reach: ReachRegion, levels: int = 8, box: float = 0.01, yaw_box: float = 0.05,
                step_box: float = 0.005, step_yaw_box: float = 0.025, rcof: np.ndarray | None = None,
                frictions: np.ndarray | None = None) -> MovementBound:
    """``MovementBound`` of oracle tables (planning/oracle_tables.OracleTables) on ``reach`` (the
    left sole relative to the right one), with friction levels ``levels`` − 1 thresholds spaced
    geometrically over the tables' f_RCOF, plus ``frictions`` (the quantiles the planner will meet:
    its materials'; a friction at a threshold loses nothing to the level), and boxes of ``box`` [m]
    × ``box`` × ``yaw_box`` [rad] for the movements, of ``step_box`` × ``step_box`` ×
    ``step_yaw_box`` for the folded steps. ``rcof``: the f_RCOF the oracle holds to Q
    (``TableOracle.effective_rcof``: margin and swing included), default the tables' own; with
    less than the oracle asks the bound stays admissible but loose.

    Why geometric levels: a level is the friction of its threshold, and a friction between two
    thresholds is bounded at the higher one, as if faster timings fitted; quantiles of the tables'
    values crowd the thresholds where the slow timings are (f_RCOF below 0.1) and leave the fast
    gait, where walks on real floors happen (Q 0.35-0.9), in one level: the bound there was the
    fastest timing's cost, 1.6x under the cost on grass.

    Why finer boxes for the steps: the stance bound (planning/stance_bound.py) adds one box bound
    per step, so each box's slack accumulates along a walk; at 1 cm × 0.05 rad a 4 m walk's bound
    stayed 1.3 % under its cost and the search expanded 2.6 k states, at 5 mm × 0.025 rad 0.8 %
    and ~1.4 k. The movement table pairs every lift box with every placement box (quadratic), so it
    keeps the coarser ones."""
    from friction_walk.planning.oracle_tables import LIFT, PLACE
    g = tables.grid
    axes = tuple(np.asarray(a, dtype=np.float64) for a in (g.x, g.y, g.yaw))
    cost = np.asarray(tables.cost, dtype=np.float64)
    rcof = np.asarray(tables.rcof if rcof is None else rcof, dtype=np.float64)
    ok = np.isfinite(cost) & np.isfinite(rcof)
    finite = rcof[ok]
    if finite.size == 0:
        raise ValueError("the oracle tables hold no feasible entry")
    lo, hi = float(finite.min()), float(finite.max())
    qs = np.geomspace(lo, hi, max(levels - 1, 1)) if hi > lo else np.array([lo])
    if frictions is not None:
        f = np.asarray(frictions, dtype=np.float64)
        qs = np.concatenate([qs, f[np.isfinite(f) & (f > lo) & (f < hi)]])
    qs = np.unique(qs)
    thresholds = np.concatenate([qs[qs < hi], [math.inf]])
    kind_args = {kind: (*axes, np.ascontiguousarray(cost[kind]), np.ascontiguousarray(rcof[kind]), thresholds)
                 for kind in (LIFT, PLACE)}

    # placements: B (a right sole) in the frame of a left stance sole A = the reach region mirrored
    xs, ys, ans = _split(*reach.x, box), _split(-reach.y[1], -reach.y[0], box), _split(-reach.yaw[1], -reach.yaw[0], yaw_box)
    v = _boxes(xs, ys, ans)
    cv = np.column_stack([(v[:, 0] + v[:, 1]) / 2, (v[:, 2] + v[:, 3]) / 2])
    rv = np.hypot((v[:, 1] - v[:, 0]) / 2, (v[:, 3] - v[:, 2]) / 2)
    place_lb = _box_lower_bounds(*kind_args[PLACE], v)
    # lifts: B_prev in A's frame, where A (left) was placed at r in the reach region of B_prev:
    # u = (-R(-ψ) r_xy, -ψ); a box of r maps into a disc (centre -R(-ψc) c, radius |r - c| + |c|·hψ)
    rx, ry, ra = _split(*reach.x, box), _split(*reach.y, box), _split(*reach.yaw, yaw_box)
    r = _boxes(rx, ry, ra)
    c = np.column_stack([(r[:, 0] + r[:, 1]) / 2, (r[:, 2] + r[:, 3]) / 2])
    psi, h_psi = (r[:, 4] + r[:, 5]) / 2, (r[:, 5] - r[:, 4]) / 2
    cu = -np.column_stack([np.cos(psi) * c[:, 0] + np.sin(psi) * c[:, 1], -np.sin(psi) * c[:, 0] + np.cos(psi) * c[:, 1]])
    ru = np.hypot((r[:, 1] - r[:, 0]) / 2, (r[:, 3] - r[:, 2]) / 2) + np.hypot(c[:, 0], c[:, 1]) * h_psi
    u = np.column_stack([cu[:, 0] - ru, cu[:, 0] + ru, cu[:, 1] - ru, cu[:, 1] + ru, -r[:, 5], -r[:, 4]])
    lift_lb = _box_lower_bounds(*kind_args[LIFT], u)
    # beyond every pair's travel (triangle inequality), so the last bin stays inf
    longest = float(np.hypot(cv[:, 0], cv[:, 1]).max() + np.hypot(cu[:, 0], cu[:, 1]).max() + rv.max() + ru.max())
    n_bins = int(longest / TRAVEL_STEP) + 2
    movement = _movement_table(cu, ru, lift_lb, cv, rv, place_lb, TRAVEL_STEP, n_bins)
    # a folded step: B put down at v (its placement bound at the steps' boxes), then A lifted from
    # the double support: A in B's frame is the inverse of v, mirrored to a left stance (the
    # tables'): a disc as for u
    xs, ys, ans = (_split(*reach.x, step_box), _split(-reach.y[1], -reach.y[0], step_box),
                   _split(-reach.yaw[1], -reach.yaw[0], step_yaw_box))
    v = _boxes(xs, ys, ans)
    cv = np.column_stack([(v[:, 0] + v[:, 1]) / 2, (v[:, 2] + v[:, 3]) / 2])
    rv = np.hypot((v[:, 1] - v[:, 0]) / 2, (v[:, 3] - v[:, 2]) / 2)
    step_place_lb = _box_lower_bounds(*kind_args[PLACE], v)
    psi_v, h_psi_v = (v[:, 4] + v[:, 5]) / 2, (v[:, 5] - v[:, 4]) / 2
    inv = -np.column_stack([np.cos(psi_v) * cv[:, 0] + np.sin(psi_v) * cv[:, 1],
                            -np.sin(psi_v) * cv[:, 0] + np.cos(psi_v) * cv[:, 1]])
    inv[:, 1] = -inv[:, 1]
    r_inv = rv + np.hypot(cv[:, 0], cv[:, 1]) * h_psi_v
    w = np.column_stack([inv[:, 0] - r_inv, inv[:, 0] + r_inv, inv[:, 1] - r_inv, inv[:, 1] + r_inv, v[:, 4], v[:, 5]])
    shape = (len(xs), len(ys), len(ans), len(thresholds))
    step = (step_place_lb + _box_lower_bounds(*kind_args[LIFT], w)).reshape(shape)
    grid = (float(xs[0, 0]), float(ys[0, 0]), float(ans[0, 0]), float(xs[0, 1] - xs[0, 0]), float(ys[0, 1] - ys[0, 0]),
            float(ans[0, 1] - ans[0, 0]))
    finite_rcof = float(np.nextafter(finite.min(), 0.0))
    return MovementBound(TRAVEL_STEP, thresholds, movement, place_lb.min(axis=0), finite_rcof, step,
                         step_place_lb.reshape(shape), grid)


def movement_bound(oracle, reach: ReachRegion, max_travel: float,
                   frictions: tuple[float, ...] = ()) -> MovementBound:
    """The bound of ``oracle`` on ``reach``: from its tables when it has them (TableOracle; with
    ``frictions`` among its levels, ``table_bound``), else its cheapest lift and placement
    (``constant_bound``). Kept on the oracle, one per reach region and frictions: a planner is
    built per cloud, the oracle once per process."""
    cache = getattr(oracle, "_movement_bounds", None)
    if cache is None:
        cache = {}
        try:
            oracle._movement_bounds = cache
        except AttributeError:  # an oracle that takes no attributes: compute each time
            pass
    key = (tuple(reach.x), tuple(reach.y), tuple(reach.yaw), float(max_travel), tuple(map(float, frictions)))
    if key not in cache:
        tables = getattr(oracle, "tables", None)
        if tables is not None:
            b = table_bound(tables, reach, rcof=getattr(oracle, "effective_rcof", None),
                            frictions=np.asarray(frictions, dtype=np.float64))
            cache[key] = MovementBound(b.travel_step, b.thresholds, b.movement, b.place, oracle.friction_floor(),
                                       b.step, b.step_place, b.step_grid)
        else:
            cache[key] = constant_bound(*oracle.min_step_costs(reach), max_travel, oracle.friction_floor(), reach)
    return cache[key]
