"""trajopt's sequential convex optimization (Schulman et al., IJRR 2014, Algorithm 1).

The merit is cost + μ (Σ|h| + Σ max(0, g)), an ℓ1 exact penalty. Each outer loop convexifies at
the current point (Gauss-Newton for the squared terms, linearized hinges and constraints) and solves
a sparse QP inside a box trust region (PIQP's interior point by default, OSQP's ADMM on request:
``sqp.qp_solver``); a step is taken when the true merit improves by
at least ``improve_ratio`` of what the model predicted, and the box grows or shrinks accordingly.
When the model can no longer improve, constraints that are still violated get a larger μ, until
they hold (or μ reaches its bound).

Why PIQP: ADMM's iterations grow with the plan (OSQP: ~860 a QP for 25 stances, ~1300 for 51, each
on twice the variables), so the optimization grew ~3x for twice the stances; an interior point
method takes ~15 factorizations of the banded KKT system whatever the length, and solves each QP
to 1e-6 instead of 1e-3 (bench/bench_wholebody.py: 51 stances in ~1.9x the 25-stance time).

One change from trajopt, first made for OSQP's sake: each QP is first solved with the linearized
constraints hard (only the collision hinges have slacks), and in trajopt's ℓ1 slack form ("elastic
mode") only when that QP is infeasible in the trust region. Both give the same step whenever μ
exceeds the constraint multipliers (exactness of the ℓ1 penalty), but ADMM needs 5–20× more
iterations on the degenerate ℓ1 form; μ is kept above the hard QP's multipliers so the ℓ1 merit
still judges steps.
And one addition: a second-order correction after each step (``WholeBodyProblem.project``: zero
waist roll, legs by analytic IK onto their contact targets), without which the curvature of the
stance constraints makes μ Σ|h| reject every step longer than ~1e-2 and the trust region crawls.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import osqp
import piqp
import scipy.sparse as sp

from friction_walk.errors import FrictionWalkError
from friction_walk.wholebody.params import SQPParams
from friction_walk.wholebody.problem import Linearization, WholeBodyProblem


class SQPError(FrictionWalkError):
    """The QP solver failed in a way the trust region cannot recover from."""


@dataclass(frozen=True)
class SQPReport:
    """How the optimization went."""

    converged: bool  # constraints within tolerance when it stopped
    status: str  # why it stopped: converged (the model cannot improve), trust_region_collapsed, qp_failed,
    #              max_iterations[_feasible], penalty_limit
    iterations: int  # QP solves
    accepted: int  # steps taken
    penalty: float  # final μ
    cost: float  # final objective (weighted f_cost + smoothing + α f_collision)
    f_cost: float  # final Σ Δt ‖τ_static‖² [N²·m²·s]
    collision_cost: float  # Σ max(0, d_safe - d) [m]
    max_violation: float  # [m or rad]
    time_s: float
    osqp_iterations: int = 0  # QP solver iterations over all QPs (ADMM for osqp, interior point for piqp)
    elastic_qps: int = 0  # QPs solved in trajopt's ℓ1 form (the hard form was infeasible)
    history: tuple[tuple[float, ...], ...] = ()  # per QP: merit, model improvement, ratio, trust, solver iterations

    def summary(self) -> str:
        return (f"{self.status}: {self.iterations} QPs, {self.accepted} steps, cost {self.cost:.4g}, "
                f"max violation {self.max_violation:.2e}, {self.time_s:.2f} s")


@dataclass(frozen=True)
class SQPResult:
    Q: np.ndarray  # (T, nq) optimized waypoints
    linearization: Linearization
    report: SQPReport


class _QP:
    """One convexification as an OSQP problem; only the trust-region bounds change between solves.

    ``elastic=False``: the linearized constraints are hard and only the hinges have slacks;
    ``elastic=True``: trajopt's ℓ1 form, every constraint row with a slack of cost μ. Rows without
    Jacobian entries (constraints of fixed waypoints) are constants of the merit and left out.
    """

    def __init__(self, lin: Linearization, penalty: float, lower: np.ndarray, upper: np.ndarray,
                 params: SQPParams, elastic: bool, trust: float, **settings: object) -> None:
        n = lin.R.shape[1]
        keep_h = np.diff(lin.H.tocsr().indptr) > 0
        # an inequality or hinge row with g + ‖G_row‖₁ · trust < 0 cannot be reached by any step in the
        # box (the box only shrinks until the next convexification): leave it out (most velocity limits)
        reach_g = np.asarray(abs(lin.G).sum(axis=1)).ravel() * trust
        keep_g = (reach_g > 0) & (lin.g + reach_g >= 0)
        keep_a = lin.a + np.asarray(abs(lin.A).sum(axis=1)).ravel() * trust >= 0
        H, h, G, g = lin.H[keep_h], lin.h[keep_h], lin.G[keep_g], lin.g[keep_g]
        A_hinge, a_hinge = lin.A[keep_a], lin.a[keep_a]
        mh, mg, ma, mu = len(h), len(g), len(a_hinge), len(lin.u)
        self.n, self.mh, self.mg, self.lower, self.upper, self.elastic = n, mh, mg, lower, upper, elastic
        # slacks: hinges (cost α s), soft bounds (cost s²), and in elastic mode the constraints (cost μ s)
        ns = ma + mu + (mh + mg if elastic else 0)
        p = (2.0 * (lin.R.T @ lin.R) + params.proximal_weight * sp.eye(n)).tocoo()
        ps = np.zeros(ns)
        ps[ma:ma + mu] = 2.0
        P = _assemble((n + ns, n + ns), [(0, 0, p), (n, n, _identity(ns, ps))]).tocsc()
        inf = np.inf
        grad = 2.0 * (lin.R.T @ lin.r)
        # rows: hinges (A δ - s ≤ -a), soft bounds (U δ - s ≤ -u), then the constraints
        parts = [(0, 0, A_hinge), (0, n, _identity(ma, -1.0)), (ma, 0, lin.U), (ma, n + ma, _identity(mu, -1.0))]
        r0 = ma + mu
        if elastic:
            q = np.concatenate([grad, np.full(ma, lin.alpha), np.zeros(mu), np.full(mh + mg, penalty)])
            c0 = n + ma + mu
            parts += [(r0, 0, H), (r0, c0, _identity(mh, -1.0)), (r0 + mh, 0, H), (r0 + mh, c0, _identity(mh, 1.0)),
                      (r0 + 2 * mh, 0, G), (r0 + 2 * mh, c0 + mh, _identity(mg, -1.0))]
            lo = [np.full(ma + mu + mh, -inf), -h, np.full(mg, -inf)]
            hi = [-a_hinge, -lin.u, -h, np.full(mh, inf), -g]
            rows = r0 + 2 * mh + mg
        else:
            q = np.concatenate([grad, np.full(ma, lin.alpha), np.zeros(mu)])
            parts += [(r0, 0, H), (r0 + mh, 0, G)]
            lo = [np.full(ma + mu, -inf), -h, np.full(mg, -inf)]
            hi = [-a_hinge, -lin.u, -h, -g]
            rows = r0 + mh + mg
        self.constraint_rows = slice(ma + mu, ma + mu + mh + mg)
        C = _assemble((rows, n + ns), parts)
        lo, hi = np.concatenate(lo), np.concatenate(hi)
        self.slack_lower, self.slack_upper = np.zeros(ns), np.full(ns, inf)
        backend = _PiqpQP if params.qp_solver == "piqp" else _OsqpQP
        self.solver = backend(P, q, C, lo, hi, params, **settings)
        self.solver.setup(*self._bounds(trust))
        self.iterations = 0

    def _bounds(self, trust: float) -> tuple[np.ndarray, np.ndarray]:
        """The variables' bounds: the trust box within the joint limits, slacks ≥ 0."""
        lo = np.maximum(self.lower, -trust)
        hi = np.minimum(self.upper, trust)
        return np.concatenate([lo, self.slack_lower]), np.concatenate([hi, self.slack_upper])

    def solve(self, trust: float) -> tuple[np.ndarray | None, float]:
        """The step (None when the solver finds no solution) and the largest constraint multiplier."""
        lower, upper = self._bounds(trust)
        x, y, iterations = self.solver.solve(lower, upper)
        self.iterations += iterations
        self.last_iterations = iterations
        if x is None or not np.all(np.isfinite(x[:self.n])):
            return None, 0.0
        mult = 0.0 if self.elastic else float(np.abs(y[self.constraint_rows]).max(initial=0.0))
        return np.clip(x[:self.n], lower[:self.n], upper[:self.n]), mult


