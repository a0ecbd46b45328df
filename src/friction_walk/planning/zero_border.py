"""The border of the ground a map reads as zero-friction, for the sole mixture's veto.

Why: under the sole mixture a sole's corner may lie on a cloth read right, because a corner is a
small share of the sole's mean probabilities (under 1 - η) and a segmentation's soft probabilities
never reach ``zero_veto`` 1.0; and the border voxels of a region, blurred by the network and by
fusing views, read lower zero-friction probabilities than its middle. So a region the map reads as
more likely zero-friction than not (zero-friction probability ≥ ``region``), wider than a speck of
noise (it holds a disc of radius ``speck``: the morphological opening), is grown by ``border``;
every point of the grown region then vetoes a sole over it, as a point known for certain to be
zero-friction does. Only vetoes are added: the mixture itself, and every sole away from such
regions, read as without the rule.

The regions are found on a horizontal grid of ``cell``-sided cells (a cell takes the highest
zero-friction probability of its points): a region is a connected set of cells at ``region`` or
more; it counts when it holds a core cell, one with no cell below ``region`` within ``speck`` (an
exact Euclidean distance transform), and then it is kept whole, corners included, and grown by
``border`` (a second transform). Cells with no points are not evidence against a region, so one
reaching the edge of what the camera saw is not eroded there.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

#: [m] side of the grid cells the regions are found on (a fused map's voxel)
CELL = 0.01

#: [m] the border planning from a segmentation uses (run-scenario and bringup with SegNet): on the
#: lab head scans a cloth's border voxels read soft over about 2-3 cm (the network's blur and the
#: views' misregistration); measured on 11 held-out scans with two fine-tuned models, it kept a
#: sole's corner off a cloth read right and cost no plan (models/README.md)
SEGMENTATION_ZERO_BORDER = 0.03


def zero_border_points(xy: np.ndarray, zero_share: np.ndarray, region: float, speck: float, border: float,
                       cell: float = CELL) -> np.ndarray:
    """Mask over the (N, 2) points ``xy`` lying in a zero-friction region (connected cells at
    ``zero_share`` ≥ ``region`` that hold a disc of radius ``speck``) grown by ``border`` [m]
    (module docstring)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    zero_share = np.asarray(zero_share, dtype=np.float64).reshape(-1)
    if len(xy) != len(zero_share):
        raise ValueError(f"{len(xy)} points but {len(zero_share)} zero-friction shares")
    if not (cell > 0.0 and speck >= 0.0 and border >= 0.0):
        raise ValueError(f"cell must be > 0, speck and border >= 0 m; got {cell}, {speck}, {border}")
    out = np.zeros(len(xy), bool)
    hot = zero_share >= region
    if not hot.any():
        return out
    pad = int(np.ceil(border / cell)) + 1  # room for the growth (the core's transform needs none)
    origin = xy.min(axis=0) - (pad + 0.5) * cell  # a map's voxel centres fall mid-cell, not on an edge
    ij = np.floor((xy - origin) / cell).astype(np.int64)
    shape = tuple(ij.max(axis=0) + pad + 1)
    most = np.full(shape, -1.0)  # -1: no point in the cell
    np.maximum.at(most, (ij[:, 0], ij[:, 1]), zero_share)
    cold = (most >= 0.0) & (most < region)  # cells seen and read as more likely traversable
    # the core: no cold cell within speck (distance between cell centres, exact)
    core = ndimage.distance_transform_edt(~cold) * cell > speck + 1e-9 if cold.any() else np.ones(shape, bool)
    hot_cells = most >= region
    core &= hot_cells  # a core cell is itself read as zero-friction
    if not core.any():
        return out
    # the regions that hold a core cell, whole (not the opening's rounded corners), grown by the border
    labels, _ = ndimage.label(hot_cells, structure=np.ones((3, 3), bool))
    kept = np.isin(labels, np.unique(labels[core]))
    grown = ndimage.distance_transform_edt(~kept) * cell <= border + 1e-9
    return grown[ij[:, 0], ij[:, 1]]
