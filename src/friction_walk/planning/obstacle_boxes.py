"""Is an oriented box free of obstacle points? The stance graph's swing-foot, swing-sweep and
trunk checks, compiled (numba) over the obstacle points bucketed on a horizontal grid.

Why: near a box the search asks this for every double support it generates (hundreds per
expansion); through a k-d tree and numpy per call it took 60 µs each and most of the planning time
around obstacles. The test is the same: a point is inside when |lx| ≤ length/2, |ly| ≤ width/2 in
the box frame (lx = c·dx + s·dy, ly = -s·dx + c·dy) and z0 ≤ z ≤ z1; only the points of the grid
cells that the box's bounding circle touches are tested.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from friction_walk.planning.reachability import buckets

#: [m] side of the grid cells the obstacle points are bucketed in
CELL = 0.05


@nb.njit(cache=True)
def _box_free(cx, cy, yaw, length, width, z0, z1, pts, order, start, nx, ny, x0, y0, cell):
    r = math.hypot(length, width) / 2.0
    ix0, ix1 = max(int(math.floor((cx - r - x0) / cell)), 0), min(int(math.floor((cx + r - x0) / cell)), nx - 1)
    iy0, iy1 = max(int(math.floor((cy - r - y0) / cell)), 0), min(int(math.floor((cy + r - y0) / cell)), ny - 1)
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = length / 2.0, width / 2.0
    for ix in range(ix0, ix1 + 1):
        for iy in range(iy0, iy1 + 1):
            b = ix * ny + iy
            for t in range(start[b], start[b + 1]):
                p = order[t]
                z = pts[p, 2]
                if z < z0 or z > z1:
                    continue
                dx, dy = pts[p, 0] - cx, pts[p, 1] - cy
                if abs(c * dx + s * dy) <= hl and abs(-s * dx + c * dy) <= hw:
                    return False
    return True


@nb.njit(cache=True)
def _trunks_free(left, right, px, py, pyaw, height, length, width, height_box, bottom, pts, order, start, nx, ny,
                 x0, y0, cell):
    """Per double support (left[i], right[i]): its trunk box (centred between the soles, their mean
    heading, from ``bottom`` above their mean height, ``height_box`` tall) is free."""
    out = np.empty(len(left), np.bool_)
    for i in range(len(left)):
        a, b = left[i], right[i]
        cx, cy = (px[a] + px[b]) / 2.0, (py[a] + py[b]) / 2.0
        yaw = math.atan2(math.sin(pyaw[a]) + math.sin(pyaw[b]), math.cos(pyaw[a]) + math.cos(pyaw[b]))
        z = (height[a] + height[b]) / 2.0
        out[i] = _box_free(cx, cy, yaw, length, width, z + bottom, z + bottom + height_box, pts, order, start, nx, ny,
                           x0, y0, cell)
    return out


@nb.njit(cache=True)
def _feet_free(keys, cache, px, py, pyaw, height, length, width, above, top, pts, order, start, nx, ny, x0, y0,
               cell):
    """Per placement key: the swing foot's box over it (``length`` × ``width`` at its yaw, from
    ``above`` to ``top`` over the key's height) is free; ``cache`` (-1 unknown, 0, 1) per key, filled."""
    out = np.empty(len(keys), np.bool_)
    for i in range(len(keys)):
        k = keys[i]
        if cache[k] < 0:
            h = height[k]
            free = _box_free(px[k], py[k], pyaw[k], length, width, h + above, h + top, pts, order, start, nx, ny,
                             x0, y0, cell)
            cache[k] = 1 if free else 0
        out[i] = cache[k] == 1
    return out


@nb.njit(cache=True)
def _hulls_free(frames, soles, px, py, pyaw, height, zx0, zx1, zy0, zy1, hl, hw, above, top, pts, order, start, nx,
                ny, x0, y0, cell):
    """Per pair i: the box in the frame of the sole at key ``frames[i]`` that bounds the zone
    (zx0..zx1, zy0..zy1 in that frame) and the sole rectangle (half sizes hl, hw) at key
    ``soles[i]``, from ``above`` the lower to ``top`` over the higher of the two, is free."""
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
        z0 = min(height[k], height[f]) + above
        z1 = max(height[k], height[f]) + top
        out[i] = _box_free(px[f] + c * mx - s * my, py[f] + s * mx + c * my, pyaw[f], xb - xa, yb - ya, z0, z1, pts,
                           order, start, nx, ny, x0, y0, cell)
    return out


