"""Which positions a sole can get between by steps: the planner's quick proof that no plan exists.

A sole moves at most one step's travel per step and only between positions where it could stand,
so two positions further apart than that in every chain of usable positions are disconnected. The
components come from a union-find over a grid of cells (numba): the positions of a cell join at
once, and neighbouring cells are compared only until they join, not pair by pair.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@nb.njit(cache=True)
def buckets(x, y, r):
    """Positions (n ≥ 1) sorted into square cells of side ``r``: (cell column and row of each,
    their order by cell, each cell's start in that order, columns, rows, x and y of the grid origin)."""
    n = len(x)
    x0, y0 = x.min(), y.min()
    nx, ny = int((x.max() - x0) / r) + 1, int((y.max() - y0) / r) + 1
    cx, cy = np.empty(n, np.int64), np.empty(n, np.int64)
    for i in range(n):
        cx[i], cy[i] = min(int((x[i] - x0) / r), nx - 1), min(int((y[i] - y0) / r), ny - 1)
    key = cx * ny + cy
    order = np.argsort(key)
    start = np.searchsorted(key[order], np.arange(nx * ny + 1))
    return cx, cy, order, start, nx, ny, x0, y0


@nb.njit(cache=True)
def rectangle_cells(px, py, c, s, lx0, lx1, ly0, ly1, sign, x0, y0, cell):
    """The ``buckets`` cells (column and row ranges, inclusive, unclipped) of the bounding box of
    the rectangle p + sign·R·[lx0, lx1] × [ly0, ly1], R the rotation with cosine ``c`` and sine ``s``."""
    wx0, wx1, wy0, wy1 = np.inf, -np.inf, np.inf, -np.inf
    for lx in (lx0, lx1):
        for ly in (ly0, ly1):
            wx, wy = px + sign * (c * lx - s * ly), py + sign * (s * lx + c * ly)
            wx0, wx1, wy0, wy1 = min(wx0, wx), max(wx1, wx), min(wy0, wy), max(wy1, wy)
    return (int(math.floor((wx0 - x0) / cell)), int(math.floor((wx1 - x0) / cell)),
            int(math.floor((wy0 - y0) / cell)), int(math.floor((wy1 - y0) / cell)))


@nb.njit(cache=True)
def _union(parent, i, j):
    a, b = _find(parent, i), _find(parent, j)
    if a != b:
        parent[max(a, b)] = min(a, b)  # a component's root stays its least index


@nb.njit(cache=True)
def _components(x, y, r):
    """Union-find labels (each component's least index) of the positions within ``r`` chains.
    On cells of side r/√2 (a hair less) any two positions of one cell lie within ``r``: a cell's
    positions are joined at once, and two cells (at most two apart) are compared point by point
    only while they are in different components, until one pair is close enough."""
    n = len(x)
    parent = np.arange(n)
    if n == 0:
        return parent
    side = r / math.sqrt(2.0) * (1.0 - 1e-9)
    cx, cy, order, start, nx, ny, _, _ = buckets(x, y, side)
    r2 = r * r
    for c in range(nx * ny):
        for t in range(start[c] + 1, start[c + 1]):
            _union(parent, order[start[c]], order[t])
    for c in range(nx * ny):
        if start[c] == start[c + 1]:
            continue
        ix, iy = c // ny, c % ny
        for jx in range(ix, min(ix + 3, nx)):
            for jy in range(max(iy - 2, 0), min(iy + 3, ny)):
                d = jx * ny + jy
                if d <= c or start[d] == start[d + 1]:
                    continue
                if _find(parent, order[start[c]]) == _find(parent, order[start[d]]):
                    continue
                joined = False
                for t in range(start[c], start[c + 1]):
                    i = order[t]
                    for u in range(start[d], start[d + 1]):
                        j = order[u]
                        if (x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2 <= r2:
                            _union(parent, i, j)
                            joined = True
                            break
                    if joined:
                        break
    for i in range(n):
        parent[i] = _find(parent, i)
    return parent


def connected_labels(xy: np.ndarray, step: float) -> np.ndarray:
    """(N,) component label of each of the (N, 2) positions ``xy`` [m], two positions being
    connected when a chain of positions joins them with gaps of at most ``step`` [m]."""
    if not step > 0.0 or not math.isfinite(step):
        raise ValueError(f"step must be a positive length, got {step}")
    xy = np.ascontiguousarray(xy, dtype=np.float64).reshape(-1, 2)
    return _components(xy[:, 0].copy(), xy[:, 1].copy(), float(step))
