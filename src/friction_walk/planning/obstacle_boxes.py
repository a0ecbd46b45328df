"""Is an oriented box free of obstacle points? The stance graph's swing-foot, swing-sweep,
swing-region and trunk checks, compiled (numba) over the obstacle points bucketed on a horizontal grid.

Why: near a box the search asks this for every double support it generates (hundreds per
expansion); through a k-d tree and numpy per call it took 60 µs each and most of the planning time
around obstacles. The test is the same: a point is inside when |lx| ≤ length/2, |ly| ≤ width/2 in
the box frame (lx = c·dx + s·dy, ly = -s·dx + c·dy) and z0 ≤ z ≤ z1; only the points of the grid
cells that the box's bounding circle touches are tested, and of those only the ones in the box's
height range (a cell keeps its points sorted by height): a swing's band, a few centimetres up,
skips the rest of a tall obstacle.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from friction_walk.planning.reachability import buckets

#: [m] side of the grid cells the obstacle points are bucketed in
CELL = 0.05


@nb.njit(cache=True)
def _box_free(cx, cy, yaw, length, width, z0, z1, pts, start, nx, ny, x0, y0, cell):
    r = math.hypot(length, width) / 2.0
    ix0, ix1 = max(int(math.floor((cx - r - x0) / cell)), 0), min(int(math.floor((cx + r - x0) / cell)), nx - 1)
    iy0, iy1 = max(int(math.floor((cy - r - y0) / cell)), 0), min(int(math.floor((cy + r - y0) / cell)), ny - 1)
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = length / 2.0, width / 2.0
    for ix in range(ix0, ix1 + 1):
        for iy in range(iy0, iy1 + 1):
            b = ix * ny + iy
            lo, hi = start[b], start[b + 1]
            while lo < hi:  # the first point of the cell at or above z0 (a cell's points rise in z)
                mid = (lo + hi) // 2
                if pts[mid, 2] < z0:
                    lo = mid + 1
                else:
                    hi = mid
            for p in range(lo, start[b + 1]):
                if pts[p, 2] > z1:
                    break
                dx, dy = pts[p, 0] - cx, pts[p, 1] - cy
                if abs(c * dx + s * dy) <= hl and abs(-s * dx + c * dy) <= hw:
                    return False
    return True


@nb.njit(cache=True)
def _trunks_free(left, right, px, py, pyaw, height, length, width, height_box, bottom, pts, start, nx, ny,
                 x0, y0, cell):
    """Per double support (left[i], right[i]): its trunk box (centred between the soles, their mean
    heading, from ``bottom`` above their mean height, ``height_box`` tall) is free."""
    out = np.empty(len(left), np.bool_)
    for i in range(len(left)):
        a, b = left[i], right[i]
        cx, cy = (px[a] + px[b]) / 2.0, (py[a] + py[b]) / 2.0
        yaw = math.atan2(math.sin(pyaw[a]) + math.sin(pyaw[b]), math.cos(pyaw[a]) + math.cos(pyaw[b]))
        z = (height[a] + height[b]) / 2.0
        out[i] = _box_free(cx, cy, yaw, length, width, z + bottom, z + bottom + height_box, pts, start, nx, ny,
                           x0, y0, cell)
    return out


@nb.njit(cache=True)
def _feet_free(keys, cache, px, py, pyaw, height, length, width, above, top, pts, start, nx, ny, x0, y0,
               cell):
    """Per placement key: the swing foot's box over it (``length`` × ``width`` at its yaw, from
    ``above`` to ``top`` over the key's height) is free; ``cache`` (-1 unknown, 0, 1) per key, filled."""
    out = np.empty(len(keys), np.bool_)
    for i in range(len(keys)):
        k = keys[i]
        if cache[k] < 0:
            h = height[k]
            free = _box_free(px[k], py[k], pyaw[k], length, width, h + above, h + top, pts, start, nx, ny,
                             x0, y0, cell)
            cache[k] = 1 if free else 0
        out[i] = cache[k] == 1
    return out


@nb.njit(cache=True)
def _abs_cos_max(p, q):
    """max |cos ψ| over ψ in [p, q] (p ≤ q): 1 where the interval holds a multiple of π."""
    if math.floor(q / math.pi) >= math.ceil(p / math.pi):
        return 1.0
    return max(abs(math.cos(p)), abs(math.cos(q)))


@nb.njit(cache=True)
def _abs_sin_max(p, q):
    return _abs_cos_max(p - math.pi / 2.0, q - math.pi / 2.0)