def _identity(m: int, value: float | np.ndarray) -> sp.coo_matrix:
    """An m × m diagonal of ``value`` (scalar or per row), zeros kept as entries (sp.diags drops
    them, which would change the QP's sparsity pattern, its factorization and the last digits of
    the answer)."""
    return sp.coo_matrix((np.broadcast_to(np.asarray(value, dtype=float), (m,)), (np.arange(m), np.arange(m))),
                         shape=(m, m))


def _assemble(shape: tuple[int, int], parts: list[tuple[int, int, sp.spmatrix]]) -> sp.csr_matrix:
    """The CSR matrix of ``shape`` made of sparse blocks placed at (row, column) offsets: one COO
    concatenation instead of scipy's block stacking (a QP was 7 nested hstack/vstack calls), in
    canonical form (sorted, no duplicates) as stacking gives it."""
    coo = [(r0, c0, b.tocoo()) for r0, c0, b in parts]
    out = sp.csr_matrix((np.concatenate([b.data for *_, b in coo] + [np.zeros(0)]),
                         (np.concatenate([b.row + r0 for r0, _, b in coo] + [np.zeros(0, int)]),
                          np.concatenate([b.col + c0 for _, c0, b in coo] + [np.zeros(0, int)]))), shape=shape)
    out.sum_duplicates()
    return out


