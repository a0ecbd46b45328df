"""Where the head looks while the robot walks (issue 22): at the ground it is about to step on.

Why: the map ahead improves only where the camera looks, and a replan is only as good as the map
of the steps it plans. Standing, the head is pitched down to see 0.2–2 m straight ahead; on a
detour the feet go where that view has long passed. So during a walk the neck (yaw, pitch) points
the camera at the first stance still to come whose centre (the footstep's landing point and the
other sole's) lies at least ``lookahead_m`` from the pelvis: 0.8 m is about where the standing
view is centred, 3-5 steps on, where the next replans plan. When every stance to come is nearer
than that, they are all in the standing view: the neck goes back to the posture the walk started
with, so that it ends there (the next walk is planned from standing).

The neck follows its target through a critically damped second-order filter (time constant
``time_constant_s``) whose rate is capped at ``max_rate``: below the footstep planner's head-speed
check (ros/live_cloud.py, 0.2 rad/s), so the views taken while the head turns are not dropped as
smeared, and smooth, so the head's own motion costs the ZMP nothing worth counting. The gaze is
set before the ZMP stabilization, which accounts for it anyway.

The pointing itself is solved per sample on the robot's kinematics (BatchKinematics, the neck
joints only): a few fixed-point corrections of yaw and pitch by the target's angles off the
optical axis, the yaw step divided by the cosine of the camera's depression (a yaw turns a
downward-looking axis less).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from friction_walk.model.robot import RobotModel
from friction_walk.wholebody.kinematics import BatchKinematics
from friction_walk.wholebody.params import GazeParams

NECK_JOINTS = ("neck_yaw", "neck_pitch")
CAMERA_FRAME = "multisense/left_camera_optical_frame"


def landings(times: np.ndarray, contacts: list[tuple[str, ...]], soles: dict[str, np.ndarray]
             ) -> tuple[np.ndarray, np.ndarray]:
    """(times (m,), centres (m, 3)): each footstep's touch-down, from the dense motion's feet down
    per sample and the sole targets (a side that is down at a sample and was not at the one
    before), and the centre of the stance it makes (between the two soles)."""
    out_t, out_p = [], []
    for i in range(1, len(contacts)):
        for side in contacts[i]:
            if side not in contacts[i - 1]:
                out_t.append(float(times[i]))
                out_p.append(0.5 * (soles["l"][i, :3, 3] + soles["r"][i, :3, 3]))
    return np.array(out_t), np.array(out_p).reshape(-1, 3)


class Gaze:
    """Neck trajectories that keep the camera on the steps ahead (module docstring)."""

    def __init__(self, robot: RobotModel, params: GazeParams = GazeParams()) -> None:
        self.robot, self.params = robot, params
        self.kin = BatchKinematics(robot)
        m = robot.model
        self.q_index = np.array([robot.q_index(j) for j in NECK_JOINTS])
        neck = [m.getJointId(j) for j in NECK_JOINTS]
        self.joints = sorted(j for j in range(1, m.njoints) if any(n in m.supports[j] for n in neck))
        self.lower = np.array([m.lowerPositionLimit[i] for i in self.q_index])
        self.upper = np.array([m.upperPositionLimit[i] for i in self.q_index])

    def point_at(self, Q: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """(N, 2) neck (yaw, pitch) that put ``targets`` (N, 3) on the camera's optical axis, the rest
        of each configuration of ``Q`` (N, nq) as it is (clipped to the joint limits)."""
        Q = np.array(Q, dtype=float)
        angles = Q[:, self.q_index].copy()
        poses = self.kin.joint_poses(Q)
        for _ in range(self.params.iterations):
            Q[:, self.q_index] = angles
            poses = self.kin.joint_poses(Q, self.joints, poses)
            cam = self.kin.frame_poses(poses, CAMERA_FRAME)
            d = np.einsum("nji,nj->ni", cam[:, :3, :3], targets - cam[:, :3, 3])  # in the optical frame
            forward = np.maximum(d[:, 2], 1e-6)
            across, down = np.arctan2(d[:, 0], forward), np.arctan2(d[:, 1], forward)
            depression = np.cos(np.clip(np.arcsin(np.clip(-cam[:, 2, 2], -1.0, 1.0)), -1.35, 1.35))
            angles[:, 0] -= across / depression  # the target to the right (+x): turn right
            angles[:, 1] += down  # below the axis (+y): pitch further down
            angles = np.clip(angles, self.lower, self.upper)
        return angles

    def neck_trajectory(self, Q: np.ndarray, times: np.ndarray, contacts: list[tuple[str, ...]],
                        soles: dict[str, np.ndarray], start: np.ndarray | None = None,
                        hold_until: float = -np.inf) -> np.ndarray:
        """(N, 2) neck angles over the dense motion ``Q`` (sampled at ``times``, feet down per sample
        ``contacts``, sole targets ``soles``): the filtered gaze at the stances ahead (module
        docstring), from ``start`` (default ``Q[0]``'s neck), and back to it once every stance to
        come is nearer than ``lookahead_m``; held at ``start`` until ``hold_until`` (a replan: the
        samples before its seam are not executed). Without footsteps (a robot that stands), the
        neck holds ``start``."""
        p = self.params
        rest = Q[0, self.q_index] if start is None else np.asarray(start, dtype=float)
        when, where = landings(times, contacts, soles)
        n = len(Q)
        goal = np.tile(rest, (n, 1))
        if len(when):
            landed = np.searchsorted(when, times, side="right")  # footsteps down by each sample
            walking = (landed < len(when)) & (times >= hold_until)
            far = np.linalg.norm(where[None, :, :2] - Q[:, None, :2], axis=2) >= p.lookahead_m  # (N, m)
            far &= np.arange(len(when))[None, :] >= landed[:, None]  # still to come
            walking &= far.any(axis=1)  # else every stance to come is in the standing view
            if walking.any():
                goal[walking] = self.point_at(Q[walking], where[far[walking].argmax(axis=1)])
        return self._filtered(goal, rest, float(times[1] - times[0]) if n > 1 else 1.0)

    def _filtered(self, goal: np.ndarray, start: np.ndarray, dt: float) -> np.ndarray:
        return _damped_capped(np.ascontiguousarray(goal, dtype=float), np.asarray(start, dtype=float), float(dt),
                              1.0 / self.params.time_constant_s, float(self.params.max_rate))


@nb.njit(cache=True)
def _damped_capped(goal, start, dt, w, cap):
    """The critically damped second-order filter (natural frequency ``w``) of ``goal`` (N, k) from
    ``start`` at rest, its rate clipped to ±``cap``: one sample each step (the loop was 25 ms a
    plan in Python)."""
    out = np.empty_like(goal)
    angle = start.copy()
    rate = np.zeros(goal.shape[1])
    for i in range(goal.shape[0]):
        for j in range(goal.shape[1]):
            out[i, j] = angle[j]
            r = rate[j] + dt * (w * w * (goal[i, j] - angle[j]) - 2.0 * w * rate[j])
            rate[j] = min(max(r, -cap), cap)
            angle[j] += dt * rate[j]
    return out