@nb.njit(cache=True)
def _sweeps_free(origins, landings, px, py, pyaw, height, hl, hw, above, top, pts, start, nx, ny, x0, y0,
                 cell):
    """Per pair i: the sweep of the sole (half sizes hl, hw) moving from key ``origins[i]`` to key
    ``landings[i]`` (centre along the segment, yaw along the shorter turn between the two), from
    ``above`` the lower to ``top`` over the higher placement, is free.

    The test box is aligned with the segment (length L): each intermediate sole lies within
    [t·L - ex, t·L + ex] × [-ey, ey] of it, with ex, ey its half extents along and across the
    segment at its yaw φ relative to it. With R = |(hl, hw)| and β = atan2(hw, hl),
    ex(φ) = R·max(|cos(φ-β)|, |cos(φ+β)|) and ey(φ) = R·max(|sin(φ-β)|, |sin(φ+β)|), maximised in
    closed form over the turn's interval of φ: the box [-ex_max, L + ex_max] × [-ey_max, ey_max]
    holds the whole sweep, and is exact for a sole that translates along its own axis."""
    out = np.empty(len(origins), np.bool_)
    r = math.hypot(hl, hw)
    beta = math.atan2(hw, hl)
    for i in range(len(origins)):
        o, d = origins[i], landings[i]
        dx, dy = px[d] - px[o], py[d] - py[o]
        length = math.hypot(dx, dy)
        theta = math.atan2(dy, dx) if length > 1e-9 else pyaw[o]
        turn = (pyaw[d] - pyaw[o] + math.pi) % (2.0 * math.pi) - math.pi
        a = (pyaw[o] - theta + math.pi) % (2.0 * math.pi) - math.pi
        lo, hi = (a, a + turn) if turn >= 0.0 else (a + turn, a)
        ex = r * max(_abs_cos_max(lo - beta, hi - beta), _abs_cos_max(lo + beta, hi + beta))
        ey = r * max(_abs_sin_max(lo - beta, hi - beta), _abs_sin_max(lo + beta, hi + beta))
        c, s = math.cos(theta), math.sin(theta)
        m = length / 2.0
        z0 = min(height[o], height[d]) + above
        z1 = max(height[o], height[d]) + top
        out[i] = _box_free(px[o] + c * m, py[o] + s * m, theta, length + 2.0 * ex, 2.0 * ey, z0, z1, pts,
                           start, nx, ny, x0, y0, cell)
    return out


@nb.njit(cache=True)
def _hulls_free(frames, soles, px, py, pyaw, zx0, zx1, zy0, zy1, hl, hw, pts, start, nx, ny, x0, y0, cell):
    """Per pair i: the box in the frame of the sole at key ``frames[i]`` that bounds the zone
    (zx0..zx1, zy0..zy1 in that frame) and the sole rectangle (half sizes hl, hw) at key
    ``soles[i]`` holds no obstacle point at any height."""
    out = np.empty(len(frames), np.bool_)
    for i in range(len(frames)):
        f, k = frames[i], soles[i]
        c, s = math.cos(pyaw[f]), math.sin(pyaw[f])
        dx, dy = px[k] - px[f], py[k] - py[f]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        d = pyaw[k] - pyaw[f]
        cd, sd = abs(math.cos(d)), abs(math.sin(d))
        ex, ey = hl * cd + hw * sd, hl * sd + hw * cd
        xa, xb = min(zx0, lx - ex), max(zx1, lx + ex)
        ya, yb = min(zy0, ly - ey), max(zy1, ly + ey)
        mx, my = (xa + xb) / 2.0, (ya + yb) / 2.0
        out[i] = _box_free(px[f] + c * mx - s * my, py[f] + s * mx + c * my, pyaw[f], xb - xa, yb - ya, -math.inf,
                           math.inf, pts, start, nx, ny, x0, y0, cell)
    return out


