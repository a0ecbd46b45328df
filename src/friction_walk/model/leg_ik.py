"""Closed-form inverse kinematics of a 6-DoF leg: pelvis pose + sole pose -> 6 joint angles.

The leg is hip yaw-roll-pitch (axes z, x, y meeting at the hip centre), knee pitch, ankle
pitch-roll (axes y, x meeting at the ankle centre), the sole a fixed offset below the ankle.
With intersecting hip and ankle axes the problem decouples (as in Kajita et al., "Introduction to
Humanoid Robotics", sec. 2.5): the hip-ankle distance gives the knee, the hip centre seen from the
foot gives the ankle angles, and the remaining rotation gives the hip angles. The geometry is read
from the Pinocchio model, so IK and the URDF cannot drift apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import pinocchio as pin

from friction_walk.model.robot import LEG_JOINTS, RobotModel, RobotModelError
from friction_walk.errors import FrictionWalkError


class LegIKError(FrictionWalkError):
    """The requested sole pose cannot be reached by the leg."""


#: Joint model short names expected along the leg, hip yaw first.
#: [rad] how far past a limit a solution may lie: near the straight knee (a singularity) the
#: angles are ill-conditioned at ~1e-8 rad while the sole pose stays exact.
LIMIT_TOLERANCE = 1e-6

_EXPECTED_AXES = ("JointModelRZ", "JointModelRX", "JointModelRY", "JointModelRY", "JointModelRY", "JointModelRX")


@dataclass(frozen=True)
class LegGeometry:
    """One leg's dimensions [m] and joint limits [rad], read from the robot model."""

    side: str
    hip_offset: np.ndarray  # hip centre in the base_link frame
    thigh: float  # hip centre -> knee axis
    shank: float  # knee axis -> ankle centre
    ankle_height: float  # ankle centre -> sole plane
    lower: np.ndarray  # joint limits, hip yaw first
    upper: np.ndarray

    @classmethod
    def from_model(cls, robot: RobotModel, side: str) -> "LegGeometry":
        m = robot.model
        ids = [m.getJointId(f"{side}_{j}") for j in LEG_JOINTS]
        for jid, expected in zip(ids, _EXPECTED_AXES):
            if m.joints[jid].shortname() != expected:
                msg = f"{m.names[jid]} is {m.joints[jid].shortname()}, analytic leg IK needs {expected}"
                raise RobotModelError(msg)
        place = [m.jointPlacements[jid] for jid in ids]
        if m.names[m.parents[ids[0]]] != "root_joint":
            msg = f"{side}_hip_yaw must be attached to base_link"
            raise RobotModelError(msg)
        sole = m.frames[robot.frame_id(f"{side}_sole")]
        if sole.parentJoint != ids[5]:
            msg = f"{side}_sole must be fixed to the ankle roll link"
            raise RobotModelError(msg)
        checks = [
            (place[0].rotation, np.eye(3)), (place[1].homogeneous, np.eye(4)), (place[2].homogeneous, np.eye(4)),
            (place[3].rotation, np.eye(3)), (place[4].rotation, np.eye(3)), (place[5].homogeneous, np.eye(4)),
            (sole.placement.rotation, np.eye(3)),
            (place[3].translation[:2], np.zeros(2)), (place[4].translation[:2], np.zeros(2)),
            (sole.placement.translation[:2], np.zeros(2)),
        ]
        if not all(np.allclose(a, b, atol=1e-12) for a, b in checks):
            msg = f"the {side} leg's axes do not meet at the hip and the ankle; analytic IK does not apply"
            raise RobotModelError(msg)
        qi = robot.leg_q_indices(side)
        return cls(
            side=side,
            hip_offset=np.array(place[0].translation),
            thigh=float(-place[3].translation[2]),
            shank=float(-place[4].translation[2]),
            ankle_height=float(-sole.placement.translation[2]),
            lower=np.array(robot.model.lowerPositionLimit[qi]),
            upper=np.array(robot.model.upperPositionLimit[qi]),
        )


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def leg_fk(leg: LegGeometry, q: np.ndarray) -> np.ndarray:
    """4x4 pose of the sole frame in the base_link frame for the 6 leg angles ``q``."""
    r_hip = _rz(q[0]) @ _rx(q[1]) @ _ry(q[2])
    r_knee = r_hip @ _ry(q[3])
    r_sole = r_knee @ _ry(q[4]) @ _rx(q[5])
    down = np.array([0.0, 0.0, -1.0])
    p = leg.hip_offset + r_hip @ (leg.thigh * down) + r_knee @ (leg.shank * down) + r_sole @ (leg.ankle_height * down)
    t = np.eye(4)
    t[:3, :3] = r_sole
    t[:3, 3] = p
    return t


