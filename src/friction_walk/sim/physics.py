"""A headless PyBullet physics client with this project's settings."""

from __future__ import annotations

from friction_walk.config import SimulationConfig
from friction_walk.sim.bullet import pb

GRAVITY = 9.81  # [m/s²]


def connect(config: SimulationConfig) -> int:
    """A new DIRECT (no GUI) PyBullet client: gravity, fixed time step, solver iterations."""
    client = pb.connect(pb.DIRECT)
    pb.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=client)
    pb.setPhysicsEngineParameter(fixedTimeStep=config.time_step, numSolverIterations=config.solver_iterations,
                                 physicsClientId=client)
    return client


def add_floor_plane(client: int, friction: float) -> int:
    """An infinite static plane z = 0 with the given lateral friction coefficient."""
    shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=client)
    body = pb.createMultiBody(0.0, shape, physicsClientId=client)
    pb.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=client)
    return body
