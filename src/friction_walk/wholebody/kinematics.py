"""Forward kinematics and analytic leg IK of many configurations at once (numpy, no Python loop
over samples).

Stabilization and evaluation need every link of every sample of a dense trajectory (thousands of
configurations, several times over); one Pinocchio call per sample would cost ~10× more. The
tree, joint placements, axes and inertias are read from the Pinocchio model, and tests check both
functions against Pinocchio and ``LegIK`` sample by sample.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from friction_walk.model.leg_ik import LIMIT_TOLERANCE, LegGeometry, LegIKError
from friction_walk.model.robot import LEG_JOINTS, RobotModel

_AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def axis_rotations(axis: int, angle: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations by ``angle`` (N,) about the x, y or z axis (0, 1, 2)."""
    c, s = np.cos(angle), np.sin(angle)
    r = np.zeros(angle.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r[..., axis, axis] = 1.0
    r[..., i, i] = c
    r[..., j, j] = c
    r[..., i, j] = -s
    r[..., j, i] = s
    return r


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
        self._identity = [np.allclose(p[:3, :3], np.eye(3)) for p in self.placements]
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
        for j in joints:
            parent = out[:, self.parents[j]]
            place = self.placements[j]
            rot = parent[:, :3, :3]
            if not self._identity[j]:
                rot = rot @ place[:3, :3]
            out[:, j, :3, 3] = parent[:, :3, 3] + parent[:, :3, :3] @ place[:3, 3]
            # rot @ R_axis(θ): the axis column stays, the other two turn by θ
            a = self.axes[j]
            i, k = [(1, 2), (2, 0), (0, 1)][a]
            theta = Q[:, self.idx_q[j]]
            c, s_ = np.cos(theta)[:, None], np.sin(theta)[:, None]
            ci, ck = rot[:, :, i], rot[:, :, k]
            out[:, j, :3, a] = rot[:, :, a]
            out[:, j, :3, i] = c * ci + s_ * ck
            out[:, j, :3, k] = c * ck - s_ * ci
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
    rel = np.linalg.solve(pelvis, sole)
    r_s, p_s = rel[:, :3, :3], rel[:, :3, 3]
    ankle = p_s + r_s[:, :, 2] * leg.ankle_height
    r = np.einsum("nba,nb->na", r_s, leg.hip_offset - ankle)
    c2 = np.einsum("na,na->n", r, r)
    l1, l2 = leg.thigh, leg.shank
    cos_knee = (c2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    out_of_reach = (cos_knee > 1.0 + 1e-12) | (cos_knee < -1.0 - 1e-12)
    bad = np.flatnonzero(out_of_reach)
    if strict and len(bad):
        i = int(bad[0])
        raise LegIKError(f"{leg.side} sole out of reach at sample {i}: hip-ankle distance "
                         f"{np.sqrt(c2[i]):.3f} m, leg {l1 + l2:.3f} m")
    knee = np.arccos(np.clip(cos_knee, -1.0, 1.0))
    roll = np.arctan2(r[:, 1], r[:, 2])
    c = r[:, 1] * np.sin(roll) + r[:, 2] * np.cos(roll)
    pitch = -np.arctan2(r[:, 0], c) - np.arctan2(l1 * np.sin(knee), l1 * np.cos(knee) + l2)
    m = r_s @ axis_rotations(0, -roll) @ axis_rotations(1, -(knee + pitch))
    hip_yaw = np.arctan2(-m[:, 0, 1], m[:, 1, 1])
    hip_roll = np.arctan2(m[:, 2, 1], np.hypot(m[:, 0, 1], m[:, 1, 1]))
    hip_pitch = np.arctan2(-m[:, 2, 0], m[:, 2, 2])
    q = np.stack([hip_yaw, hip_roll, hip_pitch, knee, pitch, roll], axis=1)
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