@nb.njit(cache=True)
def _leg_angles(pelvis, sole, ankle_height, hip_offset, l1, l2, branches):
    """Per sample: the six leg angles (hip yaw, roll, pitch, knee, ankle pitch, roll) of each
    ankle-roll branch (the hip above the foot plane first, then below it), the squared hip-ankle
    distance and the knee's cosine (out of [-1, 1]: out of reach; the angles then take the clipped
    value). The sole's pose in the pelvis frame by transposition (rigid transforms). Compiled: the
    optimizer's projection and initial guess solve thousands of legs, ~50 µs each in numpy."""
    n = pelvis.shape[0]
    q = np.empty((n, branches, 6))
    c2_out, cos_out = np.empty(n), np.empty(n)
    rs, m = np.empty((3, 3)), np.empty((3, 3))
    ps, r = np.empty(3), np.empty(3)
    for t in range(n):
        for a in range(3):
            for b in range(3):
                v = 0.0
                for k in range(3):
                    v += pelvis[t, k, a] * sole[t, k, b]
                rs[a, b] = v
            v = 0.0
            for k in range(3):
                v += pelvis[t, k, a] * (sole[t, k, 3] - pelvis[t, k, 3])
            ps[a] = v
        for a in range(3):  # r = rsᵀ (hip - ankle), ankle = ps + rs[:, 2]·ankle_height
            v = 0.0
            for b in range(3):
                v += rs[b, a] * (hip_offset[b] - (ps[b] + rs[b, 2] * ankle_height))
            r[a] = v
        c2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
        cos_knee = (c2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        c2_out[t], cos_out[t] = c2, cos_knee
        knee = math.acos(min(max(cos_knee, -1.0), 1.0))
        roll0 = math.atan2(r[1], r[2])
        for branch in range(branches):
            roll = roll0 if branch == 0 else roll0 - math.copysign(math.pi, roll0)
            c = r[1] * math.sin(roll) + r[2] * math.cos(roll)
            pitch = -math.atan2(r[0], c) - math.atan2(l1 * math.sin(knee), l1 * math.cos(knee) + l2)
            # m = rs · Rx(-roll) · Ry(-(knee + pitch)) = Rz(hip yaw) Rx(hip roll) Ry(hip pitch)
            cr, sr = math.cos(-roll), math.sin(-roll)
            cp, sp = math.cos(-(knee + pitch)), math.sin(-(knee + pitch))
            for a in range(3):
                x0, x1, x2 = rs[a, 0], rs[a, 1] * cr + rs[a, 2] * sr, -rs[a, 1] * sr + rs[a, 2] * cr
                m[a, 0], m[a, 1], m[a, 2] = x0 * cp - x2 * sp, x1, x0 * sp + x2 * cp
            q[t, branch, 0] = math.atan2(-m[0, 1], m[1, 1])
            q[t, branch, 1] = math.atan2(m[2, 1], math.hypot(m[0, 1], m[1, 1]))
            q[t, branch, 2] = math.atan2(-m[2, 0], m[2, 2])
            q[t, branch, 3], q[t, branch, 4], q[t, branch, 5] = knee, pitch, roll
    return q, c2_out, cos_out


def leg_angles(leg: LegGeometry, pelvis: np.ndarray, sole: np.ndarray, branches: int = 2):
    """(N, branches, 6) leg angles, (N,) squared hip-ankle distances and (N,) knee cosines for
    (N, 4, 4) pelvis and sole world poses (see ``_leg_angles``); no reach or limit check."""
    pelvis, sole = (np.ascontiguousarray(a, dtype=np.float64) for a in (pelvis, sole))
    return _leg_angles(pelvis, sole, float(leg.ankle_height), np.asarray(leg.hip_offset, dtype=np.float64),
                       float(leg.thigh), float(leg.shank), branches)


def solve_leg_ik(leg: LegGeometry, pelvis: np.ndarray, sole: np.ndarray, check_limits: bool = True) -> np.ndarray:
    """The 6 leg angles (hip yaw first) that put the sole frame at ``sole`` for the given pelvis.

    ``pelvis`` and ``sole`` are 4x4 world poses. Raises ``LegIKError`` naming the reason when the
    pose is out of reach (too far, too close, or outside a joint's limits). Of the two ankle-roll
    branches (the hip above or below the foot plane) it keeps the first within the limits.
    """
    q, c2, cos_knee = leg_angles(leg, np.asarray(pelvis)[None], np.asarray(sole)[None], 2 if check_limits else 1)
    dist, cos_knee = float(np.sqrt(c2[0])), float(cos_knee[0])
    l1, l2 = leg.thigh, leg.shank
    if cos_knee > 1.0 + 1e-12:
        msg = f"{leg.side} sole out of reach: hip-ankle distance {dist:.3f} m > leg length {l1 + l2:.3f} m"
        raise LegIKError(msg)
    if cos_knee < -1.0 - 1e-12:
        msg = f"{leg.side} sole too close to the hip: {dist:.3f} m < {abs(l1 - l2):.3f} m"
        raise LegIKError(msg)
    candidates = q[0]
    if not check_limits:
        return candidates[0]
    within = ((candidates >= leg.lower - LIMIT_TOLERANCE) & (candidates <= leg.upper + LIMIT_TOLERANCE)).all(axis=1)
    if within.any():
        return candidates[int(np.argmax(within))]
    q = candidates[0]
    i = int(np.flatnonzero((q < leg.lower - LIMIT_TOLERANCE) | (q > leg.upper + LIMIT_TOLERANCE))[0])
    msg = (f"{leg.side} sole pose needs {leg.side}_{LEG_JOINTS[i]} = {q[i]:.3f} rad, outside its "
           f"limits [{leg.lower[i]:.3f}, {leg.upper[i]:.3f}]")
    raise LegIKError(msg)


class LegIK:
    """Analytic IK for both legs of a ``RobotModel``, writing into configuration vectors."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.legs = {s: LegGeometry.from_model(robot, s) for s in ("l", "r")}
        self._qi = {s: robot.leg_q_indices(s) for s in ("l", "r")}

    def solve(self, pelvis: np.ndarray, soles: dict[str, np.ndarray], q: np.ndarray | None = None) -> np.ndarray:
        """Configuration with the base at ``pelvis`` and each sole in ``soles`` ({'l': T, 'r': T}).

        Joints not in the legs keep their values from ``q`` (zero if None).
        """
        return self.configuration(pelvis, {side: solve_leg_ik(self.legs[side], pelvis, target)
                                           for side, target in soles.items()}, q)

    def configuration(self, pelvis: np.ndarray, legs: dict[str, np.ndarray], q: np.ndarray | None = None) -> np.ndarray:
        """Configuration with the base at ``pelvis`` and the 6 angles of each leg in ``legs``
        ({'l': angles, 'r': angles}, hip yaw first); the other joints from ``q`` (zero if None)."""
        out = self.robot.neutral() if q is None else np.array(q, dtype=float)
        out[:7] = pin.SE3ToXYZQUAT(pin.SE3(pelvis[:3, :3], pelvis[:3, 3]))
        for side, angles in legs.items():
            out[self._qi[side]] = angles
        return out
