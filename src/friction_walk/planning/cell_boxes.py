"""Does an oriented rectangle surely hold one of a set of points? A conservative test on a fine
grid, cheap enough to run inside the footstep planner's relaxed searches (numba).

The points are rasterized on cells of ``cell`` metres and counted up each column of the grid
(``prefix[i, j]``: the occupied cells 0..j-1 of column i). A rectangle holds a point for sure when
a cell wholly inside it is occupied. Per column the cells wholly inside form one run, bounded by
the rectangle's chords along the column's two sides (a convex shape's lower edge is convex and its
upper edge concave, so their extremes over the column lie at its sides): one subtraction per
column, ~0.5 µs per rectangle of 0.3 × 0.45 m on 5 mm cells. Points in cells the rectangle only
cuts are missed, so the answer "holds" is always right, and "free" may be wrong within a cell's
diagonal of its edges: what a lower bound needs (planning/stance_bound.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np


@dataclass(frozen=True)
class CellCounts:
    """Points on a grid, counted up each column: ``box_holds_a_cell``'s ``prefix`` and ``grid``."""

    prefix: np.ndarray  # (nx, ny + 1) int32; (0, 1) without points
    x0: float
    y0: float
    cell: float

    @classmethod
    def of(cls, xy: np.ndarray, cell: float, pad: float = 0.0) -> "CellCounts":
        """The points ``xy`` (K, 2) on cells of ``cell`` [m], the grid reaching ``pad`` beyond them."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if not len(xy):
            return cls(np.zeros((0, 1), np.int32), 0.0, 0.0, float(cell))
        x0, y0 = xy[:, 0].min() - pad - cell, xy[:, 1].min() - pad - cell
        nx = int(math.ceil((xy[:, 0].max() + pad + cell - x0) / cell)) + 1
        ny = int(math.ceil((xy[:, 1].max() + pad + cell - y0) / cell)) + 1
        return cls.on(xy, float(x0), float(y0), float(cell), nx, ny)

    @classmethod
    def on(cls, xy: np.ndarray, x0: float, y0: float, cell: float, nx: int, ny: int) -> "CellCounts":
        """The points ``xy`` (all on the grid) on a given grid of nx × ny cells from (x0, y0)."""
        occupied = np.zeros((nx, ny), bool)
        occupied[((xy[:, 0] - x0) / cell).astype(np.int64), ((xy[:, 1] - y0) / cell).astype(np.int64)] = True
        prefix = np.zeros((nx, ny + 1), np.int32)
        prefix[:, 1:] = np.cumsum(occupied, axis=1)
        return cls(prefix, float(x0), float(y0), float(cell))

    @property
    def grid(self) -> np.ndarray:
        """(x0, y0, cell), as ``box_holds_a_cell`` takes it."""
        return np.array([self.x0, self.y0, self.cell], dtype=np.float64)

    def keys_hold(self, px: np.ndarray, py: np.ndarray, pyaw: np.ndarray, keys: np.ndarray, half_l: float,
                  half_w: float) -> np.ndarray:
        """Mask over ``keys`` (indices into the pose arrays): the rectangle of half sizes ``half_l``
        along the yaw and ``half_w`` across, at that pose, surely holds a point."""
        keys = np.ascontiguousarray(keys, dtype=np.int64)
        if self.prefix.shape[0] == 0:
            return np.zeros(len(keys), bool)
        return _keys_hold(px, py, pyaw, keys, float(half_l), float(half_w), self.prefix, self.grid)


@nb.njit(cache=True)
def _slab(a, b, h, lo, hi):
    """[lo, hi] cut by |a·dy + b| ≤ h (lo > hi: empty)."""
    if abs(a) < 1e-12:
        return (lo, hi) if abs(b) <= h else (1.0, -1.0)
    p, q = (-h - b) / a, (h - b) / a
    if p > q:
        p, q = q, p
    return max(lo, p), min(hi, q)


@nb.njit(cache=True)
def _chord(dx, c, s, hl, hw):
    """The y-interval (relative to the centre) that the vertical line ``dx`` from the centre of a
    rectangle (half sizes ``hl`` along the heading of cosine ``c`` and sine ``s``, ``hw`` across)
    cuts from it: |c·dx + s·dy| ≤ hl and |-s·dx + c·dy| ≤ hw; lo > hi when it misses."""
    lo, hi = _slab(s, c * dx, hl, -np.inf, np.inf)
    return _slab(c, -s * dx, hw, lo, hi)


@nb.njit(cache=True)
def box_holds_a_cell(mx, my, c, s, hl, hw, prefix, grid):
    """Whether an occupied cell (``prefix``, on ``grid`` = x0, y0, cell) lies wholly inside the
    rectangle of centre (mx, my), half sizes ``hl`` along the heading of cosine ``c`` and sine
    ``s`` and ``hw`` across (module docstring)."""
    x0, y0, cell = grid[0], grid[1], grid[2]
    nx, ny = prefix.shape[0], prefix.shape[1] - 1
    ex = hl * abs(c) + hw * abs(s)
    i0 = max(int(math.floor((mx - ex - x0) / cell)), 0)
    i1 = min(int(math.floor((mx + ex - x0) / cell)), nx - 1)
    for i in range(i0, i1 + 1):
        xa = x0 + i * cell - mx
        la, ha = _chord(xa, c, s, hl, hw)
        lb, hb = _chord(xa + cell, c, s, hl, hw)
        lo, hi = max(la, lb) + my, min(ha, hb) + my
        if hi - lo < cell:
            continue
        j0 = max(int(math.ceil((lo - y0) / cell)), 0)
        j1 = min(int(math.floor((hi - y0) / cell)) - 1, ny - 1)  # the last cell whose top is ≤ hi
        if j1 >= j0 and prefix[i, j1 + 1] > prefix[i, j0]:
            return True
    return False


@nb.njit(cache=True)
def _keys_hold(px, py, pyaw, keys, hl, hw, prefix, grid):
    out = np.zeros(len(keys), np.bool_)
    for i in range(len(keys)):
        k = keys[i]
        out[i] = box_holds_a_cell(px[k], py[k], math.cos(pyaw[k]), math.sin(pyaw[k]), hl, hw, prefix, grid)
    return out
