"""f_cost and f_RCOF of a dense trajectory (DESIGN.md section 4): what the oracle predicts.

f_cost = ∫ ‖τ_static(q(t))‖² dt (trapezoid rule over the samples). f_RCOF = max over samples and
contacts of the friction coefficient the contact wrench needs (``friction_demand``), with the
contact wrench of the full rigid-body dynamics (zmp.multibody_dynamics) split among the feet down by
the same rule as the static torques: all on the one foot in single support, the weighted minimum
norm in double support. Vectorized over the samples; tests check the static torques against
``Statics`` (Pinocchio).

Why the moment about the sole normal counts: a fast swing leg pushes the stance sole to spin (the
yaw reaction of the leg's acceleration, 60 N·m at 0.25 s phases and 0.2 m steps), and a sole slides
by spinning as surely as by sliding. Measured in PyBullet, a gait whose ‖f_t‖ / f_n is 0.31 slid
1 cm on a floor of μ 0.37, the sole turning 0.2 rad. The ellipsoidal limit surface of a flat sole
(Howe & Cutkosky 1996) holds the wrench while (‖f_t‖ / μ f_n)² + (m_z / μ f_n e)² ≤ 1, e = the
sole's torsional lever (``model.dimensions.sole_torsion_lever``: the corners' distance from the
centre where the weight rests on four corners, the mean point distance under uniform pressure); so
the least μ that holds it is sqrt(‖f_t‖² + (m_z / e)²) / f_n.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from friction_walk.sim.physics import GRAVITY
from friction_walk.wholebody.kinematics import BatchKinematics
from friction_walk.wholebody.zmp import Dynamics

SIDES = ("l", "r")


def _cross_matrices(p: np.ndarray) -> np.ndarray:
    z = np.zeros(p.shape[:-1])
    return np.stack([np.stack([z, -p[..., 2], p[..., 1]], -1), np.stack([p[..., 2], z, -p[..., 0]], -1),
                     np.stack([-p[..., 1], p[..., 0], z], -1)], -2)


def distribute_wrench(force: np.ndarray, moment: np.ndarray, soles: dict[str, np.ndarray],
                      contacts: list[tuple[str, ...]], moment_length: float = 1.0) -> dict[str, np.ndarray]:
    """Per side, (N, 6) wrench (force; moment about the sole origin) in sole axes; zero when not down.

    ``force``/``moment``: (N, 3) total contact wrench in the world, moment about the origin;
    ``soles``: per side (N, 4, 4) sole poses."""
    n = len(force)
    out = {s: np.zeros((n, 6)) for s in SIDES}
    w_inv = np.diag([1.0, 1.0, 1.0] + [moment_length ** 2] * 3)
    kinds = np.array([{("l",): 0, ("r",): 1, ("l", "r"): 2}[tuple(c)] for c in contacts])
    for k, side in ((0, "l"), (1, "r")):
        i = np.flatnonzero(kinds == k)
        rot, pos = soles[side][i, :3, :3], soles[side][i, :3, 3]
        f = np.einsum("nba,nb->na", rot, force[i])
        m = np.einsum("nba,nb->na", rot, moment[i] - np.cross(pos, force[i]))
        out[side][i] = np.hstack([f, m])
    i = np.flatnonzero(kinds == 2)
    if len(i):
        a = np.zeros((len(i), 6, 12))
        for c, side in enumerate(SIDES):
            rot, pos = soles[side][i, :3, :3], soles[side][i, :3, 3]
            a[:, :3, 6 * c:6 * c + 3] = rot
            a[:, 3:, 6 * c:6 * c + 3] = _cross_matrices(pos) @ rot
            a[:, 3:, 6 * c + 3:6 * c + 6] = rot
        wi = np.kron(np.eye(2), w_inv)
        aw = a @ wi
        mu = np.linalg.solve(aw @ a.transpose(0, 2, 1), np.hstack([force[i], moment[i]])[..., None])
        lam = (aw.transpose(0, 2, 1) @ mu)[..., 0]
        out["l"][i], out["r"][i] = lam[:, :6], lam[:, 6:]
    return out


def friction_demand(wrench: np.ndarray, torsion_lever: float) -> np.ndarray:
    """(N,) the least friction coefficient that holds each (N, 6) sole wrench (force; moment about
    the sole origin, in sole axes): sqrt(‖f_t‖² + (m_z / e)²) / f_n, e = ``torsion_lever`` [m]
    (0: the tangential force alone, ‖f_t‖ / f_n). inf where the sole would have to pull."""
    fn = wrench[:, 2]
    need = np.linalg.norm(wrench[:, :2], axis=1)
    if torsion_lever > 0:
        need = np.hypot(need, wrench[:, 5] / torsion_lever)
    return np.where(fn > 1e-6, need / np.maximum(fn, 1e-6), np.inf)


def static_torques(kin: BatchKinematics, poses: np.ndarray, soles: dict[str, np.ndarray],
                   contacts: list[tuple[str, ...]], moment_length: float = 1.0) -> np.ndarray:
    """(N, nv - 6) static joint torques [N·m]: gravity held by the contact wrenches of each sample."""
    m = kin.mass
    c = kin.link_coms(poses)
    weight = m.sum() * GRAVITY
    com = np.einsum("j,nja->na", m, c) / m.sum()
    force = np.tile([0.0, 0.0, weight], (len(poses), 1))
    wrench = distribute_wrench(force, np.cross(com, force), soles, contacts, moment_length)
    gvec = np.array([0.0, 0.0, -GRAVITY])
    mc = np.einsum("j,nja->nja", m, c)  # mass-weighted COMs
    sub_mc = np.einsum("kj,nja->nka", kin.subtree, mc)  # per joint: Σ over its subtree
    sub_m = kin.subtree @ m
    joints = range(2, kin.njoints)
    out = np.zeros((len(poses), kin.njoints - 2))
    contact_world = {}
    for s in SIDES:
        rot, pos = soles[s][:, :3, :3], soles[s][:, :3, 3]
        f = np.einsum("nab,nb->na", rot, wrench[s][:, :3])
        contact_world[s] = (pos, f, np.einsum("nab,nb->na", rot, wrench[s][:, 3:]))
    for col, j in enumerate(joints):
        axis = poses[:, j, :3, kin.axes[j]]
        origin = poses[:, j, :3, 3]
        moment = np.cross(sub_mc[:, j] - sub_m[j] * origin, gvec)
        for s in SIDES:
            if kin.subtree[j, kin.frame_joint[f"{s}_sole"]]:
                pos, f, mo = contact_world[s]
                moment += np.cross(pos - origin, f) + mo
        out[:, col] = -np.einsum("na,na->n", axis, moment)
    return out


@dataclass(frozen=True)
class TrajectoryCosts:
    f_cost: float  # ∫ ‖τ_static‖² dt [N²·m²·s]
    rcof: float  # max friction_demand over samples and contacts (inf if a foot down would pull)
    rcof_per_side: dict[str, float]
    torque_sq: np.ndarray  # (N,) ‖τ_static‖² [N²·m²]
    ratio: np.ndarray  # (N,) max friction_demand over the feet down at each sample (the oracle's windows)


def evaluate(kin: BatchKinematics, poses: np.ndarray, dynamics: Dynamics, soles: dict[str, np.ndarray],
             contacts: list[tuple[str, ...]], dt: float, moment_length: float = 1.0,
             torsion_lever: float = 0.0) -> TrajectoryCosts:
    """f_cost and f_RCOF of a dense motion (``poses`` from ``BatchKinematics.joint_poses``);
    ``torsion_lever`` as in ``friction_demand`` (the pipeline passes the robot's sole's)."""
    tau = static_torques(kin, poses, soles, contacts, moment_length)
    sq = np.einsum("na,na->n", tau, tau)
    f_cost = float(np.trapezoid(sq, dx=dt)) if len(sq) > 1 else 0.0
    wrench = distribute_wrench(dynamics.force, dynamics.moment, soles, contacts, moment_length)
    per_side, per_sample = {}, np.zeros(len(sq))
    for s in SIDES:
        down = np.array([s in c for c in contacts])
        if not down.any():
            per_side[s] = 0.0
            continue
        ratio = friction_demand(wrench[s][down], torsion_lever)
        per_side[s] = float(ratio.max())
        per_sample[down] = np.maximum(per_sample[down], ratio)
    return TrajectoryCosts(f_cost, max(per_side.values()), per_side, sq, per_sample)
