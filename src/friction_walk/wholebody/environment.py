"""The whole-body optimizer's collision environment: boxes (the floor, a scenario's obstacles) and
triangle meshes (what the camera saw: the C++ mesh node's ``/friction/mesh``), in the planning frame.

These are plain data: ``collision.py`` turns them into coal geometry, ``mesh_obstacles.py`` turns a
mesh into the convex pieces the optimizer checks. The ground is the plane z = 0 of the planning
frame (the footstep plan's stances are planar: x, y, yaw), and the floor box stands for it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from friction_walk.errors import FrictionWalkError

FLOOR = "floor"


class MeshError(FrictionWalkError):
    """A triangle mesh that cannot be a collision environment (shape, indices, NaN, empty)."""


@dataclass(frozen=True)
class EnvironmentBox:
    name: str
    pose: np.ndarray  # 4x4 world pose of the box centre
    size: tuple[float, float, float]  # [m] full extents
    is_floor: bool = False


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """Triangles over vertices [m] in ``frame_id``.

    ``vertices`` (N, 3) float64 and ``triangles`` (M, 3) int64 indices into them. Every vertex a
    triangle uses must be finite; unused vertices may be anything (an organized cloud keeps NaN
    pixels) and ``compact()`` drops them. At least one triangle: an empty mesh is an error, not an
    empty environment, so that a caller keeps what it had."""

    vertices: np.ndarray
    triangles: np.ndarray
    frame_id: str = "map"
    stamp: float = 0.0  # [s]
    name: str = "mesh"

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices)
        t = np.asarray(self.triangles)
        if v.ndim != 2 or v.shape[1] != 3:
            msg = f"mesh '{self.name}': vertices must be (N, 3), got shape {v.shape}"
            raise MeshError(msg)
        if t.ndim != 2 or t.shape[1] != 3:
            msg = f"mesh '{self.name}': triangles must be (M, 3) vertex indices, got shape {t.shape}"
            raise MeshError(msg)
        if len(t) == 0:
            msg = f"mesh '{self.name}' is empty (0 triangles)"
            raise MeshError(msg)
        if not np.issubdtype(t.dtype, np.integer):
            msg = f"mesh '{self.name}': triangle indices must be integers, got {t.dtype}"
            raise MeshError(msg)
        lo, hi = int(t.min()), int(t.max())
        if lo < 0 or hi >= len(v):
            msg = f"mesh '{self.name}': triangle indices run from {lo} to {hi}, but there are {len(v)} vertices"
            raise MeshError(msg)
        v = np.ascontiguousarray(v, dtype=np.float64)
        bad = _used(len(v), t) & ~np.isfinite(v).all(axis=1)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            tri = int(np.flatnonzero((t == k).any(axis=1))[0])
            msg = (f"mesh '{self.name}': {int(bad.sum())} vertices used by triangles are not finite "
                   f"(vertex {k} of triangle {tri} is {v[k].tolist()})")
            raise MeshError(msg)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "triangles", np.ascontiguousarray(t, dtype=np.int64))

    @property
    def n_triangles(self) -> int:
        return len(self.triangles)

    def used_vertices(self) -> np.ndarray:
        """(N,) mask of the vertices some triangle uses."""
        return _used(len(self.vertices), self.triangles)

    def compact(self) -> "TriangleMesh":
        """The same triangles over only the vertices they use (kept in their order)."""
        used = self.used_vertices()
        index = np.cumsum(used) - 1
        return TriangleMesh(self.vertices[used], index[self.triangles], self.frame_id, self.stamp, self.name)

    def transformed(self, pose: np.ndarray, frame_id: str) -> "TriangleMesh":
        """The mesh with its vertices mapped by the 4x4 ``pose`` (``frame_id`` ← this frame)."""
        pose = np.asarray(pose, dtype=np.float64)
        v = self.vertices @ pose[:3, :3].T + pose[:3, 3]
        return TriangleMesh(v, self.triangles, frame_id, self.stamp, self.name)


@dataclass(frozen=True)
class Region:
    """An axis-aligned xy rectangle [m] of the planning frame, and the height [m] above which
    nothing is checked: where the robot can be during a plan."""

    lo: tuple[float, float]
    hi: tuple[float, float]
    max_height: float

    @classmethod
    def around(cls, xy: np.ndarray, margin: float, max_height: float) -> "Region":
        """The bounding rectangle of ``xy`` (K, 2) grown by ``margin`` on every side."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        lo, hi = xy.min(axis=0) - margin, xy.max(axis=0) + margin
        return cls((float(lo[0]), float(lo[1])), (float(hi[0]), float(hi[1])), float(max_height))

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Mask of the points (K, 3) inside the rectangle and at most ``max_height`` high."""
        p = np.asarray(points)
        return ((p[:, 0] >= self.lo[0]) & (p[:, 0] <= self.hi[0]) & (p[:, 1] >= self.lo[1])
                & (p[:, 1] <= self.hi[1]) & (p[:, 2] <= self.max_height))


@dataclass(frozen=True)
class Environment:
    """Boxes and triangle meshes, all in the planning frame."""

    boxes: tuple[EnvironmentBox, ...]
    meshes: tuple[TriangleMesh, ...] = field(default=())

    def __post_init__(self) -> None:
        names = [b.name for b in self.boxes] + [m.name for m in self.meshes]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            msg = f"environment objects need distinct names; repeated: {dup}"
            raise MeshError(msg)

    @classmethod
    def floor(cls, thickness: float) -> "Environment":
        """The floor alone: a box whose top face is z = 0, ``thickness`` [m] deep, 200 m wide."""
        return cls((EnvironmentBox(FLOOR, translation([0.0, 0.0, -thickness / 2.0]), (200.0, 200.0, thickness),
                                   True),))

    @classmethod
    def from_scenario(cls, scenario, thickness: float) -> "Environment":
        """The floor and the scenario's box obstacles (``scenario.obstacles``; None: the floor only)."""
        boxes = list(cls.floor(thickness).boxes)
        for i, ob in enumerate(scenario.obstacles if scenario is not None else ()):
            c, s = np.cos(ob.yaw), np.sin(ob.yaw)
            pose = translation(ob.center)
            pose[:2, :2] = [[c, -s], [s, c]]
            boxes.append(EnvironmentBox(f"obstacle_{i}", pose, tuple(float(v) for v in ob.size)))
        return cls(tuple(boxes))

    def with_meshes(self, *meshes: TriangleMesh) -> "Environment":
        """These boxes and ``meshes`` (replacing any meshes this environment had)."""
        return Environment(self.boxes, tuple(meshes))


def _used(n: int, triangles: np.ndarray) -> np.ndarray:
    used = np.zeros(n, bool)
    used[np.asarray(triangles).ravel()] = True
    return used


def translation(p) -> np.ndarray:
    """The 4x4 pose of a translation ``p`` [m]."""
    t = np.eye(4)
    t[:3, 3] = p
    return t
