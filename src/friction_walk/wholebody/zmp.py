"""Multibody ZMP and the FFT-based ZMP compensation of Hashimoto et al. (paper IV-C).

The ZMP is where the contact wrench has no horizontal moment. The total contact wrench follows
from the whole rigid-body dynamics: F = Σ m_i (c̈_i + g e_z), M_O = Σ m_i c_i × (c̈_i + g e_z) + L̇_i
(L_i the angular momentum of body i about its COM), with link accelerations by central differences
of the dense samples. ``rnea_zmp`` computes the same from Pinocchio's RNEA (tests compare them).

Compensation: with e(t) = ZMP_ref − ZMP, the cart-table model Δx − (z_c/g) Δẍ = e is solved in the
frequency domain, ΔX(ω) = E(ω) / (1 + (z_c/g) ω²); the waist moves horizontally by Δx (orientation
kept, so its roll stays zero) and the legs follow by analytic IK with the feet where they were;
repeat until max ‖e‖ is below the tolerance. The error is zero-padded for the FFT (no wrap-around),
and the motion's own padding at both ends (rest) holds the anticipation and the settling of Δx.

A replan takes over from a running trajectory at a seam, where the waist already moves
(``RunningWaist``). There the correction is continued from that state instead of from rest: the
part of the mismatch that converges by itself (x − T ẋ, T = √(z_c/g)) is cancelled by a decaying
homogeneous solution, which costs no ZMP error, and the divergent part (the capture point,
x + T ẋ) by the shortest ZMP transient that moves it, 2 Δξ e^(−s/T) after the seam. Both are one
term, (Δ + (Δv + Δ/T) s) e^(−s/T), and the transient becomes part of the reference the later
iterations follow. Samples before the seam are not executed (the running trajectory is) and do
not count in the error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.fft
import pinocchio as pin

from friction_walk.errors import FrictionWalkError
from friction_walk.model.leg_ik import LegIK, LegIKError
from friction_walk.model.robot import LEG_JOINTS, RobotModel
from friction_walk.sim.physics import GRAVITY
from friction_walk.wholebody.kinematics import BatchKinematics, batch_leg_ik, quaternion_matrices

SIDES = ("l", "r")


class StabilizationError(FrictionWalkError):
    """The compensation asks for a waist motion the legs cannot follow."""


@dataclass(frozen=True)
class Dynamics:
    """Whole-body contact wrench at each sample (world frame, moment about the origin) and the ZMP."""

    force: np.ndarray  # (N, 3) [N]
    moment: np.ndarray  # (N, 3) [N·m]
    zmp: np.ndarray  # (N, 2) [m] on the plane z = 0
    com: np.ndarray  # (N, 3) [m]


def _second_derivative(x: np.ndarray, dt: float) -> np.ndarray:
    out = np.zeros_like(x)
    out[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / (dt * dt)
    out[0], out[-1] = out[1], out[-2]
    return out


def zmp_from_wrench(force: np.ndarray, moment: np.ndarray, height: float = 0.0) -> np.ndarray:
    """(N, 2) point on the plane z = ``height`` where the wrench's horizontal moment vanishes."""
    fz = np.where(np.abs(force[:, 2]) > 1e-9, force[:, 2], 1e-9)
    px = (height * force[:, 0] - moment[:, 1]) / fz
    py = (height * force[:, 1] + moment[:, 0]) / fz
    return np.stack([px, py], axis=1)


@dataclass(frozen=True)
class _Part:
    """Σ over a set of bodies: m (acc + g e_z), m c × (acc + g e_z) + L̇, m c, m."""

    force: np.ndarray
    moment: np.ndarray
    mc: np.ndarray
    mass: float


def _part(kin: BatchKinematics, poses: np.ndarray, dt: float, bodies: np.ndarray) -> _Part:
    force, moment, mc = _part_sums(poses, np.asarray(bodies, dtype=np.int64), kin.mass, kin.lever, kin.inertia,
                                   float(dt), GRAVITY)
    return _Part(force, moment, mc, float(kin.mass[bodies].sum()))


