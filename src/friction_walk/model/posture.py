"""Whole-body postures built from foot placements with the analytic leg IK."""

from __future__ import annotations

import numpy as np

from friction_walk.config import StandingConfig
from friction_walk.model.leg_ik import LegIK
from friction_walk.model.robot import pose_matrix


def planar_pose(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    """4x4 pose at (x, y, z) rotated by ``yaw`` [rad] about the world z axis."""
    c, s = np.cos(yaw), np.sin(yaw)
    return pose_matrix(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([x, y, z]))


def standing_configuration(ik: LegIK, config: StandingConfig, left: tuple[float, float, float] | None = None,
                           right: tuple[float, float, float] | None = None) -> np.ndarray:
    """Double-support posture: soles flat on z = 0 at ``left``/``right`` = (x, y, yaw), pelvis
    centred above them at ``config.pelvis_height`` with their mean yaw, upper body from
    ``config.joints``. Default feet: side by side at ±``config.feet_y``."""
    left = left if left is not None else (0.0, config.feet_y, 0.0)
    right = right if right is not None else (0.0, -config.feet_y, 0.0)
    yaw = float(np.arctan2(np.sin(left[2]) + np.sin(right[2]), np.cos(left[2]) + np.cos(right[2])))
    pelvis = planar_pose((left[0] + right[0]) / 2.0, (left[1] + right[1]) / 2.0, yaw, config.pelvis_height)
    q = ik.robot.configuration(pelvis, dict(config.joints))
    return ik.solve(pelvis, {"l": planar_pose(*left), "r": planar_pose(*right)}, q)