class _PiqpQP:
    """min ½ zᵀPz + qᵀz s.t. lo ≤ C z ≤ hi (rows with lo = hi as equalities), bounds on z: PIQP."""

    def __init__(self, P, q, C, lo, hi, params: SQPParams, **settings: object) -> None:
        self.eq, self.ineq = np.flatnonzero(lo == hi), np.flatnonzero(lo != hi)
        self.m = len(lo)
        self.solver = piqp.SparseSolver()
        s = self.solver.settings
        s.verbose, s.eps_abs, s.eps_rel = False, params.piqp_eps, 0.1 * params.piqp_eps
        for k, v in settings.items():
            setattr(s, k, v)
        self._data = (sp.triu(P, format="csc"), np.asarray(q, dtype=float), sp.csc_matrix(C[self.eq]),
                      lo[self.eq].copy(), sp.csc_matrix(C[self.ineq]), lo[self.ineq].copy(), hi[self.ineq].copy())
        self._set_up = False

    def setup(self, lower: np.ndarray, upper: np.ndarray) -> None:
        self.solver.setup(*self._data, lower, upper)
        self._set_up = True

    def solve(self, lower: np.ndarray, upper: np.ndarray):
        """(z or None, multipliers of C's rows, iterations)."""
        if not self._set_up:
            self.setup(lower, upper)
        else:
            self.solver.update(x_l=lower, x_u=upper)
        status = self.solver.solve()
        r = self.solver.result
        y = np.zeros(self.m)
        y[self.eq] = r.y
        y[self.ineq] = np.asarray(r.z_u) - np.asarray(r.z_l)
        return (np.array(r.x) if status == piqp.PIQP_SOLVED else None), y, int(r.info.iter)


