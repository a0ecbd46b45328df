"""A triangle mesh of the terrain as convex obstacle pieces for the optimizer's signed distances.

trajopt's collision terms need the *signed* distance of a link to an obstacle, penetration
included, with a normal that says which way out is shortest (Schulman et al. 2014 decompose
non-convex meshes into convex pieces for that reason). A triangle soup does not give it: coal's
distance between a foot and a BVHModelOBBRSS of the top of a 5 cm high, 4 × 20 cm bump, meshed in
2 mm × 1 cm triangles, is −7 mm *sideways* when the foot is 1 cm into the bump, and 0 when it is
3 cm in (the box gives −1 cm and −4 cm, straight up): each triangle is a flat plate that a small
sideways move escapes. So a mesh becomes, around the plan:

1. **Crop** to the ``Region`` the robot can reach during the plan (the stances' bounding box grown
   by ``mesh_margin``, up to ``mesh_max_height``): the mesh node gives up to ~1 M triangles per
   1024×544 frame, nearly all of them floor or far from the feet, and the cost of every step
   below grows with what is kept.
2. **Ground out**: points at most ``mesh_ground_tolerance`` above z = 0 are the ground, which the
   floor box already is. The footstep plan's stances are planar (x, y, yaw on z = 0), feet in
   contact are exempt from the floor box (collision.py) — and so, with the mesh's ground removed,
   from the mesh's floor too — while everything the mesh has above the ground is an obstacle for
   every link, stance feet included, exactly like a scenario's box obstacles.
3. **Downsample** to height columns: triangles are sampled at ``mesh_resolution`` and each
   ``mesh_resolution``² column keeps its highest sample (ties: the one farthest from its cell's
   centre, so that obstacle edges stay where they are). The camera sees surfaces from above; the
   volume under a seen surface is occupied or hidden, so it counts as solid down to the ground —
   conservative, and it makes penetration depths those of a solid (a box bump meshed gives the
   box back).
4. **Pieces**: the columns of each ``mesh_cell_size`` xy cell (and those on its border in the
   neighbouring cells, so that pieces overlap and leave no slot) become one convex piece, the hull
   of their tops and their feet on z = 0. Within a cell, a concave surface is filled (by at most
   the cell size); a piece is at least ``MIN_WIDTH`` thick. A box bump meshed gives the box back,
   to coal's precision (test_environment.py, test_collision.py).

Pure numpy: collision.py makes coal hulls of the pieces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from friction_walk.wholebody.environment import Region, TriangleMesh

#: most subdivisions of one triangle edge when sampling (bounds the samples of a huge triangle)
MAX_SUBDIVISIONS = 256
_TIE = 1e-3  # [m] heights this close are a tie in a column
MIN_WIDTH = 0.002  # [m] the thinnest piece (a wall seen edge-on, a row of columns at a cell's border)


@dataclass(frozen=True)
class MeshObstacle:
    """The convex pieces [m] of a mesh's obstacles in a region: each (K, 3) point set is one piece
    (its convex hull)."""

    name: str
    pieces: tuple[np.ndarray, ...]
    n_triangles: int  # in the mesh
    n_used: int  # above the ground and in the region


def mesh_obstacle(mesh: TriangleMesh, region: Region, ground_tolerance: float, resolution: float,
                  cell_size: float) -> MeshObstacle:
    """The obstacle pieces of ``mesh`` (planning frame) inside ``region`` (steps 1-4 above)."""
    v, t = mesh.vertices, mesh.triangles
    with np.errstate(invalid="ignore"):
        candidate = (v[:, 2] > ground_tolerance) & region.contains(v)  # NaN (unused) vertices: False
    keep = candidate[t].any(axis=1)
    samples = _surface_samples(v[t[keep]], resolution)
    samples = samples[(samples[:, 2] > ground_tolerance) & region.contains(samples)]
    pieces = _pieces(samples, resolution, cell_size) if len(samples) else ()
    return MeshObstacle(mesh.name, pieces, mesh.n_triangles, int(keep.sum()))


def _surface_samples(tris: np.ndarray, spacing: float) -> np.ndarray:
    """Points on the triangles (K, 3, 3) no farther than ``spacing`` apart along their edges: the
    vertices, and a barycentric grid on triangles with longer edges."""
    if len(tris) == 0:
        return np.zeros((0, 3))
    edges = np.linalg.norm(tris - np.roll(tris, 1, axis=1), axis=2).max(axis=1)
    n = np.clip(np.ceil(edges / spacing), 1, MAX_SUBDIVISIONS).astype(int)
    out = [tris[n == 1].reshape(-1, 3)]
    for k in np.unique(n[n > 1]):
        i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
        m = i + j <= k
        bary = np.stack([i[m], j[m], k - i[m] - j[m]], axis=1) / k
        out.append(np.einsum("pk,tkd->tpd", bary, tris[n == k]).reshape(-1, 3))
    return np.concatenate(out)


def _pieces(samples: np.ndarray, resolution: float, cell_size: float) -> tuple[np.ndarray, ...]:
    per_cell = max(1, int(round(cell_size / resolution)))
    tops, col, cell = _columns(samples, resolution, per_cell)
    tops, cell = _share_borders(tops, col, cell, per_cell)
    order = np.lexsort((cell[:, 1], cell[:, 0]))
    tops, cell = tops[order], cell[order]
    starts = np.flatnonzero(np.r_[True, (cell[1:] != cell[:-1]).any(axis=1)])
    return tuple(_solid(group) for group in np.split(tops, starts[1:]))


def _columns(samples: np.ndarray, resolution: float, per_cell: int):
    """Each column's highest sample (ties: the farthest from its cell's centre), with the column's and
    the cell's (i, j) indices."""
    col = np.floor(samples[:, :2] / resolution).astype(np.int64)
    cell = np.floor_divide(col, per_cell)
    far = np.linalg.norm(samples[:, :2] - (cell + 0.5) * per_cell * resolution, axis=1)
    height = np.round(samples[:, 2] / _TIE)
    order = np.lexsort((-far, -height, col[:, 1], col[:, 0]))  # by column, highest (then farthest) first
    col, cell, samples = col[order], cell[order], samples[order]
    first = np.r_[True, (col[1:] != col[:-1]).any(axis=1)]
    return samples[first], col[first], cell[first]


