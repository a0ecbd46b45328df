"""Where a swing sole may land next to the stance sole: the reach-region and sole-clearance tests of
the stance graph, for all candidate keys of one stance in one compiled loop (numba), and the terrain
evaluation of the keys that pass them (``landing_keys``: one compiled call per expansion).

Why compiled: the search runs these tests once per single-support expansion on a few hundred keys;
as numpy they were a dozen small array operations each, most of the cost of adding a contact. The
loop performs the same floating-point operations in the same order as those array expressions
(no fast-math), so its masks are the same.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from friction_walk.planning.terrain import sole_batch_kernel, sole_valid

TWO_PI = 2.0 * math.pi


@nb.njit(cache=True)
def _wrap(a):
    return (a + math.pi) % TWO_PI - math.pi


@nb.njit(cache=True)
def _probe_inside(ax, ay, ca, sa, bx, by, cb, sb, probe, hl_g, hw_g):
    """Is a probe point of rectangle B inside rectangle A grown by the clearance?"""
    for j in range(probe.shape[0]):
        wx = bx + cb * probe[j, 0] - sb * probe[j, 1]
        wy = by + sb * probe[j, 0] + cb * probe[j, 1]
        dx, dy = wx - ax, wy - ay
        lx, ly = ca * dx + sa * dy, -sa * dx + ca * dy
        if abs(lx) <= hl_g and abs(ly) <= hw_g:
            return True
    return False


@nb.njit(cache=True)
def step_mask(stance, keys, px, py, pyaw, cos_yaw, sin_yaw, c, s, mirror, reach, probe, hl_g, hw_g):
    """Mask of ``keys`` in the reach region of ``stance`` and clear of its sole.

    ``c``, ``s``: cos and sin of the stance yaw (math's, as the reach test used); ``cos_yaw``,
    ``sin_yaw``: numpy's, per placement (the clearance test's); ``mirror`` = -1 places a right sole
    (lateral offset and relative yaw mirrored), +1 a left one; ``reach`` = (x0, x1, y0, y1, yaw0, yaw1).
    """
    out = np.zeros(len(keys), np.bool_)
    sx, sy, syaw = px[stance], py[stance], pyaw[stance]
    cs, ss = cos_yaw[stance], sin_yaw[stance]
    for i in range(len(keys)):
        k = keys[i]
        dx, dy = px[k] - sx, py[k] - sy
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        if mirror < 0:
            ly = -ly
        dyaw = _wrap(pyaw[k] - syaw) * (1.0 if mirror > 0 else -1.0)
        if not (lx >= reach[0] and lx <= reach[1] and ly >= reach[2] and ly <= reach[3]
                and dyaw >= reach[4] and dyaw <= reach[5]):
            continue
        if _probe_inside(sx, sy, cs, ss, px[k], py[k], cos_yaw[k], sin_yaw[k], probe, hl_g, hw_g):
            continue
        if _probe_inside(px[k], py[k], cos_yaw[k], sin_yaw[k], sx, sy, cs, ss, probe, hl_g, hw_g):
            continue
        out[i] = True
    return out


@nb.njit(cache=True)
def landing_keys(stance, near, yaws, n_grid, extra, px, py, pyaw, cos_yaw, sin_yaw, c, s, mirror, reach, probe,
                 hl_g, hw_g, valid, friction, height, diagnosis, half_l, half_w, margin, terrain, searches):
    """The placement keys where the swing sole may land next to ``stance``, supported by the terrain.

    Candidates: the grid keys of the ``near`` positions (candidate indices; key = index · yaw count
    + yaw index) at the yaws the reach region allows, then the ``extra`` keys (start and goal
    placements). Kept: those ``step_mask`` passes and the terrain supports (terrain.py's compiled
    sole evaluation, run here for keys not yet evaluated: ``valid`` −1; it fills ``valid``,
    ``friction``, ``height`` and ``diagnosis`` = count, fit, support, slope, roughness; for
    ``searches`` see ``evaluate_keys``). One compiled call per expansion: the search's cost was the
    Python between these steps.
    """
    n_yaw = len(yaws)
    syaw = pyaw[stance]
    sign = 1.0 if mirror > 0 else -1.0
    yaw_ok = np.empty(n_yaw, np.int64)
    m = 0
    for j in range(n_yaw):
        dyaw = _wrap(yaws[j] - syaw) * sign
        if dyaw >= reach[4] and dyaw <= reach[5]:
            yaw_ok[m] = j
            m += 1
    # the positions in the reach rectangle first (the range search is a circle ~12x its area),
    # by the same operations as step_mask's, so the keys it gets are the same
    sx, sy = px[stance], py[stance]
    keys = np.empty(len(near) * m + len(extra), np.int64)
    at = 0
    for i in range(len(near)):
        k0 = near[i] * n_yaw
        dx, dy = px[k0] - sx, py[k0] - sy
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        if mirror < 0:
            ly = -ly
        if not (lx >= reach[0] and lx <= reach[1] and ly >= reach[2] and ly <= reach[3]):
            continue
        for j in range(m):
            keys[at] = k0 + yaw_ok[j]
            at += 1
    keys[at:at + len(extra)] = extra
    keys = keys[:at + len(extra)]
    keys = keys[step_mask(stance, keys, px, py, pyaw, cos_yaw, sin_yaw, c, s, mirror, reach, probe, hl_g, hw_g)]
    evaluate_keys(keys[valid[keys] < 0], n_grid, n_yaw, px, py, cos_yaw, sin_yaw, valid, friction, height,
                  diagnosis, half_l, half_w, margin, terrain, searches)
    return keys[valid[keys] == 1]


@nb.njit(cache=True)
def evaluate_keys(todo, n_grid, n_yaw, px, py, cos_yaw, sin_yaw, valid, friction, height, diagnosis, half_l, half_w,
                  margin, terrain, searches):
    """Terrain evaluation of the placement keys ``todo`` (distinct; a grid position's keys
    contiguous): fills ``valid`` (0/1), ``friction`` and ``height`` (0 where undefined) and
    ``diagnosis`` (count, fit, support, slope, roughness: Terrain.reject's arguments). One range
    search per position, kept in ``searches`` = (pool, used, start, length) by position (grid
    candidate, then the extra keys: sole_batch_kernel's cache); only the yaws asked for are evaluated."""
    if len(todo) == 0:
        return
    group = np.empty(len(todo) + 1, np.int64)  # one group per position; each extra key is its own
    n_groups = 0
    for i in range(len(todo)):
        if i == 0 or todo[i] >= n_grid or todo[i] // n_yaw != todo[i - 1] // n_yaw:
            group[n_groups] = i
            n_groups += 1
    group[n_groups] = len(todo)
    group = group[:n_groups + 1]
    first = todo[group[:-1]]
    slot = np.where(first < n_grid, first // n_yaw, n_grid // n_yaw + first - n_grid)
    count, fit, support, roughness, slope, h, fr, _ = sole_batch_kernel(
        px[first], py[first], np.full(n_groups, np.nan), group, cos_yaw[todo], sin_yaw[todo], half_l, half_w,
        margin, terrain, (slot, searches[0], searches[1], searches[2], searches[3]))
    ok = sole_valid(count, fit, support, slope, roughness, terrain)
    for i in range(len(todo)):
        k = todo[i]
        valid[k] = 1 if ok[i] else 0
        friction[k] = fr[i] if np.isfinite(fr[i]) else 0.0
        height[k] = h[i] if np.isfinite(h[i]) else 0.0
        diagnosis[k, 0], diagnosis[k, 1], diagnosis[k, 2] = count[i], fit[i], support[i]
        diagnosis[k, 3], diagnosis[k, 4] = slope[i], roughness[i]