@nb.njit(cache=True)
def _part_sums(poses, bodies, mass, lever, inertia, dt, gravity):
    """``_Part``'s sums over ``bodies`` of a motion's (N, njoints, 4, 4) joint poses: Σ m (c̈ + g e_z),
    Σ m c × (c̈ + g e_z) + d/dt Σ L, Σ m c, with c̈ by central second differences (the end samples
    copy their neighbours), body angular velocities from the skew part of R(t-dt)ᵀ R(t+dt) / (2 dt)
    (ends copied) and d/dt by central differences (one-sided at the ends, as numpy.gradient)."""
    n, nb_ = poses.shape[0], len(bodies)
    c = np.empty((n, nb_, 3))
    for t in range(n):
        for b in range(nb_):
            j = bodies[b]
            for r in range(3):
                c[t, b, r] = poses[t, j, r, 3] + poses[t, j, r, 0] * lever[j, 0] + poses[t, j, r, 1] * lever[j, 1] \
                    + poses[t, j, r, 2] * lever[j, 2]
    force, moment, mc = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    ang = np.zeros((n, 3))
    acc, w, iw, rel = np.empty(3), np.empty(3), np.empty(3), np.empty((3, 3))
    for t in range(n):
        ta = min(max(t, 1), n - 2) if n >= 3 else t  # the ends take their neighbour's derivatives
        for b in range(nb_):
            j, m = bodies[b], mass[bodies[b]]
            for r in range(3):
                acc[r] = (c[ta + 1, b, r] - 2.0 * c[ta, b, r] + c[ta - 1, b, r]) / (dt * dt) if n >= 3 else 0.0
            acc[2] += gravity
            for r in range(3):
                force[t, r] += m * acc[r]
                mc[t, r] += m * c[t, b, r]
            moment[t, 0] += m * (c[t, b, 1] * acc[2] - c[t, b, 2] * acc[1])
            moment[t, 1] += m * (c[t, b, 2] * acc[0] - c[t, b, 0] * acc[2])
            moment[t, 2] += m * (c[t, b, 0] * acc[1] - c[t, b, 1] * acc[0])
            if n >= 3:  # rel = R(ta-1)ᵀ R(ta+1); w = vee(rel - relᵀ) / (4 dt)
                for r in range(3):
                    for q in range(3):
                        v = 0.0
                        for k in range(3):
                            v += poses[ta - 1, j, k, r] * poses[ta + 1, j, k, q]
                        rel[r, q] = v
                w[0] = (rel[2, 1] - rel[1, 2]) / (4.0 * dt)
                w[1] = (rel[0, 2] - rel[2, 0]) / (4.0 * dt)
                w[2] = (rel[1, 0] - rel[0, 1]) / (4.0 * dt)
            else:
                w[:] = 0.0
            for r in range(3):
                iw[r] = inertia[j, r, 0] * w[0] + inertia[j, r, 1] * w[1] + inertia[j, r, 2] * w[2]
            for r in range(3):
                ang[t, r] += poses[t, j, r, 0] * iw[0] + poses[t, j, r, 1] * iw[1] + poses[t, j, r, 2] * iw[2]
    if n >= 2:
        for r in range(3):
            moment[0, r] += (ang[1, r] - ang[0, r]) / dt
            moment[n - 1, r] += (ang[n - 1, r] - ang[n - 2, r]) / dt
            for t in range(1, n - 1):
                moment[t, r] += (ang[t + 1, r] - ang[t - 1, r]) / (2.0 * dt)
    return force, moment, mc


def _dynamics(parts: list[_Part]) -> Dynamics:
    force = sum(p.force for p in parts)
    moment = sum(p.moment for p in parts)
    com = sum(p.mc for p in parts) / sum(p.mass for p in parts)
    return Dynamics(force, moment, zmp_from_wrench(force, moment), com)


def multibody_dynamics(kin: BatchKinematics, poses: np.ndarray, dt: float) -> Dynamics:
    """Contact wrench and ZMP of a uniformly sampled motion from its (N, njoints, 4, 4) joint poses."""
    return _dynamics([_part(kin, poses, dt, np.arange(kin.njoints))])


def _translated(part: _Part, shift: np.ndarray, dt: float) -> _Part:
    """The same bodies, all moved by ``shift`` (N, 3) (rotations unchanged: L̇ is the same)."""
    s_dd = _second_derivative(shift, dt)
    force = part.force + part.mass * s_dd
    moment = (part.moment + np.cross(shift, part.force) + np.cross(part.mc, s_dd)
              + part.mass * np.cross(shift, s_dd))
    return _Part(force, moment, part.mc + part.mass * shift, part.mass)