class _OsqpQP:
    """The same QP for OSQP: the bounds as identity rows under C."""

    def __init__(self, P, q, C, lo, hi, params: SQPParams, **settings: object) -> None:
        N = P.shape[0]
        self.m = len(lo)
        self.A = sp.vstack([C, sp.eye(N)], format="csc")
        self.P, self.q, self.lo, self.hi, self.params, self.settings = P, q, lo, hi, params, settings
        self.solver = None

    def setup(self, lower: np.ndarray, upper: np.ndarray) -> None:
        self.solver = osqp.OSQP()
        p = self.params
        self.solver.setup(self.P, self.q, self.A, np.concatenate([self.lo, lower]), np.concatenate([self.hi, upper]),
                          verbose=False, eps_abs=p.osqp_eps, eps_rel=p.osqp_eps, max_iter=p.osqp_max_iter,
                          polishing=True, warm_starting=True, **self.settings)

    def solve(self, lower: np.ndarray, upper: np.ndarray):
        self.solver.update(l=np.concatenate([self.lo, lower]), u=np.concatenate([self.hi, upper]))
        res = self.solver.solve(raise_error=False)
        ok = res.info.status_val in (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
        return (res.x if ok and res.x is not None else None), (res.y[:self.m] if ok else None), int(res.info.iter)


def solve_sqp(problem: WholeBodyProblem, Q0: np.ndarray, params: SQPParams) -> SQPResult:
    """Minimize the problem's ℓ1 merit from waypoints ``Q0``."""
    t0 = time.perf_counter()
    Q = np.array(Q0, dtype=float)
    lin = problem.linearize(Q)
    penalty, trust = params.initial_penalty, params.initial_trust
    iterations = accepted = osqp_iterations = elastic_qps = 0
    history = []
    status = "max_iterations"
    while True:  # penalty loop
        lower, upper = problem.bounds(Q)
        stop = None
        while stop is None and iterations < params.max_iterations:  # convexify
            qp = _QP(lin, penalty, lower, upper, params, False, trust)
            while iterations < params.max_iterations:  # trust region
                iterations += 1
                delta, mult = qp.solve(trust)
                if delta is None and not qp.elastic:  # linearized constraints infeasible in the box
                    osqp_iterations += qp.iterations
                    qp = _QP(lin, penalty, lower, upper, params, True, trust)
                    elastic_qps += 1
                    delta, mult = qp.solve(trust)
                if delta is None:
                    trust *= params.trust_shrink
                    if trust < params.min_trust:
                        stop = "qp_failed"
                        break
                    continue
                # a hard step descends the ℓ1 merit only if μ exceeds its multipliers
                penalty = max(penalty, params.multiplier_margin * mult)
                merit = lin.merit(penalty)
                approx = merit - lin.model_merit(delta, penalty)
                if approx < params.min_model_improve or approx < params.min_model_improve_frac * abs(merit):
                    stop = "converged"
                    break
                Q_new = problem.retract(Q, delta)
                if params.second_order_correction:
                    Q_new = problem.project(Q_new)
                lin_new = problem.linearize(Q_new)
                ratio = (merit - lin_new.merit(penalty)) / approx
                history.append((merit, approx, ratio, trust, qp.last_iterations))
                if ratio > params.improve_ratio:
                    Q, lin = Q_new, lin_new
                    accepted += 1
                    trust = min(trust * params.trust_expand, params.max_trust)
                    lower, upper = problem.bounds(Q)
                    break
                trust *= params.trust_shrink
                if trust < params.min_trust:
                    stop = "trust_region_collapsed"
                    break
            osqp_iterations += qp.iterations
        if lin.violation() <= params.constraint_tolerance:
            status = stop if stop is not None else "max_iterations_feasible"
            break
        if iterations >= params.max_iterations:
            break
        if penalty * params.penalty_scale > params.max_penalty:
            status = "penalty_limit"
            break
        penalty *= params.penalty_scale
        trust = max(trust, params.initial_trust)
    report = SQPReport(lin.violation() <= params.constraint_tolerance, status, iterations, accepted, penalty,
                       lin.cost, lin.f_cost, lin.collision_cost, lin.violation(), time.perf_counter() - t0,
                       osqp_iterations, elastic_qps, tuple(history))
    return SQPResult(Q, lin, report)
