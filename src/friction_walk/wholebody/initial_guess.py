"""A kinematically sensible starting point for the SQP: every waypoint by analytic leg IK.

Per waypoint: the feet in contact at their placements; a swing foot lifted above its old
placement at the start of single support and above its new one at midstance;
the pelvis level at the standing height, with the feet's mean yaw, and moved horizontally until
the COM is over the centre of the waypoint's support polygon; the upper body as in the start
posture. Every guess satisfies the stance, roll, COM and joint-limit constraints up to the
COM iteration, so the SQP starts close to feasible.
"""

from __future__ import annotations

import numpy as np

from friction_walk.errors import FrictionWalkError
from friction_walk.model.leg_ik import LegIK, LegIKError
from friction_walk.model.posture import planar_pose
from friction_walk.model.robot import RobotModel
from friction_walk.wholebody.params import InitialGuessParams
from friction_walk.wholebody.schedule import Schedule


class InitialGuessError(FrictionWalkError):
    """A waypoint whose feet cannot be reached from any sensible pelvis pose."""


def _yaw(pose: np.ndarray) -> float:
    return float(np.arctan2(pose[1, 0], pose[0, 0]))


def _mean_yaw(yaws: list[float]) -> float:
    return float(np.arctan2(np.mean(np.sin(yaws)), np.mean(np.cos(yaws))))


def swing_targets(schedule: Schedule, params: InitialGuessParams) -> list[dict[str, np.ndarray]]:
    """Per waypoint, the 4x4 pose of each foot in the air: above the placement it hovers over,
    ``lift_height`` at the start of single support, ``swing_height`` at midstance."""
    wps = schedule.waypoints
    out: list[dict[str, np.ndarray]] = []
    for t, wp in enumerate(wps):
        first = t == 0 or wps[t - 1].stance != wp.stance
        feet = {}
        for side, ref in wp.swing.items():
            pose = ref.copy()
            pose[2, 3] += params.lift_height if first else params.swing_height
            feet[side] = pose
        out.append(feet)
    return out


def initial_guess(robot: RobotModel, ik: LegIK, schedule: Schedule, q_start: np.ndarray, pelvis_height: float,
                  params: InitialGuessParams, fix_first: bool = True) -> np.ndarray:
    """(T, nq) waypoints; the first is ``q_start`` itself when ``fix_first``."""
    swings = swing_targets(schedule, params)
    out = []
    for t, wp in enumerate(schedule.waypoints):
        if t == 0 and fix_first:
            out.append(np.array(q_start, dtype=float))
            continue
        soles = {**wp.contacts, **swings[t]}
        yaw = _mean_yaw([_yaw(p) for p in soles.values()])
        target = wp.polygon.centroid
        error: LegIKError | None = None
        for drop in params.height_drops:  # long steps: lower the pelvis until the legs reach
            z = pelvis_height - drop
            xy = target.copy()
            try:
                for _ in range(max(1, params.com_iterations)):
                    q = ik.solve(planar_pose(xy[0], xy[1], yaw, z), soles, q_start)
                    xy += target - robot.com(q)[:2]
                q = ik.solve(planar_pose(xy[0], xy[1], yaw, z), soles, q_start)
                break
            except LegIKError as exc:
                error = exc
        else:
            raise InitialGuessError(f"waypoint {t} (stance {wp.stance}): {error}; the stance is too wide for "
                                    f"pelvis heights down to {pelvis_height - max(params.height_drops):.2f} m")
        out.append(q)
    return np.stack(out)
