"""Pictures of the simulated robot for people to look at (not the robot's own camera)."""

from __future__ import annotations

import numpy as np

from friction_walk.sim.bullet import pb


def robot_snapshot(client: int, target: np.ndarray, width: int = 480, height: int = 640, distance: float = 2.6,
                   yaw: float = -60.0, pitch: float = -12.0) -> np.ndarray:
    """An RGB picture (uint8, height x width x 3) looking at ``target``'s xy, 0.75 m up, from the
    front-left (PyBullet's software renderer: works headless)."""
    look = [float(target[0]), float(target[1]), 0.75]
    view = pb.computeViewMatrixFromYawPitchRoll(look, distance, yaw, pitch, 0.0, 2, physicsClientId=client)
    proj = pb.computeProjectionMatrixFOV(40.0, width / height, 0.1, 10.0, physicsClientId=client)
    img = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, lightDirection=[1.0, 1.0, 2.0],
                            shadow=1, physicsClientId=client)
    return np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))[:, :, :3]