def landing_region(reach, sole_half: tuple[float, float]) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) in the left stance sole's frame: a box holding the right sole wherever it
    may land beside it (the mirror of ``reach``), at any yaw the region allows.

    A swing from a placement O to a landing D lies in the convex hull of the two soles, so every
    swing from O beside the stance sole lies in the box bounding O's sole and this region. Where
    that box is free of obstacles the search need not remember O (stance_graph: the single
    support's lifted sole is NONE). The right stance sole's region is the mirror (y → -y)."""
    hl, hw = sole_half
    yaws = np.linspace(-reach.yaw[1], -reach.yaw[0], 65)
    ex = float(np.max(hl * np.abs(np.cos(yaws)) + hw * np.abs(np.sin(yaws))))
    ey = float(np.max(hl * np.abs(np.sin(yaws)) + hw * np.abs(np.cos(yaws))))
    return reach.x[0] - ex, reach.x[1] + ex, -reach.y[1] - ey, -reach.y[0] + ey


class ObstacleBoxes:
    """The obstacle points of a terrain, ready for box tests."""

    def __init__(self, points: np.ndarray) -> None:
        self.points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        if len(self.points):
            cx, cy, _, start, nx, ny, x0, y0 = buckets(self.points[:, 0].copy(), self.points[:, 1].copy(), CELL)
            order = np.lexsort((self.points[:, 2], cx * ny + cy))  # by cell, then rising in z
            self._sorted = np.ascontiguousarray(self.points[order])
            self._grid = (start, nx, ny, x0, y0, CELL)
        else:
            self._grid = None

    def __len__(self) -> int:
        return len(self.points)

    def free(self, cx: float, cy: float, yaw: float, length: float, width: float, z0: float, z1: float) -> bool:
        if self._grid is None:
            return True
        return bool(_box_free(float(cx), float(cy), float(yaw), float(length), float(width), float(z0), float(z1),
                              self._sorted, *self._grid))

    def feet_free(self, keys: np.ndarray, cache: np.ndarray, px: np.ndarray, py: np.ndarray, pyaw: np.ndarray,
                  height: np.ndarray, length: float, width: float, above: float, top: float) -> np.ndarray:
        """Mask over placement ``keys``: the box ``length`` × ``width`` at the key's pose, from
        ``above`` to ``top`` over its height, is free (the swing foot's); ``cache`` (int8 per key,
        -1 = not known yet) keeps the answers."""
        keys = np.ascontiguousarray(keys, dtype=np.int64)
        if self._grid is None:
            return np.ones(len(keys), bool)
        return _feet_free(keys, cache, px, py, pyaw, height, float(length), float(width), float(above), float(top),
                          self._sorted, *self._grid)

    def sweeps_free(self, origins: np.ndarray, landings: np.ndarray, px: np.ndarray, py: np.ndarray,
                    pyaw: np.ndarray, height: np.ndarray, sole_half: tuple[float, float], above: float,
                    top: float) -> np.ndarray:
        """Mask over the pairs (origins[i], landings[i]) of placement keys: a swing sole (half sizes
        ``sole_half``, grown by the clearance) moving from one to the other along their segment
        clears every obstacle point from ``above`` to ``top`` (``_sweeps_free``)."""
        origins = np.ascontiguousarray(origins, dtype=np.int64)
        landings = np.ascontiguousarray(landings, dtype=np.int64)
        if self._grid is None:
            return np.ones(len(origins), bool)
        return _sweeps_free(origins, landings, px, py, pyaw, height, float(sole_half[0]), float(sole_half[1]),
                            float(above), float(top), self._sorted, *self._grid)

    def hulls_free(self, frames: np.ndarray, soles: np.ndarray, px: np.ndarray, py: np.ndarray, pyaw: np.ndarray,
                   zone: tuple[float, float, float, float], sole_half: tuple[float, float]) -> np.ndarray:
        """Mask over the pairs (frames[i], soles[i]) of placement keys: the box in the frame of
        ``frames[i]`` bounding ``zone`` (x0, x1, y0, y1 there, e.g. ``landing_region``) and the sole
        at ``soles[i]`` (half sizes ``sole_half``) holds no obstacle point at any height."""
        frames = np.ascontiguousarray(frames, dtype=np.int64)
        soles = np.ascontiguousarray(soles, dtype=np.int64)
        if self._grid is None:
            return np.ones(len(frames), bool)
        return _hulls_free(frames, soles, px, py, pyaw, *(float(v) for v in zone), float(sole_half[0]),
                           float(sole_half[1]), self._sorted, *self._grid)

    def trunks_free(self, left: np.ndarray, right: np.ndarray, px: np.ndarray, py: np.ndarray, pyaw: np.ndarray,
                    height: np.ndarray, trunk_box: tuple[float, float, float, float]) -> np.ndarray:
        """Mask over the double supports (left[i], right[i]) (placement keys into px, py, pyaw and
        height): the trunk box (length, width, height, bottom) is free."""
        left, right = (np.ascontiguousarray(k, dtype=np.int64) for k in (left, right))
        if self._grid is None:
            return np.ones(len(left), bool)
        length, width, height_box, bottom = (float(v) for v in trunk_box)
        return _trunks_free(left, right, px, py, pyaw, height, length, width, height_box, bottom, self._sorted,
                            *self._grid)
