"""Keys where a sole surely lacks support: the relaxed stance graph's test of the map's edges and
holes, without evaluating the keys (planning/stance_bound.py).

Why: the relaxed graph takes a node as usable when a sole there has points under it and could read
enough friction; it does not fit the sole at each yaw. Along the map's edge that lets a relaxed walk
crab sideways with its soles half off the floor. On a suite scene whose water strip leaves only
18 cm of floor at either end, the relaxed walk went round it that way (its soles 11 cm over the
edge), so the bound never proved the goal unreachable, and the search expanded all 384 k states it
could reach (34 s) before it said so.

The test: a placement is valid only if at least ``min_support`` of the support cells over the sole
(terrain.py: ``n_l`` × ``n_w`` cells tiling the sole, a cell supported when a point inside it lies
on the sole's plane) are supported, and a cell holding no point is not. A cell whose centre lies
farther than its half diagonal from every point holds none. The distance comes from a grid: each
grid cell's distance to the nearest grid cell holding a point (an exact Euclidean transform), less
a grid cell's diagonal, is a lower bound of the true distance from any position in it. If the cells
surely empty leave less than ``min_support`` of the sole, no sole can be placed there at that yaw,
whatever its height or friction. A key none of whose four corner cells is surely empty is passed
over (four looks): it is then only not ruled out, which a lower bound allows.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

#: [m] the distance grid's cells
CELL = 0.01


@nb.njit(cache=True)
def _empty(x, y, reach, dist, grid):
    """Whether no point lies within ``reach`` of (x, y): off the grid, none does (it spans the
    points and a sole's reach beyond them)."""
    i = int(math.floor((x - grid[0]) / grid[2]))
    j = int(math.floor((y - grid[1]) / grid[2]))
    if i < 0 or j < 0 or i >= dist.shape[0] or j >= dist.shape[1]:
        return True
    return dist[i, j] - math.sqrt(2.0) * grid[2] > reach


@nb.njit(cache=True)
def _unsupported(px, py, pyaw, keys, hl, hw, n_l, n_w, max_empty, dist, grid):
    out = np.zeros(len(keys), np.bool_)
    dl, dw = hl / n_l, hw / n_w  # half the length and width of a support cell
    reach = math.hypot(dl, dw)
    total = n_l * n_w
    for t in range(len(keys)):
        key = keys[t]
        x, y, c, s = px[key], py[key], math.cos(pyaw[key]), math.sin(pyaw[key])
        ca = cb = 0.0  # a corner cell surely empty, if any
        for a in (-1.0, 1.0):
            for b in (-1.0, 1.0):
                u, v = a * (hl - dl), b * (hw - dw)
                if ca == 0.0 and _empty(x + c * u - s * v, y + s * u + c * v, reach, dist, grid):
                    ca, cb = a, b
        if ca == 0.0:
            continue
        # the cells from that corner on: off an edge the empty cells lie there, so the count passes
        # max_empty after a few (or the others rule it out)
        empty = held = 0
        for ii in range(n_l):
            u = -hl + (2 * (ii if ca < 0.0 else n_l - 1 - ii) + 1) * dl
            for jj in range(n_w):
                v = -hw + (2 * (jj if cb < 0.0 else n_w - 1 - jj) + 1) * dw
                if _empty(x + c * u - s * v, y + s * u + c * v, reach, dist, grid):
                    empty += 1
                else:
                    held += 1
            if empty > max_empty or held >= total - max_empty:
                break
        out[t] = empty > max_empty
    return out


def support_cells(half_l: float, half_w: float, support_cell: float) -> tuple[int, int]:
    """(n_l, n_w): the support cells along and across a sole of these half sizes (terrain.py's)."""
    return (max(1, math.ceil(2.0 * half_l / support_cell - 1e-9)),
            max(1, math.ceil(2.0 * half_w / support_cell - 1e-9)))


def surely_unsupported(px: np.ndarray, py: np.ndarray, pyaw: np.ndarray, keys: np.ndarray, half_l: float,
                       half_w: float, support_cell: float, min_support: float, points_xy: np.ndarray,
                       cell: float = CELL) -> np.ndarray:
    """Mask over ``keys`` (indices into the pose arrays): a sole of half sizes (``half_l``,
    ``half_w``) at that pose surely has less than ``min_support`` of its support cells (of
    ``support_cell``) holding a point of ``points_xy`` (module docstring)."""
    from scipy.ndimage import distance_transform_edt

    keys = np.ascontiguousarray(keys, dtype=np.int64)
    n_l, n_w = support_cells(half_l, half_w, support_cell)
    total = n_l * n_w
    max_empty = total - math.ceil(min_support * total - 1e-9)  # more empty cells than this: invalid
    xy = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    if not len(keys):
        return np.zeros(0, bool)
    if not len(xy):
        return np.ones(len(keys), bool)  # no point anywhere: no support anywhere
    pad = math.hypot(half_l, half_w) + 2.0 * cell
    x0, y0 = xy[:, 0].min() - pad, xy[:, 1].min() - pad
    nx = int(math.ceil((xy[:, 0].max() + pad - x0) / cell)) + 1
    ny = int(math.ceil((xy[:, 1].max() + pad - y0) / cell)) + 1
    occupied = np.zeros((nx, ny), bool)
    occupied[((xy[:, 0] - x0) / cell).astype(np.int64), ((xy[:, 1] - y0) / cell).astype(np.int64)] = True
    dist = distance_transform_edt(~occupied) * cell
    return _unsupported(np.ascontiguousarray(px, dtype=np.float64), np.ascontiguousarray(py, dtype=np.float64),
                        np.ascontiguousarray(pyaw, dtype=np.float64), keys, float(half_l), float(half_w), n_l, n_w,
                        int(max_empty), dist, np.array([x0, y0, cell]))