def swing_passing_zone(reach, sole_half: tuple[float, float], samples: int = 9) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) in the left stance sole's frame: a zone the right sole passes through on
    every swing beside it, wherever it lifts (a right sole the left one was placed from: the left
    sole relative to it in ``reach``) and wherever it lands (the mirror of ``reach``).

    A swing's sole moves along the segment between its two placements, its yaw in between. The
    zone holds every sole whose centre lies in [x_land_min, x_lift_max] (the hindmost landing, the
    foremost lift-off) and between the outermost lateral offsets of the two, at any yaw of either:
    each swing's segment meets that strip (it lifts at or behind its front edge and lands at or
    before its rear edge, or crosses it), so the swing's sweep lies in hull(lift sole ∪ zone) ∪
    hull(zone ∪ landing sole). The search checks the first when the foot lifts and the second when
    it lands, each from what that transition knows (a single-support state does not say where its
    swing sole lifted). The right stance sole's zone is the mirror (y → -y)."""
    hl, hw = sole_half
    lift_x, lift_y, yaws = [], [], []
    for dx in np.linspace(*reach.x, samples):
        for dy in np.linspace(*reach.y, samples):
            for dyaw in np.linspace(*reach.yaw, samples):
                c, s = math.cos(dyaw), math.sin(dyaw)
                lift_x.append(-(c * dx + s * dy))  # the right sole in the left one's frame
                lift_y.append(-(-s * dx + c * dy))
                yaws.append(-dyaw)
    land_x, land_y = np.asarray(reach.x, float), -np.asarray(reach.y, float)
    yaws = np.concatenate([yaws, -np.asarray(reach.yaw, float)])
    cx0, cx1 = float(land_x.min()), float(max(lift_x))
    cy0, cy1 = float(min(min(lift_y), land_y.min())), float(max(max(lift_y), land_y.max()))
    ex = float(np.max(hl * np.abs(np.cos(yaws)) + hw * np.abs(np.sin(yaws))))
    ey = float(np.max(hl * np.abs(np.sin(yaws)) + hw * np.abs(np.cos(yaws))))
    return cx0 - ex, cx1 + ex, cy0 - ey, cy1 + ey


class ObstacleBoxes:
    """The obstacle points of a terrain, ready for box tests."""

    def __init__(self, points: np.ndarray) -> None:
        self.points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        if len(self.points):
            _, _, order, start, nx, ny, x0, y0 = buckets(self.points[:, 0].copy(), self.points[:, 1].copy(), CELL)
            self._grid = (order, start, nx, ny, x0, y0, CELL)
        else:
            self._grid = None

    def __len__(self) -> int:
        return len(self.points)

    def free(self, cx: float, cy: float, yaw: float, length: float, width: float, z0: float, z1: float) -> bool:
        if self._grid is None:
            return True
        return bool(_box_free(float(cx), float(cy), float(yaw), float(length), float(width), float(z0), float(z1),
                              self.points, *self._grid))

    def feet_free(self, keys: np.ndarray, cache: np.ndarray, px: np.ndarray, py: np.ndarray, pyaw: np.ndarray,
                  height: np.ndarray, length: float, width: float, above: float, top: float) -> np.ndarray:
        """Mask over placement ``keys``: the box ``length`` × ``width`` at the key's pose, from
        ``above`` to ``top`` over its height, is free (the swing foot's); ``cache`` (int8 per key,
        -1 = not known yet) keeps the answers."""
        keys = np.ascontiguousarray(keys, dtype=np.int64)
        if self._grid is None:
            return np.ones(len(keys), bool)
        return _feet_free(keys, cache, px, py, pyaw, height, float(length), float(width), float(above), float(top),
                          self.points, *self._grid)

    def hulls_free(self, frames: np.ndarray, soles: np.ndarray, px: np.ndarray, py: np.ndarray, pyaw: np.ndarray,
                   height: np.ndarray, zone: tuple[float, float, float, float], sole_half: tuple[float, float],
                   above: float, top: float) -> np.ndarray:
        """Mask over the pairs (frames[i], soles[i]) of placement keys: the box in the frame of
        ``frames[i]`` that bounds ``zone`` (``swing_passing_zone``, in that frame) and the sole at
        ``soles[i]`` is free from ``above`` to ``top``: a swing's lift-off (frame: the stance sole
        that stays, sole: the one that lifts) or landing (sole: where it lands) half, a few
        centimetres up (config/wholebody.yaml lift and swing heights)."""
        frames = np.ascontiguousarray(frames, dtype=np.int64)
        soles = np.ascontiguousarray(soles, dtype=np.int64)
        if self._grid is None:
            return np.ones(len(frames), bool)
        return _hulls_free(frames, soles, px, py, pyaw, height, *(float(v) for v in zone), float(sole_half[0]),
                           float(sole_half[1]), float(above), float(top), self.points, *self._grid)

    def trunks_free(self, left: np.ndarray, right: np.ndarray, px: np.ndarray, py: np.ndarray, pyaw: np.ndarray,
                    height: np.ndarray, trunk_box: tuple[float, float, float, float]) -> np.ndarray:
        """Mask over the double supports (left[i], right[i]) (placement keys into px, py, pyaw and
        height): the trunk box (length, width, height, bottom) is free."""
        left, right = (np.ascontiguousarray(k, dtype=np.int64) for k in (left, right))
        if self._grid is None:
            return np.ones(len(left), bool)
        length, width, height_box, bottom = (float(v) for v in trunk_box)
        return _trunks_free(left, right, px, py, pyaw, height, length, width, height_box, bottom, self.points,
                            *self._grid)
