"""Where a swing sole may land next to the stance sole: the reach-region and sole-clearance tests of
the stance graph, for all candidate keys of one stance in one compiled loop (numba).

Why compiled: the search runs these tests once per single-support expansion on a few hundred keys;
as numpy they were a dozen small array operations each, most of the cost of adding a contact. The
loop performs the same floating-point operations in the same order as those array expressions
(no fast-math), so its masks are the same.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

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
