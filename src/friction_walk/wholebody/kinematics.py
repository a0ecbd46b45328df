"""Forward kinematics and analytic leg IK of many configurations at once (numpy, no Python loop
over samples).

Stabilization and evaluation need every link of every sample of a dense trajectory (thousands of
configurations, several times over); one Pinocchio call per sample would cost ~10× more. The
tree, joint placements, axes and inertias are read from the Pinocchio model, and tests check both
functions against Pinocchio and ``LegIK`` sample by sample.
"""

from __future__ import annotations

import numba as nb
import numpy as np
import pinocchio as pin

from friction_walk.model.leg_ik import LIMIT_TOLERANCE, LegGeometry, LegIKError, leg_angles
from friction_walk.model.robot import LEG_JOINTS, RobotModel

_AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def quaternion_matrices(quat: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations of unit quaternions (N, 4) in (x, y, z, w) order."""
    x, y, z, w = quat.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


def rotation_quaternions(rot: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions (x, y, z, w) of (N, 3, 3) rotations (the inverse of ``quaternion_matrices``)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(rot).as_quat()


@nb.njit(cache=True)
def _chain_poses(out, Q, joints, parents, placements, axes, idx_q, identity):
    """Into ``out`` (N, njoints, 4, 4): the world pose of each of ``joints`` (ascending) from its
    parent's: position parent_p + parent_R·place_p, rotation parent_R·place_R·R_axis(q). Why a loop:
    thousands of samples × 3×3 products were numpy calls on tiny matrices, most of stabilization."""
    rot = np.empty((3, 3))
    for n in range(out.shape[0]):
        for jj in range(len(joints)):
            j = joints[jj]
            par = parents[j]
            for r in range(3):
                acc = out[n, par, r, 3]
                for c in range(3):
                    acc += out[n, par, r, c] * placements[j, c, 3]
                out[n, j, r, 3] = acc
            for r in range(3):
                for c in range(3):
                    if identity[j]:
                        rot[r, c] = out[n, par, r, c]
                    else:
                        acc = 0.0
                        for k in range(3):
                            acc += out[n, par, r, k] * placements[j, k, c]
                        rot[r, c] = acc
            a = axes[j]
            i, k = (1, 2) if a == 0 else ((2, 0) if a == 1 else (0, 1))
            theta = Q[n, idx_q[j]]
            cth, sth = np.cos(theta), np.sin(theta)
            for r in range(3):  # rot @ R_axis(θ): the axis column stays, the other two turn by θ
                out[n, j, r, a] = rot[r, a]
                out[n, j, r, i] = cth * rot[r, i] + sth * rot[r, k]
                out[n, j, r, k] = cth * rot[r, k] - sth * rot[r, i]


class BatchKinematics:
    """Joint poses, link centres of mass and inertias for arrays of configurations."""

    def __init__(self, robot: RobotModel) -> None:
        m = robot.model
        self.robot = robot
        self.njoints = m.njoints
        self.parents = [int(p) for p in m.parents]
        self.placements = [m.jointPlacements[j].homogeneous for j in range(m.njoints)]
        self.axes = [None, None] + [_AXES[m.joints[j].shortname()] for j in range(2, m.njoints)]
        self.idx_q = [int(m.joints[j].idx_q) for j in range(m.njoints)]
        self.mass = np.array([m.inertias[j].mass for j in range(m.njoints)])
        self.lever = np.array([m.inertias[j].lever for j in range(m.njoints)])
        self.inertia = np.array([m.inertias[j].inertia for j in range(m.njoints)])
        self.subtree = np.zeros((m.njoints, m.njoints))  # subtree[j, i] = 1 if body i is beyond joint j
        for j in range(1, m.njoints):
            self.subtree[j, list(m.subtrees[j])] = 1.0
        # the tree as arrays for the compiled chain (``_chain_poses``)
        self._parents = np.array(self.parents, dtype=np.int64)
        self._placements = np.ascontiguousarray(np.array(self.placements, dtype=np.float64))
        self._axes = np.array([-1 if a is None else a for a in self.axes], dtype=np.int64)
        self._idx_q = np.array(self.idx_q, dtype=np.int64)
        self._identity_mask = np.array([np.allclose(p[:3, :3], np.eye(3)) for p in self.placements], dtype=np.bool_)
        self.frame_joint = {f.name: int(f.parentJoint) for f in m.frames}
        self.frame_placement = {f.name: f.placement.homogeneous for f in m.frames}

    def joint_poses(self, Q: np.ndarray, joints: list[int] | None = None, out: np.ndarray | None = None) -> np.ndarray:
        """(N, njoints, 4, 4) world poses of the joint frames (Pinocchio's oMi).

        With ``joints`` (ascending ids), only those are recomputed into ``out``, whose base and other
        joints are taken as they are (e.g. the legs after the base moved)."""
        n = len(Q)
        if out is None or joints is None:
            out = np.zeros((n, self.njoints, 4, 4))
            out[:, :, 3, 3] = 1.0
            out[:, 0, :3, :3] = np.eye(3)
            out[:, 1, :3, :3] = quaternion_matrices(Q[:, 3:7])
            out[:, 1, :3, 3] = Q[:, :3]
            joints = list(range(2, self.njoints))
        joints = np.asarray(joints, dtype=np.int64)
        if len(joints) and (joints.min() < 2 or joints.max() >= self.njoints or np.any(np.diff(joints) <= 0)):
            raise ValueError(f"joint ids must ascend within [2, {self.njoints}), got {joints.tolist()}")
        if out.shape != (n, self.njoints, 4, 4) or Q.shape[0] != n:
            raise ValueError(f"out must be ({n}, {self.njoints}, 4, 4) for {n} configurations, got {out.shape}")
        _chain_poses(out, Q, joints, self._parents, self._placements, self._axes,
                     self._idx_q, self._identity_mask)
        return out

    def frame_poses(self, poses: np.ndarray, frame: str) -> np.ndarray:
        """(N, 4, 4) world poses of a frame from ``joint_poses`` output."""
        return poses[:, self.frame_joint[frame]] @ self.frame_placement[frame]

    def link_coms(self, poses: np.ndarray) -> np.ndarray:
        """(N, njoints, 3) world centres of mass of the bodies."""
        return (poses[:, :, :3, :3] @ self.lever[:, :, None])[..., 0] + poses[:, :, :3, 3]

    def com(self, poses: np.ndarray) -> np.ndarray:
        """(N, 3) whole-body centre of mass."""
        return np.tensordot(self.link_coms(poses), self.mass, axes=([1], [0])) / self.mass.sum()


def batch_leg_ik(leg: LegGeometry, pelvis: np.ndarray, sole: np.ndarray, strict: bool = True):
    """(N, 6) leg angles for (N, 4, 4) pelvis and sole world poses — ``solve_leg_ik`` vectorized
    (the branch with the hip above the foot); ``LegIKError`` names the first bad sample. With
    ``strict=False`` nothing is raised: (angles, reachable), the (N,) mask of the samples in reach
    and within the joint limits (the others' angles mean nothing)."""
    pelvis, sole = (np.ascontiguousarray(a, dtype=np.float64) for a in (pelvis, sole))
    q, c2, cos_knee = leg_angles(leg, pelvis, sole, 1)
    q = q[:, 0]
    out_of_reach = (cos_knee > 1.0 + 1e-12) | (cos_knee < -1.0 - 1e-12)
    bad = np.flatnonzero(out_of_reach)
    if strict and len(bad):
        i = int(bad[0])
        raise LegIKError(f"{leg.side} sole out of reach at sample {i}: hip-ankle distance "
                         f"{np.sqrt(c2[i]):.3f} m, leg {leg.thigh + leg.shank:.3f} m")
    out = (q < leg.lower - LIMIT_TOLERANCE) | (q > leg.upper + LIMIT_TOLERANCE)
    if not strict:
        return q, ~out_of_reach & ~out.any(axis=1)
    if out.any():
        i, k = (int(v) for v in np.argwhere(out)[0])
        raise LegIKError(f"{leg.side} leg at sample {i} needs {leg.side}_{LEG_JOINTS[k]} = {q[i, k]:.3f} rad, "
                         f"outside [{leg.lower[k]:.3f}, {leg.upper[k]:.3f}]")
    return q


def pinocchio_joint_poses(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """(njoints, 4, 4) oMi by Pinocchio, for tests."""
    d = robot.model.createData()
    pin.forwardKinematics(robot.model, d, q)
    return np.array([d.oMi[j].homogeneous for j in range(robot.model.njoints)])
