"""Static joint torques of a stance: gravity balanced by the contact wrenches (DESIGN.md section 4).

The floating base rows of g(q) = Σ_c J_cᵀ w_c + [0; τ] fix the contact wrenches w: uniquely with
one contact (6 equations, 6 unknowns), with the minimum-norm solution with two (6 equations, 12
unknowns). The joint rows then give τ_static, whose squared norm times time is f_cost.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from friction_walk.model.robot import RobotModel


def static_torques(robot: RobotModel, q: np.ndarray, contacts: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """(τ_static over the actuated joints [N·m], stacked contact wrenches [N, N·m]) at ``q``.

    ``contacts``: frame names of the soles in contact (e.g. ['l_sole', 'r_sole']). Wrenches are
    expressed at each sole frame origin in world-aligned axes (force; torque).
    """
    g = pin.computeGeneralizedGravity(robot.model, robot.data, q)
    jac = np.vstack([robot.frame_jacobian(q, c) for c in contacts])  # (6k, nv)
    w = np.linalg.lstsq(jac[:, :6].T, g[:6], rcond=None)[0]  # min-norm for 2 contacts
    tau = g[6:] - jac[:, 6:].T @ w
    return tau, w
