"""The humanoid in PyBullet: the same URDF as the Pinocchio model, driven by joint positions.

PyBullet places a body by its base *inertial* frame and reports link poses both as inertial
(COM) frames and URDF link frames; this class speaks only in URDF link frames and Pinocchio's
configuration layout, so that a ``q`` means the same pose here and in ``RobotModel``. Inertias
come from the URDF (``URDF_USE_INERTIA_FROM_FILE``), not from PyBullet's shape estimate.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from friction_walk.model.robot import RobotModel
from friction_walk.paths import ROBOT_URDF
from friction_walk.sim.bullet import pb


@dataclass(frozen=True)
class PositionGains:
    """PyBullet POSITION_CONTROL motor gains (dimensionless, per its constraint solver)."""

    position: float = 0.3
    velocity: float = 1.0
    effort_scale: float = 1.0  # fraction of each joint's URDF effort limit the motor may use


def _transform(pos: tuple, quat: tuple) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = np.reshape(pb.getMatrixFromQuaternion(quat), (3, 3))
    t[:3, 3] = pos
    return t


def _pos_quat(t: np.ndarray) -> tuple[list[float], list[float]]:
    from scipy.spatial.transform import Rotation  # local: only needed to place bodies

    return list(t[:3, 3]), list(Rotation.from_matrix(t[:3, :3]).as_quat())


class BulletRobot:
    """The robot body in a PyBullet client, with name-based joint and link access."""

    def __init__(self, client: int, robot: RobotModel, q: np.ndarray | None = None, urdf_path: Path | str = ROBOT_URDF) -> None:
        self.client = client
        self.robot = robot
        flags = pb.URDF_USE_INERTIA_FROM_FILE
        self.body = pb.loadURDF(str(urdf_path), flags=flags, physicsClientId=client)
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {pb.getBodyInfo(self.body, physicsClientId=client)[0].decode(): -1}
        for i in range(pb.getNumJoints(self.body, physicsClientId=client)):
            info = pb.getJointInfo(self.body, i, physicsClientId=client)
            self.link_index[info[12].decode()] = i
            if info[2] == pb.JOINT_REVOLUTE:
                self.joint_index[info[1].decode()] = i
        missing = set(robot.joint_names) - set(self.joint_index)
        if missing:
            msg = f"PyBullet body lacks joints {sorted(missing)}"
            raise ValueError(msg)
        self._joints = [self.joint_index[n] for n in robot.joint_names]  # pinocchio joint order
        self._effort = robot.limits.effort
        # base inertial frame in the base link frame (PyBullet reports and places the former)
        dyn = pb.getDynamicsInfo(self.body, -1, physicsClientId=client)
        self._base_inertial = _transform(dyn[3], dyn[4])
        # PyBullet enables velocity motors at load: switch them to torque-free until commanded
        pb.setJointMotorControlArray(self.body, self._joints, pb.VELOCITY_CONTROL,
                                     forces=[0.0] * len(self._joints), physicsClientId=client)
        # Bullet's friction of a contact is the *product* of both bodies' coefficients: the robot
        # gets 1.0 so that a floor's coefficient is the pair's. Friction anchors keep static
        # contacts static: without them Bullet lets a standing foot creep ~0.1 mm/s (false slip).
        # PyBullet's default velocity damping (0.04) is not physics: switched off.
        for i in self.link_index.values():
            pb.changeDynamics(self.body, i, lateralFriction=1.0, frictionAnchor=1, linearDamping=0.0,
                              angularDamping=0.0, physicsClientId=client)
        if q is not None:
            self.reset(q)

    # -- state ----------------------------------------------------------------------------------
    def reset(self, q: np.ndarray) -> None:
        """Teleport to configuration ``q`` (Pinocchio layout), zero velocity."""
        base = self.robot.base_pose(q) @ self._base_inertial
        pos, quat = _pos_quat(base)
        pb.resetBasePositionAndOrientation(self.body, pos, quat, physicsClientId=self.client)
        pb.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        for idx, value in zip(self._joints, q[7:]):
            pb.resetJointState(self.body, idx, float(value), 0.0, physicsClientId=self.client)

    def base_pose(self) -> np.ndarray:
        """4x4 world pose of base_link (the URDF link frame, not the inertial frame)."""
        pos, quat = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        return _transform(pos, quat) @ np.linalg.inv(self._base_inertial)

    def joint_positions(self) -> np.ndarray:
        """Actuated joint angles [rad] in ``RobotModel.joint_names`` order."""
        states = pb.getJointStates(self.body, self._joints, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def configuration(self) -> np.ndarray:
        """The current ``q`` in Pinocchio layout."""
        return self.robot.configuration(self.base_pose(), self.joint_positions())

    def link_poses(self, names: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
        """4x4 world pose of every link's URDF frame, or of the links ``names`` only (the executor
        samples three of the body's links 200 times a simulated second)."""
        wanted = self.link_index if names is None else {n: self.link_index[n] for n in names}
        out = {}
        indices = [i for i in wanted.values() if i >= 0]
        if indices:
            states = pb.getLinkStates(self.body, indices, computeForwardKinematics=True, physicsClientId=self.client)
            by_index = {i: n for n, i in wanted.items()}
            for i, s in zip(indices, states):
                out[by_index[i]] = _transform(s[4], s[5])
        base = [n for n, i in wanted.items() if i < 0]
        if base:
            out[base[0]] = self.base_pose()
        return out

    def mass_and_com(self) -> tuple[float, np.ndarray]:
        """Total mass [kg] and world centre of mass [m], summed over PyBullet's links."""
        pos, _ = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        masses = [pb.getDynamicsInfo(self.body, -1, physicsClientId=self.client)[0]]
        coms = [np.array(pos)]
        indices = [i for i in self.link_index.values() if i >= 0]
        states = pb.getLinkStates(self.body, indices, computeForwardKinematics=True, physicsClientId=self.client)
        for i, s in zip(indices, states):
            masses.append(pb.getDynamicsInfo(self.body, i, physicsClientId=self.client)[0])
            coms.append(np.array(s[0]))
        m = np.array(masses)
        return float(m.sum()), (m[:, None] * np.array(coms)).sum(axis=0) / m.sum()

    # -- control --------------------------------------------------------------------------------
    def command_positions(self, joints: np.ndarray, gains: PositionGains = PositionGains()) -> None:
        """Position targets [rad] for all actuated joints (``RobotModel.joint_names`` order)."""
        n = len(self._joints)
        pb.setJointMotorControlArray(
            self.body, self._joints, pb.POSITION_CONTROL,
            targetPositions=[float(x) for x in joints], targetVelocities=[0.0] * n,
            forces=list(self._effort * gains.effort_scale),
            positionGains=[gains.position] * n, velocityGains=[gains.velocity] * n,
            physicsClientId=self.client,
        )
