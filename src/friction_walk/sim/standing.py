"""The robot standing on a flat floor under joint position control: the first physics check.

Holding the standing posture for a few seconds proves that the model's masses, inertias, contact
shapes and the position controller together make a physically stable robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from friction_walk.config import RobotConfig
from friction_walk.model.leg_ik import LegIK
from friction_walk.model.posture import standing_configuration
from friction_walk.model.robot import RobotModel
from friction_walk.sim.bullet import pb
from friction_walk.sim.bullet_robot import BulletRobot, PositionGains
from friction_walk.sim.physics import add_floor_plane, connect
from friction_walk.sim.snapshots import robot_snapshot


@dataclass(frozen=True)
class StandingReport:
    """What happened while standing: samples at ``times`` [s]."""

    times: np.ndarray
    pelvis_height: np.ndarray  # [m]
    com: np.ndarray  # (n, 3) [m]
    sole_xy: dict[str, np.ndarray]  # per side, (n, 2) [m]

    @property
    def pelvis_height_range(self) -> float:
        """Largest deviation of the pelvis height from its initial value [m]."""
        return float(np.max(np.abs(self.pelvis_height - self.pelvis_height[0])))

    @property
    def max_sole_drift(self) -> float:
        """Largest horizontal displacement of either sole from its start [m]."""
        return float(max(np.max(np.linalg.norm(xy - xy[0], axis=1)) for xy in self.sole_xy.values()))


class StandingSimulation:
    """A PyBullet client holding the robot on a floor plane in its standing posture."""

    def __init__(self, config: RobotConfig, robot: RobotModel | None = None) -> None:
        self.config = config
        self.robot = robot or RobotModel()
        self.q0 = standing_configuration(LegIK(self.robot), config.standing)
        self.client = connect(config.simulation)
        self.floor = add_floor_plane(self.client, config.simulation.floor_friction)
        self.body = BulletRobot(self.client, self.robot, self.q0)
        sim = config.simulation
        self.gains = PositionGains(position=sim.position_gain, velocity=sim.velocity_gain)

    def run(self, duration: float, sample_every: int = 10) -> StandingReport:
        """Hold the standing posture for ``duration`` [s]."""
        steps = int(round(duration / self.config.simulation.time_step))
        self.body.command_positions(self.q0[7:], self.gains)
        times, heights, coms, soles = [], [], [], {"l_sole": [], "r_sole": []}
        for k in range(steps + 1):
            if k % sample_every == 0:
                poses = self.body.link_poses()
                times.append(k * self.config.simulation.time_step)
                heights.append(poses["base_link"][2, 3])
                coms.append(self.body.mass_and_com()[1])
                for name, trace in soles.items():
                    trace.append(poses[name][:2, 3])
            if k < steps:
                pb.stepSimulation(physicsClientId=self.client)
        return StandingReport(np.array(times), np.array(heights), np.array(coms),
                              {n[0]: np.array(v) for n, v in soles.items()})

    def snapshot(self, width: int = 480, height: int = 640) -> np.ndarray:
        """An RGB picture (uint8, height x width x 3) of the robot from the front-left."""
        return robot_snapshot(self.client, self.body.base_pose()[:3, 3], width, height)

    def close(self) -> None:
        if pb.isConnected(self.client):
            pb.disconnect(self.client)
