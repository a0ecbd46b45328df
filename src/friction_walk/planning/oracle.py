"""Oracles: what a transition between two stances will cost, and how it must be timed, given the
friction at its contacts (paper eq. 2-3).

An oracle answers c(s, s') = min over p of f̂_cost(s, s', p) subject to f̂_RCOF(s, s', p) ≤ Q at
every contact, with its argmin p = (Δt, Δt'), or "infeasible" (the paper's infinite cost).

``PhysicalModelOracle`` is the first oracle, an explicit physical model; the default is now the
paper's tables filled by the whole-body pipeline (planning/oracle_tables.py), through the same
interface, and this model stays selectable (``oracle.kind: physical`` in config/planner.yaml):

- **RCOF**: the centre of mass moves between the stances' COM targets (the midpoint of the feet in
  double support, the stance sole in single support) along the optimizer's two cubic Hermite
  segments (zero velocity at the waypoints), each covering half the distance d. A cubic with zero
  end velocities covering d/2 in τ peaks at acceleration 3d/τ². In the linear inverted pendulum the
  contact forces are then m·a horizontally and m·g vertically, so RCOF ≈ r₀ + a/g, with r₀ the
  ratio a stance needs at rest (``rcof_floor``).
- **cost**: f_cost = ∫‖τ_static‖² dt with τ_static at the stance's nominal posture (pelvis above the
  COM target, legs by analytic IK): ‖τ_static(s)‖²·(Δt + Δt'). Slower steps cost more, as the paper
  says; faster ones need more friction. The cheapest feasible timing is the fastest one whose RCOF
  fits under the friction quantile.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import dataclass
from typing import Protocol

import numba as nb
import numpy as np

from friction_walk.config import StandingConfig
from friction_walk.model.leg_ik import LegIK
from friction_walk.model.posture import planar_pose
from friction_walk.model.robot import RobotModel
from friction_walk.model.statics import static_torques
from friction_walk.sim.physics import GRAVITY
from friction_walk.wholebody.kinematics import batch_leg_ik

Pose2 = tuple[float, float, float]  # x [m], y [m], yaw [rad] of a sole


@dataclass(frozen=True)
class TransitionCost:
    cost: float  # f̂_cost [N²·m²·s]
    timing: tuple[float, float]  # p = (Δt, Δt') [s]
    rcof: float  # f̂_RCOF at that timing


class Oracle(Protocol):
    """The interface the footstep planner uses (the oracle tables implement it too)."""

    def transition(self, left: Pose2 | None, right: Pose2 | None, next_left: Pose2 | None, next_right: Pose2 | None,
                   friction: float) -> TransitionCost | None:
        """Cheapest timing of stance (left, right) -> (next_left, next_right) with RCOF ≤ ``friction``."""

    def lift_costs(self, left: Pose2, right: Pose2, friction: float) -> tuple[float, float]:
        """``transition`` costs of double support (left, right) to standing on the left sole and to
        standing on the right sole (inf = infeasible): the search asks both for each double support."""

    def placement_costs(self, stance: Pose2, stance_side: str, new: np.ndarray, friction: np.ndarray) -> np.ndarray:
        """Vectorized single support -> double support: the cost of putting the other sole at each
        row (x, y, yaw) of ``new`` with friction ``friction`` (min over both soles); inf = infeasible."""

    def step_costs(self, stance: Pose2, stance_side: str, new: np.ndarray,
                   friction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``placement_costs``, and for each row the ``lift_costs`` entry of the double support it
        makes for standing on the new sole (the stance sole lifted next): one step in two arrays."""

    def min_step_costs(self, reach: "ReachRegion") -> tuple[float, float]:
        """Lower bounds of the cost of lifting a foot (double -> single support) and of placing it
        (single -> double support), over all stances of the reach region: the heuristic's constants."""

    def friction_floor(self) -> float:
        """No transition is feasible at a friction quantile ≤ this: the planner's test for a stance
        that cannot be stood on, and the bound of its no-plan proof (which must never reject a
        transition the oracle would accept)."""


@dataclass(frozen=True)
class ReachRegion:
    """Where the swing sole may go relative to the stance sole (left relative to right; mirrored)."""

    x: tuple[float, float]  # [m]
    y: tuple[float, float]  # [m]
    yaw: tuple[float, float]  # [rad]


