"""The humanoid as a floating-base Pinocchio model: kinematics, COM, frames and Jacobians.

Configuration vectors use Pinocchio's layout: ``q = [x, y, z, qx, qy, qz, qw, joints...]`` with the
base pose of ``base_link`` (the pelvis) in the world, and the actuated joints in
``RobotModel.joint_names`` order. Every other stage (IK, PyBullet, ROS joint states) maps joints by
name through this class, never by position.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from friction_walk.paths import ROBOT_URDF
from friction_walk.errors import FrictionWalkError

#: The two feet, with their REP 120 sole frames and the first joint of each leg chain.
SIDES = ("l", "r")
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch", "ankle_roll")


class RobotModelError(FrictionWalkError):
    """The URDF cannot be used as this project's humanoid."""


@dataclass(frozen=True)
class JointLimits:
    """Per actuated joint, in ``RobotModel.joint_names`` order."""

    lower: np.ndarray  # [rad]
    upper: np.ndarray  # [rad]
    velocity: np.ndarray  # [rad/s]
    effort: np.ndarray  # [N·m]


def pose_matrix(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """A 4x4 homogeneous transform."""
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = translation
    return t


def _link_parents(urdf_xml: str) -> dict[str, str]:
    """child link -> parent link, from the URDF's joints (the tf tree of the robot)."""
    root = ET.fromstring(urdf_xml)
    return {j.find("child").get("link"): j.find("parent").get("link") for j in root.iter("joint")}


class RobotModel:
    """Pinocchio model and data of the humanoid, loaded from its URDF with a free-flyer base."""

    def __init__(self, urdf_path: Path | str = ROBOT_URDF, urdf_xml: str | None = None) -> None:
        """Load ``urdf_path``, or the URDF text ``urdf_xml`` (e.g. /robot_description) if given."""
        self.urdf_path = Path(urdf_path) if urdf_xml is None else Path("<robot_description>")
        try:
            if urdf_xml is None:
                self.model = pin.buildModelFromUrdf(str(self.urdf_path), pin.JointModelFreeFlyer())
            else:
                self.model = pin.buildModelFromXML(urdf_xml, pin.JointModelFreeFlyer())
        except (RuntimeError, ValueError) as exc:
            msg = f"cannot load robot URDF {self.urdf_path}: {exc}"
            raise RobotModelError(msg) from exc
        self.data = self.model.createData()
        self.link_parent = _link_parents(urdf_xml if urdf_xml is not None else self.urdf_path.read_text())
        # joint 0 is the universe, joint 1 the free flyer: the rest are the actuated joints.
        self.joint_names: list[str] = list(self.model.names[2:])
        for j in range(2, self.model.njoints):
            if self.model.joints[j].nq != 1:
                msg = f"joint {self.model.names[j]} is not a 1-DoF joint; only revolute joints are supported"
                raise RobotModelError(msg)
        self._joint_q_index = {n: self.model.joints[self.model.getJointId(n)].idx_q for n in self.joint_names}
        self.limits = JointLimits(
            lower=np.array(self.model.lowerPositionLimit[7:]),
            upper=np.array(self.model.upperPositionLimit[7:]),
            velocity=np.array(self.model.velocityLimit[6:]),
            effort=np.array(self.model.effortLimit[6:]),
        )
        self.body_names: list[str] = [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]
        for side in SIDES:
            for j in LEG_JOINTS:
                if f"{side}_{j}" not in self._joint_q_index:
                    msg = f"URDF {self.urdf_path} lacks the leg joint {side}_{j}"
                    raise RobotModelError(msg)
            self.frame_id(f"{side}_sole")

    # -- configuration ------------------------------------------------------------------------
    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(pin.computeTotalMass(self.model))

    def q_index(self, joint: str) -> int:
        """Index of ``joint`` in the configuration vector."""
        try:
            return self._joint_q_index[joint]
        except KeyError:
            msg = f"unknown joint {joint!r}; the robot has {', '.join(self.joint_names)}"
            raise RobotModelError(msg) from None

    def leg_q_indices(self, side: str) -> list[int]:
        """Configuration indices of a leg's 6 joints, hip yaw first."""
        return [self.q_index(f"{side}_{j}") for j in LEG_JOINTS]

    def neutral(self) -> np.ndarray:
        """Base at the origin, all joints zero (legs straight, arms hanging)."""
        return pin.neutral(self.model)

    def configuration(self, base_pose: np.ndarray, joints: dict[str, float] | np.ndarray | None = None) -> np.ndarray:
        """Build ``q`` from a 4x4 base pose and joint angles (a name→angle dict or a full vector)."""
        q = self.neutral()
        q[:7] = pin.SE3ToXYZQUAT(pin.SE3(base_pose[:3, :3], base_pose[:3, 3]))
        if isinstance(joints, dict):
            for name, value in joints.items():
                q[self.q_index(name)] = value
        elif joints is not None:
            joints = np.asarray(joints, dtype=float)
            if joints.shape != (len(self.joint_names),):
                msg = f"expected {len(self.joint_names)} joint angles, got shape {joints.shape}"
                raise RobotModelError(msg)
            q[7:] = joints
        return q

    def base_pose(self, q: np.ndarray) -> np.ndarray:
        """4x4 world pose of ``base_link``."""
        return pin.XYZQUATToSE3(q[:7]).homogeneous

    def random_configuration(self, rng: np.random.Generator, base_pose: np.ndarray | None = None) -> np.ndarray:
        """Joints uniform within their limits; base at ``base_pose`` (identity if None)."""
        joints = rng.uniform(self.limits.lower, self.limits.upper)
        return self.configuration(np.eye(4) if base_pose is None else base_pose, joints)

    # -- kinematics ---------------------------------------------------------------------------
    def frame_id(self, name: str) -> int:
        if not self.model.existFrame(name):
            msg = f"unknown frame {name!r}; bodies are {', '.join(self.body_names)}"
            raise RobotModelError(msg)
        return self.model.getFrameId(name)

    def update(self, q: np.ndarray) -> None:
        """Forward kinematics and frame placements for ``q`` (cached in ``self.data``)."""
        pin.framesForwardKinematics(self.model, self.data, q)

    def frame_pose(self, q: np.ndarray, name: str) -> np.ndarray:
        """4x4 world pose of frame ``name``."""
        self.update(q)
        return self.data.oMf[self.frame_id(name)].homogeneous

    def link_poses(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """4x4 world pose of every link (URDF link frame, not its inertial frame)."""
        self.update(q)
        return {n: self.data.oMf[self.model.getFrameId(n)].homogeneous for n in self.body_names}

    def com(self, q: np.ndarray) -> np.ndarray:
        """Centre of mass [m] in the world."""
        return np.array(pin.centerOfMass(self.model, self.data, q))

    def frame_jacobian(self, q: np.ndarray, name: str, aligned: bool = True) -> np.ndarray:
        """6 x nv Jacobian (linear; angular) of frame ``name``.

        ``aligned``: expressed at the frame origin with world-aligned axes (LOCAL_WORLD_ALIGNED);
        otherwise in the frame's own axes (LOCAL).
        """
        ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED if aligned else pin.ReferenceFrame.LOCAL
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return np.array(pin.getFrameJacobian(self.model, self.data, self.frame_id(name), ref))

    def com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """3 x nv Jacobian of the centre of mass."""
        return np.array(pin.jacobianCenterOfMass(self.model, self.data, q))