def rnea_zmp(robot: RobotModel, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """ZMP (2,) by Pinocchio's RNEA: the base wrench of the floating base is the contact wrench."""
    d = robot.model.createData()
    tau = pin.rnea(robot.model, d, q, v, a)
    pin.forwardKinematics(robot.model, d, q)  # RNEA works in local frames: oMi is not set by it
    base = d.oMi[1]
    f = pin.Force(tau[:3], tau[3:6])
    world = base.act(f)  # expressed in the world frame, about the origin
    return zmp_from_wrench(world.linear[None], world.angular[None])[0]


def cart_table_correction(error: np.ndarray, z_c: float, dt: float) -> np.ndarray:
    """Δx (N, k) solving Δx − (z_c/g) Δẍ = e for e (N, k) in the frequency domain.

    The error is zero-padded to at least twice its length, so the solution is the (non-causal)
    convolution with the cart-table kernel, decaying as exp(−|t|/√(z_c/g)) beyond the motion,
    rather than wrapping around from its end to its start. The padded length is the next one
    whose factors are small (``scipy.fft.next_fast_len``): twice a 16 s motion at 200 Hz has a
    prime factor of 1087, which made each transform 5-10x slower."""
    n = len(error)
    m = scipy.fft.next_fast_len(2 * n, real=True)
    omega = 2.0 * np.pi * np.fft.rfftfreq(m, dt)
    spectrum = np.fft.rfft(error, n=m, axis=0)
    return np.fft.irfft(spectrum / (1.0 + (z_c / GRAVITY) * omega[:, None] ** 2), n=m, axis=0)[:n]


@dataclass(frozen=True)
class RunningWaist:
    """The running trajectory's waist where a replanned motion takes over: the stabilized motion
    must pass through it at this velocity (without it, a replan's stabilizer starts at rest, and
    after a slow step its start lay 2-4 cm from where the robot was)."""

    xy: np.ndarray  # (2,) [m] the running trajectory's waist there
    velocity: np.ndarray  # (2,) [m/s]


def seam_continuation(n: int, index: int, offset: np.ndarray, velocity: np.ndarray, T: float,
                      dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(c, ZMP transient), each (n, 2): a waist correction with c = ``offset`` and ċ = ``velocity``
    at sample ``index`` that dies out as e^(−|s|/T), and the ZMP it moves by after the seam by the
    cart-table model (c − T² c̈ = 2 (Δv + Δ/T) T e^(−s/T); zero before the seam, where c mirrors
    itself so that it is smooth through the seam)."""
    s = (np.arange(n) - index)[:, None] * dt
    after = s >= 0
    rate_after = velocity + offset / T
    rate_before = velocity - offset / T
    c = np.where(after, (offset + rate_after * s) * np.exp(-s / T), (offset + rate_before * s) * np.exp(s / T))
    transient = np.where(after, 2.0 * T * rate_after * np.exp(-np.abs(s) / T), 0.0)
    return c, transient


def velocity_at(x: np.ndarray, i: int, dt: float) -> np.ndarray:
    """The rate of ``x`` (N, k) at sample ``i``: central differences (one-sided at the ends)."""
    lo, hi = max(i - 1, 0), min(i + 1, len(x) - 1)
    return (x[hi] - x[lo]) / ((hi - lo) * dt) if hi > lo else np.zeros(x.shape[1])


@dataclass(frozen=True)
class StabilizationResult:
    Q: np.ndarray  # (N, nq) stabilized configurations
    dynamics: Dynamics  # of the stabilized motion
    zmp_reference: np.ndarray  # (N, 2)
    waist_shift: np.ndarray  # (N, 2) [m] total horizontal correction
    errors: tuple[float, ...]  # max ‖ZMP_ref − ZMP‖ [m] before each correction, and after the last
    converged: bool


class Stabilizer:
    """FFT ZMP compensation of dense motions of one robot."""

    def __init__(self, robot: RobotModel, ik: LegIK | None = None) -> None:
        self.robot = robot
        self.kin = BatchKinematics(robot)
        self.ik = ik or LegIK(robot)
        self.leg_q = {s: robot.leg_q_indices(s) for s in SIDES}
        m = robot.model
        self.leg_joints = np.array(sorted(m.getJointId(f"{s}_{j}") for s in SIDES for j in LEG_JOINTS))
        self.upper_bodies = np.array([j for j in range(m.njoints) if j not in set(self.leg_joints)])
        for j in self.upper_bodies:  # the upper body must not hang below a leg joint
            if any(p in set(self.leg_joints) for p in m.supports[int(j)]):
                raise StabilizationError(f"body {m.names[j]} is carried by a leg; waist shifts would move it")

    def sole_poses(self, Q: np.ndarray) -> dict[str, np.ndarray]:
        poses = self.kin.joint_poses(Q)
        return {s: self.kin.frame_poses(poses, f"{s}_sole") for s in SIDES}

    def with_waist(self, Q: np.ndarray, shift: np.ndarray, soles: dict[str, np.ndarray]) -> np.ndarray:
        """``Q`` with the base moved horizontally by ``shift`` and the legs solved for ``soles``."""
        out = np.array(Q)
        out[:, :2] += shift
        pelvis = np.zeros((len(Q), 4, 4))
        pelvis[:, :3, :3] = quaternion_matrices(out[:, 3:7])
        pelvis[:, :3, 3] = out[:, :3]
        pelvis[:, 3, 3] = 1.0
        for s in SIDES:
            try:
                out[:, self.leg_q[s]] = batch_leg_ik(self.ik.legs[s], pelvis, soles[s])
            except LegIKError as exc:
                raise StabilizationError(f"ZMP compensation moved the waist out of the legs' reach: {exc}") from exc
        return out

    def stabilize(self, Q: np.ndarray, soles: dict[str, np.ndarray], zmp_ref: np.ndarray, dt: float,
                  tolerance: float, max_iterations: int, gain: float = 1.0,
                  running: RunningWaist | None = None, seam: int = 0) -> StabilizationResult:
        """Shift the waist of the motion ``Q`` until its multibody ZMP follows ``zmp_ref``; with
        ``running``, from that waist state at sample ``seam`` on (module docstring), the ZMP
        before it not counted.

        Only the legs change between iterations: the rest of the body translates rigidly with the
        waist, so its part of the dynamics is updated in closed form and only the legs are redone."""
        kin = self.kin
        shift = np.zeros((len(Q), 2))
        errors = []
        current = self.with_waist(Q, shift, soles)
        poses0 = kin.joint_poses(current)
        upper = _part(kin, poses0, dt, self.upper_bodies)
        legs = self.leg_joints

        def dynamics(poses: np.ndarray, shift3: np.ndarray) -> Dynamics:
            return _dynamics([_translated(upper, shift3, dt), _part(kin, poses, dt, legs)])

        zeros = np.zeros((len(Q), 3))
        dyn = dynamics(poses0, zeros)
        z_c = float(dyn.com[:, 2].mean())
        T = float(np.sqrt(z_c / GRAVITY))
        counted = np.ones(len(Q), bool)
        reference = np.array(zmp_ref, dtype=float)
        if running is not None:
            if not 0 <= seam < len(Q):
                raise StabilizationError(f"the seam sample {seam} is outside the motion's {len(Q)}")
            counted[:seam] = False
        poses = poses0.copy()  # one buffer: each iteration moves the base and redoes the legs in it
        for it in range(max(max_iterations, 1 if running is not None else 0)):
            e = np.where(counted[:, None], reference - dyn.zmp, 0.0)
            errors.append(float(np.linalg.norm(e, axis=1).max()))
            if errors[-1] < tolerance and (running is None or it > 0):  # a seam is met at least once
                break
            shift = shift + gain * cart_table_correction(e, z_c, dt)
            if running is not None:
                shift, moved = self._continued(shift, running, seam, Q, T, dt)
                reference = reference + moved
            current = self.with_waist(Q, shift, soles)
            shift3 = np.hstack([shift, np.zeros((len(Q), 1))])
            poses[:, 1] = poses0[:, 1]
            poses[:, 1, :3, 3] += shift3
            poses = kin.joint_poses(current, list(legs), poses)
            dyn = dynamics(poses, shift3)
        else:
            e = np.where(counted[:, None], reference - dyn.zmp, 0.0)
            errors.append(float(np.linalg.norm(e, axis=1).max()))
        return StabilizationResult(current, dyn, reference, shift, tuple(errors), errors[-1] < tolerance)

    @staticmethod
    def _continued(shift: np.ndarray, running: RunningWaist, i: int, Q: np.ndarray, T: float, dt: float
                   ) -> tuple[np.ndarray, np.ndarray]:
        """``shift`` corrected to meet ``running`` at sample ``i``, and the ZMP transient that costs."""
        offset = running.xy - (Q[i, :2] + shift[i])
        velocity = running.velocity - (velocity_at(Q[:, :2], i, dt) + velocity_at(shift, i, dt))
        c, moved = seam_continuation(len(Q), i, offset, velocity, T, dt)
        return shift + c, moved
