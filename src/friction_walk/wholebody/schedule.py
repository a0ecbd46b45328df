"""Waypoints of a footstep plan: two per stance (start and midstance), their times, contacts and
support polygons.

Stance k starts at T_k; its midstance waypoint is at T_k + Δt_k and the next stance starts Δt'_k
later (the plan's timing p = (Δt, Δt')). The COM of waypoint t must lie in the support polygon of
the feet in contact at s_{t-1}, s_t *and* s_{t+1}: the paper drops the contacts removed at s_{t+1}
(the foot about to lift carries no load); we also drop the contact added at s_t, because on the
segment before waypoint t that foot is still in the air. Then every segment's interpolated COM,
the reference ZMP of stabilization, lies inside the polygon of the feet that are really down.

A foot in the air at the start of single support hovers over the placement it left, and at
midstance over the one it will land on: lift-off and touch-down are vertical, and the horizontal
travel happens between the two waypoints, at clearance height (problem.py can hold it there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from friction_walk.errors import FrictionWalkError
from friction_walk.model.dimensions import sole_size
from friction_walk.model.posture import planar_pose
from friction_walk.planning.footsteps import FootstepPlan

SIDES = ("l", "r")


class ScheduleError(FrictionWalkError):
    """A footstep plan the whole-body planner cannot turn into waypoints."""


@dataclass(frozen=True)
class Polygon:
    """A convex polygon as half-planes ``A @ xy <= b`` (outward unit normals) and its corners."""

    A: np.ndarray  # (m, 2)
    b: np.ndarray  # (m,) [m]
    corners: np.ndarray  # (m, 2) counter-clockwise [m]

    def shrunk(self, margin: float) -> "Polygon":
        return Polygon(self.A, self.b - margin, self.corners)

    def signed_distance(self, xy: np.ndarray) -> np.ndarray:
        """Max over half-planes of A xy - b: < 0 inside (depth bound), > 0 outside. ``xy``: (..., 2)."""
        return np.max(np.asarray(xy) @ self.A.T - self.b, axis=-1)

    @property
    def centroid(self) -> np.ndarray:
        c = self.corners
        x, y = c[:, 0], c[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        area = cross.sum() / 2.0
        return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)


def convex_polygon(points: np.ndarray) -> Polygon:
    """Convex hull (monotone chain) of 2-D points as a ``Polygon``."""
    pts = sorted({(round(float(p[0]), 12), round(float(p[1]), 12)) for p in points})

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    hull = np.array(lower[:-1] + upper[:-1])
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return Polygon(normals, np.einsum("ij,ij->i", normals, hull), hull)


def sole_corners(pose: np.ndarray, sole: tuple[float, float] | None = None) -> np.ndarray:
    """(4, 2) world xy corners of a sole rectangle at 4x4 ``pose``."""
    length, width = sole or sole_size()
    local = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * np.array([length / 2.0, width / 2.0])
    return local @ pose[:2, :2].T + pose[:2, 3]


def support_polygon(soles: dict[str, np.ndarray], sides: tuple[str, ...]) -> Polygon:
    return convex_polygon(np.vstack([sole_corners(soles[s]) for s in sides]))


@dataclass(frozen=True)
class Waypoint:
    time: float  # [s] from the start of the plan
    stance: int  # index of s_t in the plan
    contacts: dict[str, np.ndarray]  # feet in contact at s_t: side -> 4x4 sole target
    support: tuple[str, ...]  # feet whose polygon bounds the COM (in contact at s_{t-1}, s_t, s_{t+1})
    polygon: Polygon  # their support polygon (no margin)
    weight: float  # [s] the time this waypoint stands for in f_cost
    swing: dict[str, np.ndarray]  # feet in the air: side -> the placement they hover over (see below)


@dataclass(frozen=True)
class Schedule:
    """The T = 2N waypoints of a plan, and for each segment (t, t+1) the feet down throughout."""

    waypoints: tuple[Waypoint, ...]
    segment_contacts: tuple[tuple[str, ...], ...]  # len T-1
    end_hold: float  # [s] the last stance's Δt' (time after the last waypoint)

    @property
    def times(self) -> np.ndarray:
        return np.array([w.time for w in self.waypoints])

    @property
    def durations(self) -> np.ndarray:
        return np.diff(self.times)

    def __len__(self) -> int:
        return len(self.waypoints)

    def swing_sides(self, t: int) -> tuple[str, ...]:
        """Feet not in contact at waypoint t."""
        return tuple(s for s in SIDES if s not in self.waypoints[t].contacts)


def _pose(foot) -> np.ndarray:
    return planar_pose(foot.x, foot.y, foot.yaw, foot.z)


def build_schedule(plan: FootstepPlan, min_duration: float = 1e-3) -> Schedule:
    """Waypoints of ``plan``; raises ``ScheduleError`` for plans the optimizer cannot use."""
    if not plan.plan_found or not plan.stances:
        raise ScheduleError(f"no footstep plan to optimize ({plan.reason or 'empty plan'})")
    stances = plan.stances
    if not stances[0].double_support or not stances[-1].double_support:
        raise ScheduleError("a plan must start and end in double support (both feet on the ground)")
    contacts = [{s: _pose(f) for s, f in st.contacts().items()} for st in stances]
    stance_of = [k for k in range(len(stances)) for _ in (0, 1)]
    times = []
    t = 0.0
    for k, st in enumerate(stances):
        dt, dt2 = st.timing
        last = k == len(stances) - 1
        if dt < min_duration or (dt2 < min_duration and not last):
            raise ScheduleError(f"stance {k} has timing {st.timing}: each (Δt, Δt') must be at least "
                                f"{min_duration} s (only the last stance's Δt' may be 0)")
        times += [t, t + dt]
        t += dt + dt2
    for k in range(1, len(stances)):
        a, b = set(contacts[k - 1]), set(contacts[k])
        if not (a <= b or b <= a) or a == b:
            raise ScheduleError(f"stances {k - 1} -> {k} must add or remove exactly one foot "
                                f"({sorted(a)} -> {sorted(b)})")
        for side in a & b:
            if not np.allclose(contacts[k - 1][side], contacts[k][side], atol=1e-9):
                raise ScheduleError(f"stance {k} moves the {side} foot while it stays in contact")
    n = len(times)
    wps = []
    for i in range(n):
        k = stance_of[i]
        common = set(contacts[k])
        if i > 0:
            common &= set(contacts[stance_of[i - 1]])
        if i < n - 1:
            common &= set(contacts[stance_of[i + 1]])
        if not common:
            raise ScheduleError(f"waypoint {i} (stance {k}) has no foot that stays down around it")
        sides = tuple(s for s in SIDES if s in common)
        left = times[i] - times[i - 1] if i > 0 else 0.0
        right = times[i + 1] - times[i] if i < n - 1 else stances[-1].timing[1]
        swing = {}
        for side in (x for x in SIDES if x not in contacts[k]):
            first = i == 0 or stance_of[i - 1] != k
            ref = range(k - 1, -1, -1) if first else range(k + 1, len(stances))
            swing[side] = next(contacts[j][side] for j in ref if side in contacts[j])
        wps.append(Waypoint(times[i], k, contacts[k], sides, support_polygon(contacts[k], sides),
                            0.5 * (left + right), swing))
    seg = tuple(tuple(s for s in SIDES if s in contacts[stance_of[i]] and s in contacts[stance_of[i + 1]])
                for i in range(n - 1))
    return Schedule(tuple(wps), seg, float(stances[-1].timing[1]))
