"""Hand-made triangle meshes (a floor, boxes on it) for tests, benchmarks and demos of the mesh
collision environment: the surfaces a good reconstruction of such a scene would give."""

from __future__ import annotations

import numpy as np

from friction_walk.wholebody.environment import TriangleMesh


def grid_patch(origin: np.ndarray, u: np.ndarray, v: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """The parallelogram ``origin + a u + b v`` (a, b in [0, 1]) as a grid of triangles with edges
    at most ``spacing`` [m] long along u and v; returns (vertices (N, 3), triangles (M, 3))."""
    origin, u, v = (np.asarray(x, dtype=float) for x in (origin, u, v))
    nu = max(1, int(np.ceil(np.linalg.norm(u) / spacing)))
    nv = max(1, int(np.ceil(np.linalg.norm(v) / spacing)))
    a, b = np.meshgrid(np.linspace(0.0, 1.0, nu + 1), np.linspace(0.0, 1.0, nv + 1), indexing="ij")
    verts = origin + a.reshape(-1, 1) * u + b.reshape(-1, 1) * v
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    k = (i * (nv + 1) + j).ravel()
    tris = np.concatenate([np.stack([k, k + nv + 1, k + nv + 2], axis=1), np.stack([k, k + nv + 2, k + 1], axis=1)])
    return verts, tris


def box_on_floor_mesh(center, size, floor_x=(-0.5, 1.0), floor_y=(-0.6, 0.6), spacing: float = 0.02,
                      yaw: float = 0.0, frame_id: str = "map", name: str = "mesh") -> TriangleMesh:
    """A floor rectangle on z = 0 and the five visible faces of a box [m] standing on it (``center``,
    full ``size``, turned by ``yaw`` [rad] about z), triangulated ``spacing`` [m] fine."""
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    h = np.asarray(size, dtype=float) / 2.0
    ex, ey, ez = (rot[:, k] * 2.0 * h[k] for k in range(3))
    corner = np.asarray(center, dtype=float) - rot @ h  # the corner at -x, -y, -z
    patches = [grid_patch([floor_x[0], floor_y[0], 0.0], [floor_x[1] - floor_x[0], 0.0, 0.0],
                          [0.0, floor_y[1] - floor_y[0], 0.0], spacing),
               grid_patch(corner + ez, ex, ey, spacing),  # top
               grid_patch(corner, ex, ez, spacing), grid_patch(corner + ey, ex, ez, spacing),  # -y, +y sides
               grid_patch(corner, ey, ez, spacing), grid_patch(corner + ex, ey, ez, spacing)]  # -x, +x sides
    verts, tris, n = [], [], 0
    for v, t in patches:
        verts.append(v)
        tris.append(t + n)
        n += len(v)
    return TriangleMesh(np.concatenate(verts), np.concatenate(tris), frame_id, 0.0, name)
