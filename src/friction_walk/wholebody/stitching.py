"""Joining a new whole-body trajectory onto the one the robot is executing (receding horizon,
issue 22), continuous in joint position and velocity at the seam.

Why a blend: a new plan starts from the posture at the seam at rest (the optimizer holds its
first waypoint, and its stabilizer anticipates from there), while the robot at the seam moves as
the old plan's stabilizer made it. Over the blend window the waist pose and the upper body go from
the old to the new as w goes from 0 to 1, w the quintic smoothstep (w, w', w'' are 0 at the start,
1, 0, 0 at the end), and the legs are solved for the soles at each blended waist pose: the old
trajectory's (a window inside the seam's double support) or, with ``soles_from="new"``, the new
one's (both agree at the seam; after it the feet do what the new plan says, so the window may run
on into its next step: what receding_horizon.join and halt use). Blending the leg angles instead
would pull the two soles apart (two chains closed through the floor), and the joint servos fought
that in PyBullet: the robot slid and fell. So position and velocity match the old trajectory at
the seam and the new one after the window, with the soles where a plan puts them.
"""

from __future__ import annotations

import numpy as np

from friction_walk.errors import FrictionWalkError
from friction_walk.sim.execution import JointTrajectory
from friction_walk.wholebody.kinematics import batch_leg_ik, quaternion_matrices

SIDES = ("l", "r")


class StitchError(FrictionWalkError):
    """Trajectories that cannot be joined (other joints, a seam outside the old one, soles apart)."""


def smoothstep(u: np.ndarray) -> np.ndarray:
    """The quintic 6u⁵ - 15u⁴ + 10u³ on [0, 1] (clipped): zero first and second derivatives at both ends."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return u * u * u * (u * (6.0 * u - 15.0) + 10.0)


def blend_configurations(q_old: np.ndarray, q_new: np.ndarray, w: np.ndarray, soles: dict[str, np.ndarray],
                         ik) -> np.ndarray:
    """(N, nq) configurations between ``q_old`` and ``q_new`` (N, nq) at weights ``w`` (N,): the
    base position and every joint but the legs' interpolated, the base orientation normalized
    along the shorter way, and the legs solved (``ik``, a LegIK) for ``soles`` ({'l', 'r'}: (N, 4, 4))."""
    w = np.asarray(w, dtype=float)[:, None]
    q = (1.0 - w) * q_old + w * q_new
    flip = np.sum(q_old[:, 3:7] * q_new[:, 3:7], axis=1)[:, None] < 0
    quat = (1.0 - w) * q_old[:, 3:7] + w * np.where(flip, -q_new[:, 3:7], q_new[:, 3:7])
    q[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    pelvis = np.zeros((len(q), 4, 4))
    pelvis[:, :3, :3] = quaternion_matrices(q[:, 3:7])
    pelvis[:, :3, 3] = q[:, :3]
    pelvis[:, 3, 3] = 1.0
    for s in SIDES:
        q[:, ik.robot.leg_q_indices(s)] = batch_leg_ik(ik.legs[s], pelvis, soles[s])
    return q


def stitch(executed: JointTrajectory, old, old_offset: float, new, seam: float, new_from: float, blend: float,
           ik, sole_tolerance: float = 0.01, blended: list | None = None, soles_from: str = "old") -> JointTrajectory:
    """``executed`` up to time ``seam``, then the whole body ``new`` (a WholeBodyResult) from its time
    ``new_from`` on (at ``seam`` on the executed clock), blended in over ``blend`` [s] from ``old``
    (the WholeBodyResult running at the seam, its time 0 at ``old_offset``); ``ik``: the robot's
    LegIK. Both must sample at the same rate; during the blend both must hold both soles on the
    same placements (within ``sole_tolerance`` [m]): the seam is a double support of both.

    ``old`` must be what was executed from the seam on (its ``q``: full configurations); a seam
    inside an earlier blend needs that blend's configurations in it (``Segment.executed_body``).
    ``blended``, if given, receives (the first sample index of ``new`` the blend covers, its
    (n, nq) configurations). ``soles_from="new"``: the legs are solved for the new trajectory's
    soles, and only at the seam must the two agree: a robot halting (receding_horizon.halt) keeps
    both soles down for a blend longer than the old trajectory's double support."""
    if tuple(new.trajectory.joint_names) != tuple(executed.joint_names):
        raise StitchError("the new trajectory moves other joints than the running one")
    if not 0.0 <= seam <= executed.duration:
        raise StitchError(f"seam at {seam:.3f} s lies outside the running trajectory (0 to {executed.duration:.3f} s)")
    if not 0.0 <= new_from < new.duration:
        raise StitchError(f"the new trajectory has no motion after {new_from:.3f} s (it lasts {new.duration:.3f} s)")
    if not blend >= 0.0:
        raise StitchError(f"blend must be >= 0 s, got {blend}")
    dt = float(new.times[1] - new.times[0])
    if abs(float(old.times[1] - old.times[0]) - dt) > 1e-9:
        raise StitchError("the old and new trajectories sample at different rates")
    i_new = int(round(new_from / dt))
    i_old = int(round((seam - old_offset) / dt))
    n_blend = min(int(round(blend / dt)), len(new.times) - 1 - i_new, len(old.times) - 1 - i_old)
    j = np.arange(n_blend + 1)
    q_old, q_new = old.q[i_old + j], new.q[i_new + j]
    if soles_from not in ("old", "new"):
        raise StitchError(f"soles_from must be 'old' or 'new', got {soles_from!r}")
    checked = j if soles_from == "old" else j[:1]
    soles = {s: (old.soles[s][i_old + j] if soles_from == "old" else new.soles[s][i_new + j]) for s in SIDES}
    apart = max(float(np.max(np.linalg.norm(old.soles[s][i_old + checked, :3, 3]
                                            - new.soles[s][i_new + checked, :3, 3], axis=1))) for s in SIDES)
    if apart > sole_tolerance:
        raise StitchError(f"the two trajectories put a sole {apart:.3f} m apart during the blend: the seam must be "
                          "a double support of both")
    q = blend_configurations(q_old, q_new, smoothstep(j / max(n_blend, 1)), soles, ik)
    if blended is not None:
        blended[:] = [i_new, q]
    keep = executed.times < seam - 1e-9
    after = new.trajectory.positions[i_new + n_blend + 1:]
    times = np.concatenate([executed.times[keep], seam + j * dt,
                            seam + (n_blend + 1 + np.arange(len(after))) * dt])
    return JointTrajectory(times, executed.joint_names, np.vstack([executed.positions[keep], q[:, 7:], after]))
