"""Morphological closing of the friction quantiles of a cloud: low-friction specks smaller than the
perception can resolve are removed, large low-friction regions are kept to their borders.

Why: a segmentation network's per-pixel probabilities are calibrated, not clean. At η = 0.95 a
pixel's quantile is 0 as soon as 5 % of its probability lies on a zero-friction class, and with the
shipped SegNet that holds for about one traversable pixel in five, many of them in specks of a few
pixels. The sole's friction is the minimum over the ~300 points under it (DESIGN.md section 4), so
a few such specks make every sole on wood or ceramic "untraversable". A material the network can
name is a region many input pixels wide; a speck of a few pixels is below its resolution.

Closing (a max filter, then a min filter, over balls of ``radius`` in 3-D, point to point) is the
filter with exactly that meaning: a low-friction feature the ball cannot fit into (narrower than
2 × ``radius`` across: a speck, or a strip that thin however long it is) takes the friction around
it, while a region the ball fits into keeps every one of its points, border included (its convex
corners are rounded by about 0.3 × ``radius``, which the planner's friction margin around the sole
covers). It never raises a point above the highest friction within ``radius`` of it and never
lowers any point. 3-D balls keep a floor and a box top apart. ``radius`` = 0 leaves the quantiles
as they are (the plain minimum).
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy.spatial import cKDTree

from friction_walk.planning.friction_map import voxel_keys


def close_friction(points: np.ndarray, friction: np.ndarray, radius: float) -> np.ndarray:
    """The closed quantiles of (N, 3) ``points`` [m] with (N,) finite ``friction`` (a copy when
    ``radius`` ≤ 0).

    A camera cloud is far denser near the camera than a ball of a few cm needs (a millimetre apart
    at half a metre), so the closing runs on voxels of ``radius`` / 3 (borders move by at most about
    that), each holding its lowest quantile; a point then gets the larger of its own quantile and
    its voxel's closed one. Points too far out to get a voxel key keep their own quantile."""
    friction = np.asarray(friction, np.float64)
    if radius <= 0.0 or len(points) < 2:
        return friction.copy()
    points = np.asarray(points, np.float64)
    keys = voxel_keys(points, radius / 3.0)
    keyed = np.flatnonzero(keys >= 0)
    _, inverse = np.unique(keys[keyed], return_inverse=True)
    inverse = inverse.reshape(-1)
    n_vox = int(inverse.max()) + 1 if len(inverse) else 0
    lowest = np.full(n_vox, np.inf)
    np.minimum.at(lowest, inverse, friction[keyed])
    centres = np.zeros((n_vox, 3))
    np.add.at(centres, inverse, points[keyed])
    centres /= np.bincount(inverse, minlength=n_vox)[:, None]
    pairs = cKDTree(centres).query_pairs(radius, output_type="ndarray")
    if len(pairs) == 0:
        return friction.copy()
    i, j = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    closed = _spread(_spread(lowest, i, j, True), i, j, False)
    out = friction.copy()
    out[keyed] = np.maximum(friction[keyed], closed[inverse])
    return out


@nb.njit(cache=True)
def _spread(values, i, j, take_max):
    """Each value replaced by the max (or min) of itself and its neighbours along the pairs (i, j)."""
    out = values.copy()
    for k in range(len(i)):
        a, b = i[k], j[k]
        if take_max:
            if values[b] > out[a]:
                out[a] = values[b]
            if values[a] > out[b]:
                out[b] = values[a]
        else:
            if values[b] < out[a]:
                out[a] = values[b]
            if values[a] < out[b]:
                out[b] = values[a]
    return out