@dataclass(frozen=True)
class PhysicalModelParams:
    timings: tuple[float, ...] = (0.3, 0.4, 0.5, 0.6, 0.8, 1.0)  # [s] candidate Δt and Δt'
    rcof_floor: float = 0.05  # RCOF of a stance at rest
    swing_lift: float = 0.05  # [m] swing sole above the floor in the nominal single-support posture


def _com_target(left: Pose2 | None, right: Pose2 | None) -> tuple[float, float]:
    """Where the COM rests in a stance: the midpoint of the soles, or the one sole."""
    if left is not None and right is not None:
        return (left[0] + right[0]) / 2.0, (left[1] + right[1]) / 2.0
    f = left if left is not None else right
    return f[0], f[1]


class PhysicalModelOracle:
    """The LIPM + nominal-posture statics model described in the module docstring."""

    def __init__(self, robot: RobotModel, standing: StandingConfig, params: PhysicalModelParams = PhysicalModelParams()) -> None:
        self.robot, self.standing, self.params = robot, standing, params
        self.ik = LegIK(robot)
        self.q_upper = robot.configuration(np.eye(4), dict(standing.joints))
        ts = params.timings
        pairs = sorted(((a, b) for a in ts for b in ts), key=lambda p: (p[0] + p[1], abs(p[0] - p[1])))
        self._timings = np.array(pairs)  # cheapest first: the cost grows with Δt + Δt'
        self._accel_factor = np.maximum(3.0 / self._timings[:, 0] ** 2, 3.0 / self._timings[:, 1] ** 2)
        self._timing_sum_array = self._timings.sum(axis=1)
        # the first timing (cheapest first) with factor ≤ need is the first whose running minimum of
        # the factors is ≤ need; that minimum never increases, so a bisection finds it
        self._neg_min_array = -np.minimum.accumulate(self._accel_factor)
        # Python lists of the same for the scalar paths (list indexing is ~10x numpy scalar indexing)
        self._accel_list = self._accel_factor.tolist()
        self._timing_list = [tuple(float(t) for t in p) for p in self._timings]
        self._timing_sums = self._timing_sum_array.tolist()
        self._neg_running_min = self._neg_min_array.tolist()
        self._ss_cache: dict[str, float] = {}
        self._ds_cache: dict[tuple[float, float, float], float] = {}
        # the same values on a dense grid of cm / 0.01 rad indices for vectorized lookups (NaN = not
        # computed yet), over the relative poses a double support can have (keys outside: the dict)
        self._ds_lo = np.array(_DS_TABLE_LO)
        self._ds_table = np.full(tuple(np.array(_DS_TABLE_HI) - self._ds_lo + 1), np.nan)
        self._last_stance: tuple = (None, None, 0.0)  # (left, right, ‖τ‖²): a stance's two lifts ask in a row

    # -- nominal postures -----------------------------------------------------------------------
    def _torque_sq_double(self, rel: tuple[float, float, float]) -> float:
        """‖τ_static‖² of double support with the right sole at ``rel`` (x, y, yaw) in the left sole frame."""
        key = (round(rel[0], 2), round(rel[1], 2), round(rel[2], 2))  # 1 cm / 0.01 rad: smooth in between
        if key not in self._ds_cache:
            self._ds_cache[key] = self._double(*key)
        return self._ds_cache[key]

    def _torque_sq_double_many(self, rel_x: np.ndarray, rel_y: np.ndarray, rel_yaw: np.ndarray) -> np.ndarray:
        """``_torque_sq_double`` of many relative poses at once, on the same 1 cm / 0.01 rad keys (the
        rounding of ``round(v, 2)``, as an integer index) and the same cached values."""
        rel = np.column_stack([rel_x, rel_y, rel_yaw])
        scaled = rel * 100.0
        steps = np.rint(scaled)
        # np.rint rounds the product's ties to even; round(v, 2) rounds v's exact decimal value, which
        # differs only next to a tie (-0.225 is -0.2250000000000000056: round gives -0.23, rint -0.22)
        for i, j in zip(*np.nonzero(np.abs(np.abs(scaled - np.floor(scaled)) - 0.5) < 1e-9)):
            steps[i, j] = round(round(float(rel[i, j]), 2) * 100.0)
        idx = steps.astype(np.int64) - self._ds_lo
        inside = np.all((idx >= 0) & (idx < np.array(self._ds_table.shape)), axis=1)
        out = np.empty(len(idx))
        flat = np.ravel_multi_index(idx[inside].T, self._ds_table.shape) if inside.any() else np.zeros(0, np.int64)
        table = self._ds_table.reshape(-1)
        vals = table[flat]
        missing = np.unique(flat[np.isnan(vals)])
        keys = [tuple(v / 100.0 for v in (np.array(np.unravel_index(f, self._ds_table.shape)) + self._ds_lo).tolist())
                for f in missing.tolist()]
        new = [k for k in keys if k not in self._ds_cache]
        if new:  # first use of these keys: the nominal postures' IK and statics, all at once
            for k, v in zip(new, self._double_many(*np.array(new).T).tolist()):
                self._ds_cache[k] = v
        for f, key in zip(missing.tolist(), keys):
            table[f] = self._ds_cache[key]
        out[inside] = table[flat] if len(missing) else vals
        for i in np.flatnonzero(~inside).tolist():
            out[i] = self._torque_sq_double((float(rel_x[i]), float(rel_y[i]), float(rel_yaw[i])))
        return out

    def _double(self, dx: float, dy: float, dyaw: float) -> float:
        return float(self._double_many(np.array([dx]), np.array([dy]), np.array([dyaw]))[0])

    def _double_many(self, dx: np.ndarray, dy: np.ndarray, dyaw: np.ndarray) -> np.ndarray:
        """‖τ_static‖² of the nominal double supports with the right sole at (dx, dy, dyaw) in the
        left sole frame (inf where a leg cannot reach). The legs' IK runs vectorized over all poses
        (wholebody.kinematics.batch_leg_ik), the statics per pose: a cold oracle spent most of its
        first plans in the scalar IK."""
        poses = list(zip(*(np.atleast_1d(np.asarray(v, dtype=np.float64)).tolist() for v in (dx, dy, dyaw))))
        pelvis = np.stack([planar_pose(x / 2.0, y / 2.0, a / 2.0, self.standing.pelvis_height) for x, y, a in poses])
        soles = {"l": np.repeat(planar_pose(0.0, 0.0, 0.0)[None], len(poses), axis=0),
                 "r": np.stack([planar_pose(x, y, a) for x, y, a in poses])}
        legs, reachable = {}, np.ones(len(poses), bool)
        for side in ("l", "r"):
            legs[side], ok = batch_leg_ik(self.ik.legs[side], pelvis, soles[side], strict=False)
            reachable &= ok
        out = np.full(len(poses), math.inf)
        for i in np.flatnonzero(reachable).tolist():
            q = self.ik.configuration(pelvis[i], {side: legs[side][i] for side in ("l", "r")}, self.q_upper)
            tau, _ = static_torques(self.robot, q, ["l_sole", "r_sole"])
            out[i] = float(tau @ tau)
        return out

    def _torque_sq_single(self, side: str) -> float:
        """‖τ_static‖² standing on one sole, the COM moved above it, the other sole lifted."""
        if side not in self._ss_cache:
            other = "r" if side == "l" else "l"
            y_other = -2.0 * self.standing.feet_y if side == "l" else 2.0 * self.standing.feet_y
            pelvis_xy = np.array([0.0, y_other / 2.0])
            for _ in range(4):  # move the pelvis until the COM is above the stance sole
                pelvis = planar_pose(pelvis_xy[0], pelvis_xy[1], 0.0, self.standing.pelvis_height)
                q = self.ik.solve(pelvis, {side: planar_pose(0.0, 0.0, 0.0),
                                           other: planar_pose(0.0, y_other, 0.0, self.params.swing_lift)}, self.q_upper)
                pelvis_xy = pelvis_xy - self.robot.com(q)[:2]
            tau, _ = static_torques(self.robot, q, [f"{side}_sole"])
            self._ss_cache[side] = float(tau @ tau)
        return self._ss_cache[side]

    def stance_torque_sq(self, left: Pose2 | None, right: Pose2 | None) -> float:
        if left is not None and right is not None:
            last = self._last_stance
            if left == last[0] and right == last[1]:
                return last[2]
            c, s = math.cos(left[2]), math.sin(left[2])
            dx, dy = right[0] - left[0], right[1] - left[1]
            rel = (c * dx + s * dy, -s * dx + c * dy, _wrap(right[2] - left[2]))
            tau_sq = self._torque_sq_double(rel)
            self._last_stance = (left, right, tau_sq)
            return tau_sq
        return self._torque_sq_single("l" if left is not None else "r")

    # -- the oracle -----------------------------------------------------------------------------
    def transition(self, left, right, next_left, next_right, friction: float) -> TransitionCost | None:
        floor = self.params.rcof_floor
        if not friction > floor:
            return None
        (ax, ay), (bx, by) = _com_target(left, right), _com_target(next_left, next_right)
        need = (friction - floor) * GRAVITY / max(math.hypot(bx - ax, by - ay), 1e-12)  # max accel factor
        for i, factor in enumerate(self._accel_list):  # cheapest timing first
            if factor <= need:
                tau_sq = self.stance_torque_sq(left, right)
                if not math.isfinite(tau_sq):
                    return None
                dt = self._timing_list[i]
                return TransitionCost(tau_sq * (dt[0] + dt[1]), dt, floor + factor / need * (friction - floor))
        return None

    def lift_costs(self, left: Pose2, right: Pose2, friction: float) -> tuple[float, float]:
        """Both lifts of ``transition`` at once, the same arithmetic without its result objects."""
        floor = self.params.rcof_floor
        if not friction > floor:
            return math.inf, math.inf
        ax, ay = (left[0] + right[0]) / 2.0, (left[1] + right[1]) / 2.0
        neg_min, n = self._neg_running_min, len(self._neg_running_min)
        costs, tau_sq = [], None
        for foot in (left, right):
            d = math.hypot(foot[0] - ax, foot[1] - ay)
            need = (friction - floor) * GRAVITY / (d if d > 1e-12 else 1e-12)
            i = bisect_left(neg_min, -need)  # the cheapest timing with factor ≤ need
            if i == n:
                costs.append(math.inf)
                continue
            if tau_sq is None:
                tau_sq = self.stance_torque_sq(left, right)
            costs.append(tau_sq * self._timing_sums[i] if math.isfinite(tau_sq) else math.inf)
        return costs[0], costs[1]

    def placement_costs(self, stance: Pose2, stance_side: str, new: np.ndarray, friction: np.ndarray) -> np.ndarray:
        # single support's COM target is the stance sole, the next double support's the midpoint
        d = 0.5 * np.hypot(new[:, 0] - stance[0], new[:, 1] - stance[1])
        feasible = self.params.rcof_floor + self._accel_factor[:, None] * d[None, :] / GRAVITY  # (timings, N)
        ok = feasible <= friction[None, :]
        first = np.argmax(ok, axis=0)
        total = self._timing_sum_array[first]
        cost = self._torque_sq_single(stance_side) * total
        cost[~ok.any(axis=0) | ~(friction > self.params.rcof_floor)] = np.inf
        return cost

    def step_costs(self, stance: Pose2, stance_side: str, new: np.ndarray,
                   friction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        sx, sy, syaw = (float(v) for v in stance)
        new = np.ascontiguousarray(new, dtype=np.float64)
        friction = np.ascontiguousarray(friction, dtype=np.float64)
        place, lift, timing, rel, unresolved = _step_kernel(
            sx, sy, syaw, math.cos(syaw), math.sin(syaw), stance_side == "l", new[:, 0], new[:, 1], new[:, 2],
            friction, self.params.rcof_floor, GRAVITY, self._accel_factor, self._timing_sum_array,
            self._neg_min_array, self._torque_sq_single(stance_side), self._ds_table, self._ds_lo)
        rows = np.flatnonzero(unresolved)  # a key on a rounding tie, not in the table yet, or beyond it
        if rows.size:
            tau_sq = self._torque_sq_double_many(rel[rows, 0], rel[rows, 1], rel[rows, 2])
            lift[rows] = np.where(np.isfinite(tau_sq), tau_sq * self._timing_sum_array[timing[rows]], math.inf)
        return place, lift

    def friction_floor(self) -> float:
        return self.params.rcof_floor  # every transition asks for friction > rcof_floor

    def min_step_costs(self, reach: ReachRegion) -> tuple[float, float]:
        """(cheapest lift, cheapest placement) at the fastest timing.

        The cheapest double support is searched on a 2 cm grid of the reach region and scaled by
        0.9 to stay below the continuous minimum between grid points (the heuristic must stay
        admissible).
        """
        fastest = float(self._timings[0].sum())
        single = min(self._torque_sq_single("l"), self._torque_sq_single("r"))
        xs = np.arange(reach.x[0], reach.x[1] + 1e-9, 0.02)
        ys = np.arange(reach.y[0], reach.y[1] + 1e-9, 0.02)
        yaws = np.linspace(reach.yaw[0], reach.yaw[1], 5)
        grid = np.array([(x, -y, a) for x in xs for y in ys for a in yaws])
        double = float(self._double_many(grid[:, 0], grid[:, 1], grid[:, 2]).min())
        return 0.9 * double * fastest, single * fastest


def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@nb.njit(cache=True)
def _step_kernel(sx, sy, syaw, cs, ss, stance_left, nx, ny, nyaw, friction, floor, gravity, accel, tsum, neg_min,
                 single_tau_sq, table, lo):
    """``placement_costs`` and the lift of ``lift_costs`` per row, in one compiled loop with the same
    float operations in the same order (numpy's and Python's versions are the reference: tested
    bit for bit). The lift's double-support torque comes from ``table``; a row whose key is on a
    rounding tie, not in the table yet, or beyond it is left ``unresolved`` for Python, with its
    timing index and its relative pose (the right sole in the left sole's frame)."""
    n, n_t = len(nx), len(accel)
    place = np.full(n, np.inf)
    lift = np.full(n, np.inf)
    timing = np.zeros(n, np.int64)
    rel_out = np.zeros((n, 3))
    unresolved = np.zeros(n, np.bool_)
    two_pi = 2.0 * math.pi
    for r in range(n):
        fr = friction[r]
        if not fr > floor:
            continue
        d_place = 0.5 * np.hypot(nx[r] - sx, ny[r] - sy)
        for t in range(n_t):
            if floor + accel[t] * d_place / gravity <= fr:
                place[r] = single_tau_sq * tsum[t]
                break
        if place[r] == np.inf:
            continue
        if stance_left:
            c, s = cs, ss
            dx, dy, dyaw = nx[r] - sx, ny[r] - sy, nyaw[r] - syaw
            ax, ay = (sx + nx[r]) / 2.0, (sy + ny[r]) / 2.0
        else:
            c, s = math.cos(nyaw[r]), math.sin(nyaw[r])
            dx, dy, dyaw = sx - nx[r], sy - ny[r], syaw - nyaw[r]
            ax, ay = (nx[r] + sx) / 2.0, (ny[r] + sy) / 2.0
        d = np.hypot(nx[r] - ax, ny[r] - ay)
        need = (fr - floor) * gravity / max(d, 1e-12)
        i = 0
        while i < n_t and neg_min[i] < -need:  # bisect_left
            i += 1
        if i == n_t:
            continue
        timing[r] = i
        rel = (c * dx + s * dy, -s * dx + c * dy, (dyaw + math.pi) % two_pi - math.pi)
        rel_out[r, 0], rel_out[r, 1], rel_out[r, 2] = rel
        k = np.empty(3, np.int64)
        ok = True
        for j in range(3):
            scaled = rel[j] * 100.0
            if abs(abs(scaled - np.floor(scaled)) - 0.5) < 1e-9:
                ok = False
                break
            k[j] = np.int64(np.rint(scaled)) - lo[j]
            if k[j] < 0 or k[j] >= table.shape[j]:
                ok = False
                break
        if not ok:
            unresolved[r] = True
            continue
        val = table[k[0], k[1], k[2]]
        if np.isnan(val):
            unresolved[r] = True
        elif np.isfinite(val):
            lift[r] = val * tsum[i]
    return place, lift, timing, rel_out, unresolved


#: Index bounds (cm, cm, 0.01 rad) of the dense double-support torque table: right sole relative to
#: the left one, beyond any reach region (a wider key falls back to the dict).
_DS_TABLE_LO, _DS_TABLE_HI = (-40, -60, -80), (40, 10, 80)