def _share_borders(tops: np.ndarray, col: np.ndarray, cell: np.ndarray, per_cell: int):
    """Columns on a cell's border join the neighbouring cells that have columns of their own, so
    that neighbouring pieces overlap and leave no slot between them."""
    rel = col - cell * per_cell
    side = {-1: rel == 0, 0: np.ones_like(rel, bool), 1: rel == per_cell - 1}
    occupied = _key(cell)
    out_tops, out_cells = [tops], [cell]
    for sx in (-1, 0, 1):
        for sy in (-1, 0, 1):
            m = side[sx][:, 0] & side[sy][:, 1]
            if (sx or sy) and m.any():
                to = cell[m] + (sx, sy)
                there = np.isin(_key(to), occupied)
                out_tops.append(tops[m][there])
                out_cells.append(to[there])
    return np.concatenate(out_tops), np.concatenate(out_cells)


def _key(cell: np.ndarray) -> np.ndarray:
    """One int64 per (i, j) cell index pair (|i|, |j| < 2³¹)."""
    return (cell[:, 0] << 32) + (cell[:, 1] & 0xFFFFFFFF)


def _solid(tops: np.ndarray) -> np.ndarray:
    """The column tops and their feet on the ground; a set that is flat in xy (one column, or one
    row of them) is widened to ``MIN_WIDTH`` across, so its hull is a solid (coal's qhull crashes
    on flat sets)."""
    xy = tops[:, :2] - tops[:, :2].mean(axis=0)
    _, s, vt = np.linalg.svd(xy, full_matrices=False) if len(xy) > 1 else (None, np.zeros(1), np.eye(2))
    s = np.pad(s, (0, 2 - len(s)))
    for axis in range(2):
        if s[axis] / np.sqrt(len(xy)) < MIN_WIDTH / 2.0:
            offset = np.append(vt[axis] * MIN_WIDTH / 2.0, 0.0)
            tops = np.vstack([tops + offset, tops - offset])
    feet = tops.copy()
    feet[:, 2] = 0.0
    return np.vstack([tops, feet])
