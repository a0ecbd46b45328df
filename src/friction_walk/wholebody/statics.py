"""Static joint torques of a stance and their analytic Jacobians (the f_cost of DESIGN.md section 4).

τ_static(q) = joint rows of  g(q) − Σ_c J_c(q)ᵀ λ_c, with λ_c the wrench (force; moment) at sole
frame c in its own axes and J_c the sole's LOCAL Jacobian. The λ_c are chosen so that the six base
rows vanish (the contacts hold the robot up): in single support that is 6 equations in 6 unknowns,
unique; in double support the weighted minimum norm ‖f‖² + ‖m‖²/ℓ² of the 12 unknowns.

The Jacobian needs dλ/dq, which follows from the base rows by the implicit-function theorem:
with B = [J_cb]ᵀ (6 × 6k) and D = ∂(g − Jᵀλ)/∂q at fixed λ (Pinocchio's static-torque
derivatives), B dλ = D_b in single support; in double support λ = W⁻¹Bᵀμ gives
dμ = (BW⁻¹Bᵀ)⁻¹(D_b − BW⁻¹K) and dλ = W⁻¹(K + Bᵀdμ), K = ∂(J_cb μ)/∂q the derivative of the sole
twists under the base twist μ (Pinocchio's frame velocity derivatives). Derivatives are with
respect to the tangent δ of q ⊕ δ (``pin.integrate``), as everywhere in the optimizer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from friction_walk.errors import FrictionWalkError
from friction_walk.model.robot import RobotModel

LOCAL = pin.ReferenceFrame.LOCAL


class StaticsError(FrictionWalkError):
    """A stance without contacts, or contacts that cannot hold the robot (singular)."""


@dataclass(frozen=True)
class StaticTorques:
    tau: np.ndarray  # (nv - 6,) [N·m] joint torques, RobotModel.joint_names order
    wrenches: np.ndarray  # (k, 6) [N, N·m] contact wrenches in the sole frames, sides in the order asked
    jacobian: np.ndarray | None  # (nv - 6, nv) dτ/dδ, None when not asked


class Statics:
    """Static torques for configurations of one robot (own Pinocchio data: safe to interleave)."""

    def __init__(self, robot: RobotModel, moment_length: float = 1.0) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = self.model.createData()
        self.frames = {s: robot.frame_id(f"{s}_sole") for s in ("l", "r")}
        self.w_inv = np.diag([1.0, 1.0, 1.0] + [moment_length ** 2] * 3)

    def compute(self, q: np.ndarray, sides: tuple[str, ...], derivatives: bool = True) -> StaticTorques:
        """τ_static at ``q`` with the feet ``sides`` ('l', 'r') in contact."""
        if not sides:
            raise StaticsError("static torques need at least one foot in contact")
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        jac = [pin.getFrameJacobian(m, d, self.frames[s], LOCAL) for s in sides]
        g = pin.computeGeneralizedGravity(m, d, q)
        b = np.hstack([j[:, :6].T for j in jac])  # 6 x 6k: base wrench of the contact wrenches
        try:
            if len(sides) == 1:
                lam = np.linalg.solve(b, g[:6])
                mu = None
            else:
                w_inv = np.kron(np.eye(len(sides)), self.w_inv)
                mu = np.linalg.solve(b @ w_inv @ b.T, g[:6])
                lam = w_inv @ b.T @ mu
        except np.linalg.LinAlgError as exc:
            raise StaticsError(f"contacts {sides} cannot balance gravity at this configuration") from exc
        jj = np.vstack([j[:, 6:] for j in jac])  # 6k x nj
        tau = g[6:] - jj.T @ lam
        wrenches = lam.reshape(len(sides), 6)
        if not derivatives:
            return StaticTorques(tau, wrenches, None)
        fext = pin.StdVec_Force()
        for _ in range(m.njoints):
            fext.append(pin.Force.Zero())
        for s, w in zip(sides, wrenches):
            frame = m.frames[self.frames[s]]
            fext[frame.parentJoint] = fext[frame.parentJoint] + frame.placement.act(pin.Force(w[:3], w[3:]))
        dd = pin.computeStaticTorqueDerivatives(m, d, q, fext)
        if mu is None:
            dlam = np.linalg.solve(b, dd[:6])
        else:
            v = np.zeros(m.nv)
            v[:6] = mu
            pin.computeForwardKinematicsDerivatives(m, d, q, v, np.zeros(m.nv))
            k = np.vstack([pin.getFrameVelocityDerivatives(m, d, self.frames[s], LOCAL)[0] for s in sides])
            dmu = np.linalg.solve(b @ w_inv @ b.T, dd[:6] - b @ w_inv @ k)
            dlam = w_inv @ (k + b.T @ dmu)
        return StaticTorques(tau, wrenches, dd[6:] - jj.T @ dlam)


def integrate(robot: RobotModel, q: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """q ⊕ δ on the configuration manifold (the free-flyer part by the SE(3) exponential)."""
    return pin.integrate(robot.model, q, delta)


def numeric_jacobian(fn, robot: RobotModel, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Central finite differences of ``fn(q)`` along each tangent direction (for tests)."""
    cols = []
    for i in range(robot.nv):
        e = np.zeros(robot.nv)
        e[i] = eps
        cols.append((np.asarray(fn(integrate(robot, q, e))) - np.asarray(fn(integrate(robot, q, -e)))) / (2 * eps))
    return np.stack(cols, axis=-1)
