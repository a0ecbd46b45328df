"""Keys where a sole surely lacks support: the relaxed stance graph's test of the map's edges and
holes (planning/stance_bound.py), run in its backward search on the keys it reaches there.

Why: the relaxed graph takes a node as usable when a sole there has points under it and could read
enough friction; it does not fit the sole at each yaw. Along the map's edge that lets a relaxed walk
crab sideways with its soles half off the floor. On a suite scene whose water strip leaves only
18 cm of floor at either end, the relaxed walk went round it that way (its soles 11 cm over the
edge), so the bound never proved the goal unreachable, and the search expanded all 384 k states it
could reach (34 s) before it said so; on another the relaxed walk hugged the edge with soles 2-4 cm
over it and the search took 11 k expansions where 0.7 k do.

The test: a placement is valid only if at least ``min_support`` of the support cells over the sole
(terrain.py: ``n_l`` × ``n_w`` cells tiling the sole, a cell supported when a point inside it lies
on the sole's plane) are supported. Here a cell counts as supported when any point lies inside it,
by terrain.py's own cell arithmetic, so the count is never below the evaluation's: fewer than
``min_support`` means no sole can be placed there at that yaw, whatever its height or friction.
It costs a range search per key (~3 µs), so it runs only on keys near the map's edge or a hole (a
coarse grid cell without points within the sole's reach) and only when the backward search would
otherwise lower a state's bound through that key; each answer is kept.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from friction_walk.planning.terrain import _points_within

#: [m] the coarse grid that tells the keys near an edge or a hole: a 1 cm cloud leaves none of its
#: cells empty inside the floor
EDGE_CELL = 0.04
#: ``support_state`` of a key: not near an edge, still to test, tested and unsupported, supported
FAR, UNKNOWN, UNSUPPORTED, SUPPORTED = 2, -1, 0, 1


def support_cells(half_l: float, half_w: float, support_cell: float) -> tuple[int, int]:
    """(n_l, n_w): the support cells along and across a sole of these half sizes (terrain.py's)."""
    return (max(1, math.ceil(2.0 * half_l / support_cell - 1e-9)),
            max(1, math.ceil(2.0 * half_w / support_cell - 1e-9)))


def support_geometry(half_l: float, half_w: float, support_cell: float, min_support: float,
                     yaw_count: int = 0) -> np.ndarray:
    """(half_l, half_w, n_l, n_w, max_empty, yaw_count): what ``key_unsupported`` takes; a sole
    with more than ``max_empty`` empty support cells has less than ``min_support`` of them. With an
    even ``yaw_count`` (the grid keys' yaw set) a key's answer is also its half turn's."""
    n_l, n_w = support_cells(half_l, half_w, support_cell)
    total = n_l * n_w
    return np.array([half_l, half_w, n_l, n_w, total - math.ceil(min_support * total - 1e-9), yaw_count],
                    dtype=np.float64)


@nb.njit(cache=True)
def key_unsupported(x, y, c, s, geometry, points, grid):
    """Whether the sole at (x, y) with its yaw's cosine ``c`` and sine ``s`` has more than
    ``max_empty`` support cells holding no point (``geometry`` = ``support_geometry``; ``points``
    and ``grid`` the terrain's, as its sole kernel takes them). A point within rounding of a cell's
    edge counts for the cells on both sides, so the count of cells held is never below terrain.py's
    (whatever its rounding) and is the same for the sole turned by half a turn (the same rectangle,
    its cells mirrored)."""
    hl, hw = geometry[0], geometry[1]
    n_l, n_w, max_empty = int(geometry[2]), int(geometry[3]), int(geometry[4])
    scale_l, scale_w = n_l / (2.0 * hl), n_w / (2.0 * hw)
    e = 1e-9  # [m] rounding
    held = np.zeros(n_l * n_w, np.bool_)
    count = 0
    for p in _points_within(x, y, math.hypot(hl, hw) + e, points, grid):
        dx, dy = points[p, 0] - x, points[p, 1] - y
        u, v = c * dx + s * dy, c * dy - s * dx  # terrain._one_yaw's arithmetic
        if abs(u) > hl + e or abs(v) > hw + e:
            continue
        fi, fj = (u + hl) * scale_l, (v + hw) * scale_w
        i0, i1 = max(int(math.floor(fi - e * scale_l)), 0), min(int(math.floor(fi + e * scale_l)), n_l - 1)
        j0, j1 = max(int(math.floor(fj - e * scale_w)), 0), min(int(math.floor(fj + e * scale_w)), n_w - 1)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                if not held[i * n_w + j]:
                    held[i * n_w + j] = True
                    count += 1
    return n_l * n_w - count > max_empty


@nb.njit(cache=True)
def unsupported_at(key, state, px, py, pyaw, geometry, points, grid):
    """``key_unsupported`` of a grid key, answered from ``state`` (by key: FAR and SUPPORTED
    False, UNSUPPORTED True, UNKNOWN tested now and kept, for its half turn too)."""
    v = state[key]
    if v == UNKNOWN:
        v = UNSUPPORTED if key_unsupported(px[key], py[key], math.cos(pyaw[key]), math.sin(pyaw[key]), geometry,
                                           points, grid) else SUPPORTED
        state[key] = v
        n_yaw = int(geometry[5])
        if n_yaw > 0 and n_yaw % 2 == 0:
            j = key % n_yaw
            state[key - j + (j + n_yaw // 2) % n_yaw] = v
    return v == UNSUPPORTED


def support_state(node_xy: np.ndarray, yaw_count: int, points_xy: np.ndarray, reach: float,
                  cell: float = EDGE_CELL) -> np.ndarray:
    """(n_nodes · yaw_count,) int8 by grid key (node · yaw_count + yaw index): UNKNOWN where the
    node lies within ``reach`` (the sole's half diagonal) and a cell diagonal of a ``cell`` grid
    cell holding no point, or off that grid; FAR elsewhere, not tested (a key left untested is only
    not ruled out: with points in every coarse cell around, a support cell is seldom empty)."""
    from scipy.ndimage import distance_transform_edt

    xy = np.asarray(node_xy, dtype=np.float64).reshape(-1, 2)
    pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    near = np.ones(len(xy), bool)
    if len(pts) and len(xy):
        pad = reach + 2.0 * cell
        x0, y0 = pts[:, 0].min() - pad, pts[:, 1].min() - pad
        nx = int(math.ceil((pts[:, 0].max() + pad - x0) / cell)) + 1
        ny = int(math.ceil((pts[:, 1].max() + pad - y0) / cell)) + 1
        occupied = np.zeros((nx, ny), bool)
        occupied[((pts[:, 0] - x0) / cell).astype(np.int64), ((pts[:, 1] - y0) / cell).astype(np.int64)] = True
        to_empty = distance_transform_edt(occupied) * cell  # from each cell's centre to the nearest empty one's
        i = np.floor((xy[:, 0] - x0) / cell).astype(np.int64)
        j = np.floor((xy[:, 1] - y0) / cell).astype(np.int64)
        on = (i >= 0) & (j >= 0) & (i < nx) & (j < ny)
        near[on] = to_empty[i[on], j[on]] <= reach + math.sqrt(2.0) * cell
    return np.repeat(np.where(near, UNKNOWN, FAR).astype(np.int8), yaw_count)


@nb.njit(cache=True)
def _all_unsupported(keys, state, px, py, pyaw, geometry, points, grid):
    out = np.zeros(len(keys), np.bool_)
    for t in range(len(keys)):
        out[t] = unsupported_at(keys[t], state, px, py, pyaw, geometry, points, grid)
    return out


def surely_unsupported(keys: np.ndarray, state: np.ndarray, px: np.ndarray, py: np.ndarray, pyaw: np.ndarray,
                       geometry: np.ndarray, points: np.ndarray, grid) -> np.ndarray:
    """``unsupported_at`` of every key of ``keys`` (grid keys), all at once: the tests' view."""
    return _all_unsupported(np.ascontiguousarray(keys, dtype=np.int64), state, px, py, pyaw, geometry, points, grid)
