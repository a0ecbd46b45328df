"""Signed distances between the robot's links and the environment, with their gradients (coal).

trajopt's collision terms (Schulman et al. 2014): a hinge max(0, d_safe − d) on the signed distance
d of (i) each link and each environment object and (ii) each link pair, at every waypoint
(discrete), and (iii) of each link's swept volume between consecutive waypoints and the
environment (continuous) — the convex hull of the link at both waypoints. Cylinders are their
circumscribed prisms (``cylinder_sides``) in both. The gradient of d is
nᵀ times the velocity Jacobian of the witness point (the envelope theorem); for a swept hull the
witness point is a convex combination of hull vertices (found by NNLS on the supporting face), each
moving with the waypoint its vertex belongs to.

Links in contact are exempt from the floor (a foot on the ground is at distance 0 by design). The
environment (environment.py) is boxes — the floor (top face z = 0) and the scenario's obstacles —
and triangle meshes, each the convex pieces of its obstacles above the ground near the plan
(mesh_obstacles.py says why pieces and not the raw triangles). A mesh is one object, as a box is:
a link gets one term per mesh, its distance to the nearest piece. Link pairs adjacent in the
kinematic tree, or closer than d_safe in the reference posture, are never checked (as MoveIt's
"default collisions").
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Sequence

import coal
import numpy as np
import pinocchio as pin
from scipy.optimize import nnls

from friction_walk.model.robot import RobotModel
from friction_walk.scenario import Scenario
from friction_walk.wholebody.environment import FLOOR, Environment, EnvironmentBox, Region, translation
from friction_walk.wholebody.mesh_obstacles import MeshObstacle, mesh_obstacle
from friction_walk.wholebody.params import CollisionParams

__all__ = ["FLOOR", "CollisionModel", "DistanceTerm", "EnvironmentBox", "LinkState"]


@dataclass(frozen=True)
class DistanceTerm:
    """One signed distance d [m] and its gradient rows dd/dδ, one (nv,) row per waypoint involved."""

    distance: float
    link: str
    other: str
    waypoints: tuple[int, ...]
    gradients: tuple[np.ndarray, ...]


@dataclass(frozen=True)
class LinkState:
    """Link geometry placements and the WORLD joint Jacobians (6 x nv) at one configuration."""

    q: np.ndarray
    poses: list[np.ndarray]  # 4x4 per geometry
    centers: np.ndarray  # (n, 3) bounding-sphere centres
    jacobian: np.ndarray  # all joints' columns: mask with the supporting joints of a geometry
    vertices: np.ndarray  # (n, V, 3) world vertices of each geometry's polytope (padded by repeating one)
    extents: np.ndarray  # (2, n, 3n): min and max of geometry i's vertices along geometry j's box axes


def _tf(pose: np.ndarray) -> coal.Transform3s:
    return coal.Transform3s(np.ascontiguousarray(pose[:3, :3]), np.ascontiguousarray(pose[:3, 3]))


def _local_vertices(geom, sides: int) -> np.ndarray:
    """Vertices of a convex polytope containing the primitive (its own frame)."""
    if isinstance(geom, coal.Box):
        h = np.asarray(geom.halfSide)
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    if isinstance(geom, coal.Cylinder):
        r = geom.radius / np.cos(np.pi / sides)
        a = 2 * np.pi * np.arange(sides) / sides
        ring = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        return np.vstack([np.hstack([ring, np.full((sides, 1), z)]) for z in (-geom.halfLength, geom.halfLength)])
    raise TypeError(f"collision geometry {type(geom).__name__} is not supported (boxes and cylinders are)")


class CollisionModel:
    """The robot's collision geometries (from the URDF) against an environment of boxes and meshes;
    ``region`` crops the meshes to where the robot can be (mesh_obstacles.py)."""

    def __init__(self, robot: RobotModel, environment: Environment | Sequence[EnvironmentBox], params: CollisionParams,
                 q_ref: np.ndarray, region: Region | None = None) -> None:
        self.robot, self.params = robot, params
        self.model = robot.model
        self.data = self.model.createData()
        gm = pin.buildGeomFromUrdf(self.model, str(robot.urdf_path), pin.GeometryType.COLLISION)
        objs = list(gm.geometryObjects)
        self.names = [g.name.rsplit("_", 1)[0] for g in objs]
        self.joints = [int(g.parentJoint) for g in objs]
        self.placements = [g.placement.homogeneous for g in objs]
        verts = [_local_vertices(g.geometry, params.cylinder_sides) for g in objs]
        # cylinders become their circumscribed prisms: coal's EPA on curved cylinders sometimes
        # returns garbage in penetration (even DBL_MAX); on polytopes it is smooth and as fast
        self.geoms = [g.geometry if isinstance(g.geometry, coal.Box) else _convex(v) for g, v in zip(objs, verts)]
        self.vertices = [(p[:3, :3] @ v.T).T + p[:3, 3] for p, v in zip(self.placements, verts)]  # joint frame
        self._nvert = [len(v) for v in verts]
        self._padded = np.array([np.vstack([v, np.repeat(v[-1:], max(self._nvert) - len(v), axis=0)]) for v in verts])
        self.radii = np.array([np.linalg.norm(v - v.mean(axis=0), axis=1).max() for v in self.vertices])
        self.sphere_local = [v.mean(axis=0) for v in self.vertices]
        self._support = np.zeros((self.model.njoints, self.model.nv))
        for j in range(1, self.model.njoints):
            for k in self.model.supports[j]:
                if k > 0:
                    jm = self.model.joints[k]
                    self._support[j, jm.idx_v:jm.idx_v + jm.nv] = 1.0
        self._request = coal.DistanceRequest()
        self._request.gjk_tolerance = 1e-10  # curved shapes: FD-consistent distances
        self._request.epa_tolerance = 1e-10
        self.pairs = self._link_pairs(q_ref)
        self._pair_index = (np.array([p[0] for p in self.pairs], dtype=int), np.array([p[1] for p in self.pairs], dtype=int))
        self._set_environment(environment, region)

    @classmethod
    def from_scenario(cls, robot: RobotModel, scenario: Scenario | None, params: CollisionParams,
                      q_ref: np.ndarray) -> "CollisionModel":
        return cls(robot, Environment.from_scenario(scenario, params.floor_thickness), params, q_ref)

    def with_environment(self, environment: Environment | Sequence[EnvironmentBox],
                         region: Region | None = None) -> "CollisionModel":
        """The same robot against another environment (the robot's geometry and pairs are reused)."""
        out = copy.copy(self)
        out.data = self.model.createData()
        out._set_environment(environment, region)
        return out

    def _set_environment(self, environment: Environment | Sequence[EnvironmentBox], region: Region | None) -> None:
        """coal geometry of the boxes and of each mesh's pieces in ``region`` (default: the whole
        mesh up to ``mesh_max_height``), with the oriented boxes of the broad phase."""
        env = environment if isinstance(environment, Environment) else Environment(tuple(environment))
        p = self.params
        self.environment = env
        names, geoms, tfs, poses, half, floor, mesh = [], [], [], [], [], [], []
        for b in env.boxes:
            names.append(b.name)
            geoms.append(coal.Box(*b.size))
            tfs.append(_tf(b.pose))
            poses.append(np.asarray(b.pose, dtype=float))
            half.append(np.asarray(b.size, dtype=float) / 2.0)
            floor.append(b.is_floor)
            mesh.append(False)
        self.mesh_obstacles: list[MeshObstacle] = []
        for m in env.meshes:
            reg = region or Region.around(m.vertices[m.used_vertices(), :2], 0.0, p.mesh_max_height)
            ob = mesh_obstacle(m, reg, p.mesh_ground_tolerance, p.mesh_resolution, p.mesh_cell_size)
            self.mesh_obstacles.append(ob)
            for pts in ob.pieces:
                lo, hi = pts.min(axis=0), pts.max(axis=0)
                names.append(m.name)
                geoms.append(_convex(pts))
                tfs.append(coal.Transform3s())
                poses.append(translation((lo + hi) / 2.0))
                half.append((hi - lo) / 2.0)
                floor.append(False)
                mesh.append(True)
        self.env_names, self.env_geoms, self.env_tfs = names, geoms, tfs
        self._env_pose = np.array(poses).reshape(-1, 4, 4)
        self._env_half = np.array(half).reshape(-1, 3)
        self._env_floor = np.array(floor, dtype=bool)
        self._env_mesh = np.array(mesh, dtype=bool)

    def _link_pairs(self, q_ref: np.ndarray) -> list[tuple[int, int]]:
        parents = self.model.parents
        owner = set(self.joints)

        def geometric_parent(j: int) -> int:
            j = parents[j]
            while j > 0 and j not in owner:
                j = parents[j]
            return j

        state = self.state(q_ref)
        pairs = []
        n = len(self.geoms)
        for i in range(n):
            for k in range(i + 1, n):
                ji, jk = self.joints[i], self.joints[k]
                if ji == jk or geometric_parent(ji) == jk or geometric_parent(jk) == ji:
                    continue
                d, *_ = self._distance(self.geoms[i], _tf(state.poses[i]), self.geoms[k], _tf(state.poses[k]))
                if d > self.params.d_safe:
                    pairs.append((i, k))
        return pairs

    # -- evaluation ---------------------------------------------------------------------------
    def state(self, q: np.ndarray) -> LinkState:
        """Geometry placements and the WORLD joint Jacobians at ``q``."""
        jac = pin.computeJointJacobians(self.model, self.data, q)
        oMi = self.data.oMi
        poses = [oMi[j].homogeneous @ p for j, p in zip(self.joints, self.placements)]
        centers = np.array([oMi[j].act(c) for j, c in zip(self.joints, self.sphere_local)])
        pose = np.array(poses)
        vertices = np.einsum("nij,nvj->nvi", pose[:, :3, :3], self._padded) + pose[:, None, :3, 3]
        along = vertices @ pose[:, :3, :3].transpose(1, 0, 2).reshape(3, -1)  # (n, V, 3n)
        return LinkState(np.array(q), poses, centers, np.array(jac), vertices,
                         np.stack([along.min(axis=1), along.max(axis=1)]))

    def _row(self, state: LinkState, g: int, point: np.ndarray, n: np.ndarray) -> np.ndarray:
        """nᵀ J_p: the rate of n·p for the point ``p`` fixed to geometry g (an (nv,) row)."""
        jac = state.jacobian * self._support[self.joints[g]]
        pxn = np.array([point[1] * n[2] - point[2] * n[1], point[2] * n[0] - point[0] * n[2],
                        point[0] * n[1] - point[1] * n[0]])
        return n @ jac[:3] + pxn @ jac[3:]  # WORLD twist: v_p = v_0 + ω × p, so n·v_p = nᵀv_0 + (p × n)ᵀω

    def _distance(self, g1, tf1, g2, tf2):
        res = coal.DistanceResult()
        d = coal.distance(g1, tf1, g2, tf2, self._request, res)
        return d, np.array(res.getNearestPoint1()), np.array(res.getNearestPoint2()), np.array(res.normal)

    def _env_gaps(self, centers: np.ndarray, radii: np.ndarray, floor_exempt: set[str]) -> np.ndarray:
        """(n_geom, n_env) lower bounds of the distances, from bounding spheres against the objects'
        oriented boxes (broad phase); +inf where a link is exempt from the floor."""
        rot, pos = self._env_pose[:, :3, :3], self._env_pose[:, :3, 3]
        local = np.einsum("nej,eji->nei", centers[:, None, :] - pos[None], rot)
        out = np.linalg.norm(np.maximum(np.abs(local) - self._env_half[None], 0.0), axis=2) - radii[:, None]
        exempt = np.array([n in floor_exempt for n in self.names], dtype=bool)
        out[np.ix_(exempt, self._env_floor)] = np.inf
        return out

    def _add(self, out: list[DistanceTerm], nearest: dict, e: int, term: DistanceTerm) -> None:
        """A box's term goes to ``out``; of a mesh's pieces only the nearest one per link is kept."""
        if not self._env_mesh[e]:
            out.append(term)
            return
        key = (term.link, term.other)
        if key not in nearest or term.distance < nearest[key].distance:
            nearest[key] = term

    def discrete(self, state: LinkState, floor_exempt: set[str], threshold: float, waypoint: int = 0,
                 gradients: bool = True) -> list[DistanceTerm]:
        """Link–environment and link–link distances below ``threshold`` [m] at one waypoint."""
        out: list[DistanceTerm] = []
        nearest: dict[tuple[str, str], DistanceTerm] = {}
        gaps = self._env_gaps(state.centers, self.radii, floor_exempt)
        for g in np.flatnonzero((gaps < threshold).any(axis=1)):
            envs = np.flatnonzero(gaps[g] < threshold)
            envs = envs[self._axis_gaps(state.vertices[g, :self._nvert[g]], envs) < threshold]
            for e in envs:
                self._discrete_env(out, nearest, state, g, e, threshold, waypoint, gradients)
        out += nearest.values()
        c = state.centers
        pi, pk = self._pair_index
        near = np.flatnonzero(np.linalg.norm(c[pi] - c[pk], axis=1) - self.radii[pi] - self.radii[pk] < threshold)
        near = near[_pair_gaps(state, pi[near], pk[near]) < threshold]
        for i, k in zip(pi[near], pk[near]):
            d, p1, p2, n = self._distance(self.geoms[i], _tf(state.poses[i]), self.geoms[k], _tf(state.poses[k]))
            if d < threshold:
                grad = (self._row(state, k, p2, n) - self._row(state, i, p1, n)
                        if gradients else np.zeros(self.model.nv))
                out.append(DistanceTerm(d, self.names[i], self.names[k], (waypoint,), (grad,)))
        return out

    def _discrete_env(self, out: list[DistanceTerm], nearest: dict, state: LinkState, g: int, e: int, threshold: float,
                      waypoint: int, gradients: bool) -> None:
        d, p1, _, n = self._distance(self.geoms[g], _tf(state.poses[g]), self.env_geoms[e], self.env_tfs[e])
        if d < threshold:
            grad = -self._row(state, g, p1, n) if gradients else np.zeros(self.model.nv)
            self._add(out, nearest, e, DistanceTerm(d, self.names[g], self.env_names[e], (waypoint,), (grad,)))

    def _axis_gaps(self, points: np.ndarray, envs: np.ndarray) -> np.ndarray:
        """Lower bounds of the distances between conv(``points``) and the objects ``envs``: the
        widest gap along one of each object's box axes (a projection on a unit axis never
        lengthens a distance; a mesh piece lies in its box). Far tighter than the bounding spheres
        for long links over the floor (a shank's sphere reaches it, its lowest vertex does not), and
        a pair it culls lies beyond the threshold, so the terms are the same."""
        pose = self._env_pose[envs]
        local = np.einsum("pj,kji->kpi", points, pose[:, :3, :3]) - np.einsum("kj,kji->ki", pose[:, :3, 3],
                                                                               pose[:, :3, :3])[:, None]
        half = self._env_half[envs]
        return np.maximum(local.min(axis=1) - half, -half - local.max(axis=1)).max(axis=1)

    def swept(self, a: LinkState, b: LinkState, floor_exempt: set[str], threshold: float,
              waypoints: tuple[int, int] = (0, 1), gradients: bool = True) -> list[DistanceTerm]:
        """Distances below ``threshold`` between each link's hull over two waypoints and the environment."""
        out: list[DistanceTerm] = []
        nearest: dict[tuple[str, str], DistanceTerm] = {}
        centers = 0.5 * (a.centers + b.centers)
        radii = self.radii + 0.5 * np.linalg.norm(a.centers - b.centers, axis=1)
        gaps = self._env_gaps(centers, radii, floor_exempt)
        for g in np.flatnonzero((gaps < threshold).any(axis=1)):
            name = self.names[g]
            envs = np.flatnonzero(gaps[g] < threshold)
            m = self._nvert[g]
            pts = np.vstack([a.vertices[g, :m], b.vertices[g, :m]])
            envs = envs[self._axis_gaps(pts, envs) < threshold]
            if not len(envs):
                continue
            hull = _convex(pts)
            for e in envs:
                d, p1, _, n = self._distance(hull, coal.Transform3s(), self.env_geoms[e], self.env_tfs[e])
                if d >= threshold:
                    continue
                if not gradients:
                    z = np.zeros(self.model.nv)
                    self._add(out, nearest, e, DistanceTerm(d, name, self.env_names[e], waypoints, (z, z)))
                    continue
                lam = _support_weights(pts, p1, n)
                grads = []
                for part, st in ((slice(0, m), a), (slice(m, 2 * m), b)):
                    grad = np.zeros(self.model.nv)
                    for w, p in zip(lam[part], pts[part]):
                        if w > 1e-9:
                            grad -= w * self._row(st, g, p, n)
                    grads.append(grad)
                self._add(out, nearest, e, DistanceTerm(d, name, self.env_names[e], waypoints, tuple(grads)))
        return out + list(nearest.values())


def _convex(points: np.ndarray) -> coal.ConvexBase:
    vec = coal.StdVec_Vec3s()
    vec.extend(list(np.asarray(points, dtype=float)))
    return coal.Convex.convexHull(vec, False, "")


def _pair_gaps(state: LinkState, i: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Lower bounds of the distances between the polytopes of geometries ``i`` and ``k`` (pairwise):
    the widest gap between their projections on one of the six box axes of the two geometries
    (1-Lipschitz projections; padded vertices repeat real ones). A pair it puts beyond the
    threshold would have been dropped after coal's distance, so the terms are the same."""
    axes = np.concatenate([3 * i[:, None] + np.arange(3), 3 * k[:, None] + np.arange(3)], axis=1)  # (P, 6)
    lo, hi = state.extents
    gaps = np.maximum(lo[k[:, None], axes] - hi[i[:, None], axes], lo[i[:, None], axes] - hi[k[:, None], axes])
    return gaps.max(axis=1, initial=-np.inf)


def _support_weights(pts: np.ndarray, witness: np.ndarray, normal: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Convex weights of the hull vertices on the face supporting ``normal`` that make ``witness``."""
    h = pts @ normal
    face = np.flatnonzero(h >= h.max() - tol)
    lam = np.zeros(len(pts))
    if len(face) == 1:
        lam[face] = 1.0
        return lam
    a = np.vstack([pts[face].T, 100.0 * np.ones(len(face))])
    sol, _ = nnls(a, np.append(witness, 100.0))
    lam[face] = sol / max(sol.sum(), 1e-12)
    return lam
