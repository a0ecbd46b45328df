"""The whole-body trajectory optimization problem of eq. (6), linearized with analytic Jacobians.

Variables: the T = 2N waypoint configurations q_t, moved by tangent steps δ_t (q_t ⊕ δ_t, so the
base orientation stays a unit quaternion). At a point the problem hands the SQP

- squared terms Σ r², r ≈ r₀ + R δ (Gauss-Newton): √(w_τ Δt_t) τ_static(q_t), i.e. f_cost;
  √w_v (joints_{t+1} − joints_t), smoothing that gives every joint some curvature; and
  √w_o (base pitch, base yaw − the soles' mean yaw): f_cost alone leans and twists the pelvis by
  10–20°, which the head camera would feel;
- one-sided squared terms Σ max(0, u + U δ)² (exact in the QP through a slack):
  √w_z (z_base − z_nominal), the base at most at the standing height, so the knees stay bent
  (f_cost alone would straighten them, an IK singularity that stabilization cannot shift the
  waist through; a hard bound there made every QP degenerate and OSQP slow); lower is free, where
  long steps need the reach;
- hinge terms α Σ max(0, a + A δ), a = d_safe − signed distance (discrete and swept);
- equality constraints h + H δ = 0: sole pose errors of the contacts of s_t (world translation and
  axis-angle log₃(R*ᵀR)), and the waist roll atan2(R₂₁, R₂₂); with ``vertical_swing``, a foot in
  the air is level and over the placement it hovers over (schedule.py), its height left free (the
  collision hinge keeps it above d_safe), so that it lifts off and lands vertically;
- inequality constraints g + G δ ≤ 0: COM xy in the support polygon (schedule.py) less the margin,
  and joint velocities |Δq| ≤ v_max Δt / 1.5 (a Hermite segment's peak speed is 1.5 × its mean);
- bounds on δ: joint position limits, and zero for fixed joints and fixed waypoints.

All Jacobians are with respect to δ (Pinocchio's tangent convention) and sparse.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.sparse as sp

from friction_walk.errors import FrictionWalkError
from friction_walk.model.leg_ik import LegIK, LegIKError
from friction_walk.model.robot import RobotModel
from friction_walk.wholebody.collision import CollisionModel, DistanceTerm, LinkState
from friction_walk.wholebody.params import WholeBodyParams
from friction_walk.wholebody.schedule import Schedule
from friction_walk.wholebody.statics import Statics

LOCAL = pin.ReferenceFrame.LOCAL
HERMITE_PEAK = 1.5  # peak / mean speed of a cubic Hermite segment with zero end derivatives
FEET = {"l": "l_foot", "r": "r_foot"}


class ProblemError(FrictionWalkError):
    """Waypoints that do not fit the problem (shape, NaN)."""


class _Rows:
    """Accumulates sparse rows (values and Jacobian triplets) of one block of the problem."""

    def __init__(self) -> None:
        self.values: list[np.ndarray] = []
        self.i: list[np.ndarray] = []
        self.j: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.n = 0
        self.keys: list[tuple] = []

    def add(self, value: np.ndarray, blocks: list[tuple[int, np.ndarray]] | None, keys: list[tuple] | None = None) -> None:
        """Rows ``value`` (m,) with Jacobian blocks [(first column, (m, k) dense)]."""
        value = np.atleast_1d(np.asarray(value, dtype=float))
        m = len(value)
        self.values.append(value)
        for col, block in blocks or []:
            block = np.asarray(block, dtype=float).reshape(m, -1)
            ii, jj = np.nonzero(block)
            self.i.append(ii + self.n)
            self.j.append(jj + col)
            self.v.append(block[ii, jj])
        self.keys += keys if keys is not None else [()] * m
        self.n += m

    def vector(self) -> np.ndarray:
        return np.concatenate(self.values) if self.values else np.zeros(0)

    def matrix(self, ncols: int) -> sp.csr_matrix:
        if not self.i:
            return sp.csr_matrix((self.n, ncols))
        return sp.csr_matrix((np.concatenate(self.v), (np.concatenate(self.i), np.concatenate(self.j))),
                             shape=(self.n, ncols))


@dataclass(frozen=True)
class Linearization:
    """The problem at waypoints ``Q``: values, and (if asked) Jacobians with respect to δ."""

    Q: np.ndarray  # (T, nq)
    r: np.ndarray  # quadratic residuals
    a: np.ndarray  # hinge arguments (cost α Σ max(0, a))
    h: np.ndarray  # equalities
    g: np.ndarray  # inequalities (≤ 0)
    R: sp.csr_matrix | None
    A: sp.csr_matrix | None
    H: sp.csr_matrix | None
    G: sp.csr_matrix | None
    hinge_keys: list[tuple]  # (link, other, waypoints) per hinge row
    alpha: float
    f_cost: float  # Σ Δt_t ‖τ_static‖² [N²·m²·s]
    u: np.ndarray  # one-sided quadratic terms (cost Σ max(0, u)²)
    U: sp.csr_matrix | None

    @property
    def cost(self) -> float:
        """The objective: weighted f_cost + smoothing + soft bounds + α f_collision."""
        up = np.maximum(self.u, 0.0)
        return float(self.r @ self.r + up @ up + self.alpha * np.maximum(self.a, 0.0).sum())

    @property
    def collision_cost(self) -> float:
        return float(np.maximum(self.a, 0.0).sum())

    def violation(self) -> float:
        """Largest constraint violation [m or rad]."""
        return float(max(np.abs(self.h).max(initial=0.0), np.maximum(self.g, 0.0).max(initial=0.0)))

    def merit(self, penalty: float) -> float:
        return self.cost + penalty * float(np.abs(self.h).sum() + np.maximum(self.g, 0.0).sum())

    def model_merit(self, delta: np.ndarray, penalty: float) -> float:
        """The convexified merit at step ``delta``."""
        r = self.r + self.R @ delta
        u = np.maximum(self.u + self.U @ delta, 0.0)
        a = self.a + self.A @ delta
        h = self.h + self.H @ delta
        g = self.g + self.G @ delta
        return float(r @ r + u @ u + self.alpha * np.maximum(a, 0.0).sum()
                     + penalty * (np.abs(h).sum() + np.maximum(g, 0.0).sum()))


class WholeBodyProblem:
    """Eq. (6) over the waypoints of a ``Schedule``."""

    def __init__(self, robot: RobotModel, schedule: Schedule, params: WholeBodyParams,
                 collision: CollisionModel | None, fixed_waypoints: tuple[int, ...] = ()) -> None:
        self.robot, self.schedule, self.params = robot, schedule, params
        self.model = robot.model
        self.data = self.model.createData()
        self.statics = Statics(robot, params.cost.moment_length)
        self.ik = LegIK(robot)
        self.collision = collision
        self.T, self.nv = len(schedule), robot.nv
        self.n = self.T * self.nv
        self.fixed_waypoints = tuple(fixed_waypoints)
        self.sole_frames = {s: robot.frame_id(f"{s}_sole") for s in ("l", "r")}
        c = params.constraints
        fixed = [robot.q_index(j) - 7 for j in c.fixed_joints]
        self.free_joints = np.array([i for i in range(robot.nv - 6) if i not in fixed], dtype=int)
        self.fixed_joints = np.array(fixed, dtype=int)
        self.vmax = robot.limits.velocity * c.velocity_limit_scale / HERMITE_PEAK
        self._yaw_ref = []  # mean yaw of the soles at each waypoint (in contact or hovering)
        for wp in schedule.waypoints:
            poses = [*wp.contacts.values(), *wp.swing.values()]
            self._yaw_ref.append(float(np.arctan2(sum(np.sin(np.arctan2(m[1, 0], m[0, 0])) for m in poses),
                                                  sum(np.cos(np.arctan2(m[1, 0], m[0, 0])) for m in poses))))

    # -- bounds -------------------------------------------------------------------------------
    def bounds(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Hard bounds on δ: joint limits, fixed joints and fixed waypoints."""
        lo = np.full((self.T, self.nv), -np.inf)
        hi = np.full((self.T, self.nv), np.inf)
        lim = self.robot.limits
        lo[:, 6:] = np.minimum(lim.lower - Q[:, 7:], 0.0)
        hi[:, 6:] = np.maximum(lim.upper - Q[:, 7:], 0.0)
        lo[:, 6 + self.fixed_joints] = 0.0
        hi[:, 6 + self.fixed_joints] = 0.0
        for t in self.fixed_waypoints:
            lo[t] = hi[t] = 0.0
        return lo.ravel(), hi.ravel()

    def retract(self, Q: np.ndarray, delta: np.ndarray) -> np.ndarray:
        d = delta.reshape(self.T, self.nv)
        return np.stack([pin.integrate(self.model, Q[t], d[t]) for t in range(self.T)])

    def project(self, Q: np.ndarray) -> np.ndarray:
        """A second-order correction that is exact here: waist roll set to zero, then the legs of the
        feet in contact (and of level swing feet) solved by analytic IK for their targets. Removes the
        curvature error of the linearized equality constraints after a step; a waypoint whose legs
        cannot reach is left as it was."""
        out = np.array(Q)
        swing = self.params.constraints.vertical_swing
        for t, wp in enumerate(self.schedule.waypoints):
            if t in self.fixed_waypoints:
                continue
            pelvis = self.robot.base_pose(Q[t])
            r = pelvis[:3, :3]
            yaw, pitch = np.arctan2(r[1, 0], r[0, 0]), np.arctan2(-r[2, 0], np.hypot(r[2, 1], r[2, 2]))
            cy, sy, cp, sp_ = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
            pelvis[:3, :3] = np.array([[cy * cp, -sy, cy * sp_], [sy * cp, cy, sy * sp_], [-sp_, 0.0, cp]])
            soles = dict(wp.contacts)
            if swing:
                for side, ref in wp.swing.items():
                    target = ref.copy()
                    target[2, 3] = self.robot.frame_pose(Q[t], f"{side}_sole")[2, 3]
                    soles[side] = target
            try:
                out[t] = self.ik.solve(pelvis, soles, Q[t])
            except LegIKError:
                continue
        return out

    # -- evaluation ---------------------------------------------------------------------------
    def linearize(self, Q: np.ndarray, derivatives: bool = True) -> Linearization:
        Q = np.asarray(Q, dtype=float)
        if Q.shape != (self.T, self.robot.nq) or not np.all(np.isfinite(Q)):
            raise ProblemError(f"waypoints must be a finite ({self.T}, {self.robot.nq}) array, got {Q.shape}")
        p = self.params
        nv = self.nv
        r, u, a, h, g = _Rows(), _Rows(), _Rows(), _Rows(), _Rows()
        wps = self.schedule.waypoints
        f_cost = 0.0
        states: list[LinkState | None] = [None] * self.T
        thr = p.collision.d_safe + p.collision.check_distance
        for t, wp in enumerate(wps):
            q, col = Q[t], t * nv
            # f_cost
            st = self.statics.compute(q, tuple(wp.contacts), derivatives)
            f_cost += wp.weight * float(st.tau @ st.tau)
            s = np.sqrt(p.cost.torque_weight * wp.weight)
            r.add(s * st.tau, [(col, s * st.jacobian)] if derivatives else None)
            # kinematics for constraints
            m, d = self.model, self.data
            pin.computeJointJacobians(m, d, q)
            pin.updateFramePlacements(m, d)
            for side, target in wp.contacts.items():
                fid = self.sole_frames[side]
                pose = d.oMf[fid]
                rot_err = pin.log3(target[:3, :3].T @ pose.rotation)
                blocks = None
                if derivatives:
                    jl = pin.getFrameJacobian(m, d, fid, LOCAL)
                    blocks = [(col, np.vstack([pose.rotation @ jl[:3], pin.Jlog3(target[:3, :3].T @ pose.rotation) @ jl[3:]]))]
                h.add(np.concatenate([pose.translation - target[:3, 3], rot_err]), blocks)
            if p.constraints.vertical_swing:
                for side, ref in wp.swing.items():
                    fid = self.sole_frames[side]
                    pose = d.oMf[fid]
                    rel = ref[:3, :3].T @ pose.rotation
                    blocks = None
                    if derivatives:
                        jl = pin.getFrameJacobian(m, d, fid, LOCAL)
                        blocks = [(col, np.vstack([(pose.rotation @ jl[:3])[:2], pin.Jlog3(rel) @ jl[3:]]))]
                    h.add(np.concatenate([pose.translation[:2] - ref[:2, 3], pin.log3(rel)]), blocks)
            rb = d.oMi[1].rotation
            roll = np.arctan2(rb[2, 1], rb[2, 2])
            blocks = None
            if derivatives:
                rho = rb[2]
                sk = np.array([[0.0, -rho[2], rho[1]], [rho[2], 0.0, -rho[0]], [-rho[1], rho[0], 0.0]])
                row = (rb[2, 2] * sk[1] - rb[2, 1] * sk[2]) / (rb[2, 1] ** 2 + rb[2, 2] ** 2)
                blocks = [(col + 3, row[None, :])]
            h.add([roll], blocks)
            if p.cost.base_orientation_weight > 0:  # soft: the pelvis upright and facing the feet's yaw
                so = np.sqrt(p.cost.base_orientation_weight)
                pitch = -np.arcsin(np.clip(rb[2, 0], -1.0, 1.0))
                yaw = np.arctan2(rb[1, 0], rb[0, 0])
                dyaw = (yaw - self._yaw_ref[t] + np.pi) % (2.0 * np.pi) - np.pi
                blocks = None
                if derivatives:
                    sk = [np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]]) for v in rb]
                    d_pitch = -sk[2][0] / max(np.sqrt(1.0 - rb[2, 0] ** 2), 1e-9)
                    d_yaw = (rb[0, 0] * sk[1][0] - rb[1, 0] * sk[0][0]) / (rb[0, 0] ** 2 + rb[1, 0] ** 2)
                    blocks = [(col + 3, so * np.vstack([d_pitch, d_yaw]))]
                r.add(so * np.array([pitch, dyaw]), blocks)
            jcom = pin.jacobianCenterOfMass(m, d, q)
            com = d.com[0]
            poly = wp.polygon.shrunk(p.constraints.com_margin)
            g.add(poly.A @ com[:2] - poly.b, [(col, poly.A @ jcom[:2])] if derivatives else None)
            sz = np.sqrt(p.cost.pelvis_height_weight)
            u.add([sz * (q[2] - p.cost.pelvis_height)], [(col, sz * rb[2][None, :])] if derivatives else None)
            if self.collision is not None:
                states[t] = self.collision.state(q)
                exempt = {FEET[s] for s in wp.contacts}
                self._hinge(a, self.collision.discrete(states[t], exempt, thr, t, derivatives))
        # segments: smoothing, velocity limits, swept volumes
        dts = self.schedule.durations
        sw = np.sqrt(p.cost.velocity_weight)
        fj = self.free_joints
        k = len(fj)
        eye = np.zeros((k, nv))
        eye[np.arange(k), 6 + fj] = 1.0
        for t, dt in enumerate(dts):
            dq = Q[t + 1, 7 + fj] - Q[t, 7 + fj]
            c0, c1 = t * nv, (t + 1) * nv
            r.add(sw * dq, [(c0, -sw * eye), (c1, sw * eye)] if derivatives else None)
            lim = self.vmax[fj] * dt
            g.add(np.concatenate([dq - lim, -dq - lim]),
                  [(c0, np.vstack([-eye, eye])), (c1, np.vstack([eye, -eye]))] if derivatives else None)
            if self.collision is not None and p.collision.swept:
                exempt = {FEET[s] for s in (*wps[t].contacts, *wps[t + 1].contacts)}
                self._hinge(a, self.collision.swept(states[t], states[t + 1], exempt, thr, (t, t + 1), derivatives))
        n = self.n
        return Linearization(
            Q, r.vector(), a.vector(), h.vector(), g.vector(),
            r.matrix(n) if derivatives else None, a.matrix(n) if derivatives else None,
            h.matrix(n) if derivatives else None, g.matrix(n) if derivatives else None,
            a.keys, p.collision.alpha, f_cost, u.vector(), u.matrix(n) if derivatives else None)

    def _hinge(self, rows: _Rows, terms: list[DistanceTerm]) -> None:
        ds = self.params.collision.d_safe
        for term in terms:
            blocks = [(w * self.nv, -gr[None, :]) for w, gr in zip(term.waypoints, term.gradients)]
            rows.add([ds - term.distance], blocks, [(term.link, term.other, term.waypoints)])
