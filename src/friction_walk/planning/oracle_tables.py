"""The paper's oracle: tables of what the whole lower pipeline made of sampled transitions.

Each entry is one run of whole-body optimization → Hermite interpolation → ZMP stabilization on a
small plan that contains the transition (``oracle_samples.py``; the runs: ``batch/oracle_build.py``),
read back as f_cost and f_RCOF over the part of the trajectory the transition's stance stands for
(``WholeBodyResult.stance_window``).
Two kinds of transition, in the frame of the sole that stays down (the stance side):

- ``LIFT``: double support → single support, the other sole at ``rel`` lifted;
- ``PLACE``: single support → double support, the other sole put down at ``rel``.

``rel`` = (x, y, yaw) of the moving sole in the stance sole's frame, tabulated for a left stance
sole (the right sole moving, y < 0); a right stance sole reads the mirror image (x, −y, −yaw): the
robot is left–right symmetric. Between grid points the cost is interpolated multilinearly and
f_RCOF is the largest of the cell's corners (a conservative chance constraint); outside the grid
the pose is clamped to it. For each query ``TableOracle`` returns the cheapest timing whose f_RCOF
fits under the friction quantile (eq. 2-3), exactly what the planner's ``Oracle`` interface asks.

Stored as a versioned ``.npz`` without pickles (``OracleTables.save`` / ``load``), with the
parameters that built it.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numba as nb
import numpy as np

from friction_walk.errors import FrictionWalkError
from friction_walk.planning.oracle import Pose2, ReachRegion, TransitionCost

LIFT, PLACE = 0, 1
#: the format of the ``.npz``; a table of another version is refused with a message
FORMAT_VERSION = 1


class OracleTableError(FrictionWalkError):
    """A missing, malformed or incompatible oracle table file."""


@dataclass(frozen=True)
class OracleGrid:
    """Where the tables are sampled: the moving sole relative to a left stance sole, and the timings."""

    x: tuple[float, ...]  # [m] forward, increasing
    y: tuple[float, ...]  # [m] lateral (negative: the right sole), increasing
    yaw: tuple[float, ...]  # [rad], increasing
    timings: tuple[float, ...]  # [s] candidate values of each of Δt and Δt'

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw", "timings"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.ndim != 1 or len(v) < 1 or not np.all(np.isfinite(v)) or np.any(np.diff(v) <= 0):
                raise OracleTableError(f"oracle grid axis {name} must be finite and increasing, got {list(v)}")
        if min(self.timings) <= 0:
            raise OracleTableError(f"oracle timings must be positive, got {list(self.timings)}")

    @property
    def timing_pairs(self) -> np.ndarray:
        """(n, 2) every (Δt, Δt'), in the order of the tables' last axis."""
        return np.array([(a, b) for a in self.timings for b in self.timings], dtype=float)

    @property
    def poses(self) -> np.ndarray:
        """(n, 3) every grid pose, in C order of the tables' pose axes."""
        return np.array([(x, y, a) for x in self.x for y in self.y for a in self.yaw], dtype=float)

    @classmethod
    def from_ranges(cls, x: tuple[float, float, int], y: tuple[float, float, int], yaw: tuple[float, float, int],
                    timings: tuple[float, ...]) -> "OracleGrid":
        """Evenly spaced axes from (first, last, count) each."""
        def axis(lo, hi, n):
            return tuple(float(v) for v in np.linspace(lo, hi, int(n))) if int(n) > 1 else (float(lo),)
        return cls(axis(*x), axis(*y), axis(*yaw), tuple(float(t) for t in timings))


@dataclass(frozen=True)
class OracleTables:
    """f_cost and f_RCOF per (kind, x, y, yaw, timing pair); inf where the pipeline failed."""

    grid: OracleGrid
    cost: np.ndarray  # (2, nx, ny, nyaw, n_timing_pairs) [N²·m²·s]
    rcof: np.ndarray  # same shape
    meta: dict = field(default_factory=dict)  # how they were built (parameters, failures, time)

    def __post_init__(self) -> None:
        g = self.grid
        shape = (2, len(g.x), len(g.y), len(g.yaw), len(g.timings) ** 2)
        for name in ("cost", "rcof"):
            a = getattr(self, name)
            if a.shape != shape:
                raise OracleTableError(f"oracle table {name} has shape {a.shape}, expected {shape} for its grid")
            if np.isnan(a).any():
                raise OracleTableError(f"oracle table {name} has NaN entries")

    def save(self, path: Path | str) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        g = self.grid
        np.savez_compressed(path, format_version=np.array(FORMAT_VERSION), x=np.array(g.x), y=np.array(g.y),
                            yaw=np.array(g.yaw), timings=np.array(g.timings), cost=self.cost, rcof=self.rcof,
                            meta=np.array(json.dumps(self.meta, sort_keys=True)))
        return path

    @classmethod
    def load(cls, path: Path | str) -> "OracleTables":
        path = Path(path)
        if not path.is_file():
            raise OracleTableError(f"oracle tables {path} not found: build them with `friction_walk build-oracle`")
        try:
            with np.load(path, allow_pickle=False) as d:
                version = int(d["format_version"])
                if version != FORMAT_VERSION:
                    raise OracleTableError(f"oracle tables {path} have format {version}, this code reads "
                                           f"{FORMAT_VERSION}: rebuild them with `friction_walk build-oracle`")
                grid = OracleGrid(*(tuple(float(v) for v in d[k]) for k in ("x", "y", "yaw", "timings")))
                return cls(grid, np.array(d["cost"], dtype=float), np.array(d["rcof"], dtype=float),
                           json.loads(str(d["meta"])))
        except OracleTableError:
            raise
        except (OSError, EOFError, KeyError, ValueError, TypeError, zipfile.BadZipFile) as e:
            raise OracleTableError(f"oracle tables {path} are not a readable table file: {e}") from None


def _swing_box_max(values: np.ndarray, axis_values: np.ndarray, axis: int, lo: float, hi: float) -> np.ndarray:
    """Along ``axis`` of ``values`` (grid ``axis_values``): at each grid value v, the largest value
    over [(v − hi) / 2, (v − lo) / 2] (the ends read by linear interpolation, inf staying inf) and v."""
    v = np.moveaxis(values, axis, 0)
    out = np.empty_like(v)

    def at(x: float) -> np.ndarray:
        if x <= axis_values[0]:
            return v[0]
        if x >= axis_values[-1]:
            return v[-1]
        i = int(np.searchsorted(axis_values, x)) - 1
        w = (x - axis_values[i]) / (axis_values[i + 1] - axis_values[i])
        with np.errstate(invalid="ignore"):  # inf corners stay inf
            return np.where(w <= 0.0, v[i], np.where(w >= 1.0, v[i + 1], (1 - w) * v[i] + w * v[i + 1]))

    for i, x in enumerate(axis_values):
        a, b = (x - hi) / 2.0, (x - lo) / 2.0
        inside = [v[j] for j in np.flatnonzero((axis_values > a) & (axis_values < b))]
        out[i] = np.max(np.stack([v[i], at(a), at(b), *inside]), axis=0)
    return np.moveaxis(out, 0, axis)


def swing_conservative_rcof(tables: OracleTables, swing_from: tuple[float, float],
                            swing_yaw_from: tuple[float, float] | None = None) -> np.ndarray:
    """``tables.rcof`` with each placement's f_RCOF the largest over the swings that can end there.

    A single support does not know where its swing began (the stance graph's states are stances),
    but the PLACE entries were sampled on a steady gait, whose swing travels 2x to land at x and
    turns by 2·yaw. A swing that lifted off at x_o travels x − x_o: the closing step beside the
    other sole (x = 0) after a 0.2 m step swings 0.2 m, not 0 (measured: the table said 0.119, the
    pipeline made 0.369). So the entry at x takes the largest f_RCOF of the steady samples whose
    travel 2x' is one the swing can have, x' ∈ [(x − hi) / 2, (x − lo) / 2] for lift-off offsets
    x_o ∈ ``swing_from`` = (lo, hi) (the mirror of the reach region's forward range); the same
    along yaw for lift-off yaws in ``swing_yaw_from``. Range ends read by linear interpolation;
    never below the entry itself."""
    for name, r in (("swing_from", swing_from), ("swing_yaw_from", swing_yaw_from)):
        if r is not None and not float(r[0]) <= float(r[1]):
            raise OracleTableError(f"{name} must be (low, high), got {r}")
    out = tables.rcof.copy()
    place = _swing_box_max(tables.rcof[PLACE], np.asarray(tables.grid.x, float), 0, *map(float, swing_from))
    if swing_yaw_from is not None:
        place = _swing_box_max(place, np.asarray(tables.grid.yaw, float), 2, *map(float, swing_yaw_from))
    out[PLACE] = place
    return out


class TableOracle:
    """The ``Oracle`` interface (planning/oracle.py) answered from ``OracleTables``.

    ``swing_from`` / ``swing_yaw_from``: the ranges of x and yaw where a swing sole can lift off,
    relative to the stance sole (``swing_conservative_rcof``; ``default_oracle`` passes the reach
    region's); None reads the placements as sampled, on a steady gait. ``rcof_margin`` (≥ 1)
    multiplies every f_RCOF before it is held to Q: the tables sample each transition inside a
    steady walk, and the same transition inside a real plan (other neighbours, turns, the swing's
    sideways travel) needed up to 1.2x more on the shipped scenarios (README, "A gait where
    friction matters")."""

    def __init__(self, tables: OracleTables, swing_from: tuple[float, float] | None = None,
                 rcof_margin: float = 1.0, swing_yaw_from: tuple[float, float] | None = None) -> None:
        if not rcof_margin >= 1.0:
            raise OracleTableError(f"rcof_margin must be >= 1, got {rcof_margin}")
        self.tables = tables
        self.swing_from, self.rcof_margin = swing_from, float(rcof_margin)
        g = tables.grid
        self._axes = tuple(np.array(a, dtype=float) for a in (g.x, g.y, g.yaw))
        self._pairs = g.timing_pairs
        self._sums = self._pairs.sum(axis=1)
        flat = (2, -1, tables.cost.shape[-1])  # (kind, flat pose index, timing pair)
        self._cost = np.ascontiguousarray(tables.cost.reshape(flat))
        rcof = tables.rcof if swing_from is None else swing_conservative_rcof(tables, swing_from, swing_yaw_from)
        self._rcof = np.ascontiguousarray(rcof.reshape(flat) * self.rcof_margin)
        self._fastest = int(np.argmin(self._sums))
        self._cand_start, self._cand, self._beats = _undominated(self._cost, self._rcof,
                                                                 tuple(len(a) for a in self._axes))
        # per entry of the candidate lists: that pair beats every pair after it in its list
        beats_rest = np.zeros(len(self._cand), np.bool_)
        for kind in range(2):
            for cell in range(self._beats.shape[1]):
                a, b = self._cand_start[kind, cell], self._cand_start[kind, cell + 1]
                for q in range(a, b):
                    beats_rest[q] = bool(self._beats[kind, cell, self._cand[q], self._cand[q + 1:b]].all())
        self._tables_args = (*self._axes, self._cost, self._rcof, self._cand_start, self._cand, self._beats,
                             beats_rest)

    def _query(self, kind: int, stance_left: bool, stance: Pose2 | np.ndarray, moving: np.ndarray,
               friction: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(cost, timing index, rcof) per row of ``moving`` (x, y, yaw) relative to ``stance``; inf/-1 = infeasible."""
        moving, friction = _rows(moving, friction)
        sx, sy, syaw = (float(v) for v in stance)
        return _query_kernel(kind, stance_left, sx, sy, syaw, moving[:, 0], moving[:, 1], moving[:, 2], friction,
                             *self._tables_args)

    def _one(self, kind: int, stance_left: bool, stance: Pose2, moving: Pose2,
             friction: float) -> TransitionCost | None:
        cost, t, rcof = self._query(kind, stance_left, stance, np.array([moving], dtype=float), np.array([friction]))
        if t[0] < 0:
            return None
        return TransitionCost(float(cost[0]), tuple(float(v) for v in self._pairs[t[0]]), float(rcof[0]))

    def transition(self, left, right, next_left, next_right, friction: float) -> TransitionCost | None:
        before, after = (left, right), (next_left, next_right)
        if None not in before and tuple(before) == tuple(after):  # the plan's last stance, held
            return self._held(left, right, friction)
        if None not in before and sum(f is None for f in after) == 1:  # a lift: the stance sole stays
            stance_left = next_left is not None
            stance, moving = (left, right) if stance_left else (right, left)
            return self._one(LIFT, stance_left, stance, moving, friction)
        if sum(f is None for f in before) == 1 and None not in after:  # a placement
            stance_left = left is not None
            stance, moving = (next_left, next_right) if stance_left else (next_right, next_left)
            return self._one(PLACE, stance_left, stance, moving, friction)
        return None

    def _held(self, left: Pose2, right: Pose2, friction: float) -> TransitionCost | None:
        """A double support held at the end: the fastest timing, at what lifting a sole would cost then
        (the cheaper side), if its f_RCOF fits."""
        best = None
        for stance_left in (True, False):
            stance, moving = (tuple(map(float, p)) for p in ((left, right) if stance_left else (right, left)))
            cost, rcof = _entry(LIFT, stance_left, stance, moving, self._fastest, *self._axes, self._cost, self._rcof)
            if math.isfinite(cost) and rcof <= friction and (best is None or cost < best.cost):
                best = TransitionCost(cost, tuple(float(v) for v in self._pairs[self._fastest]), rcof)
        return best

    def lift_costs(self, left: Pose2, right: Pose2, friction: float) -> tuple[float, float]:
        on_left = self._query(LIFT, True, left, np.array([right], dtype=float), np.array([friction]))[0][0]
        on_right = self._query(LIFT, False, right, np.array([left], dtype=float), np.array([friction]))[0][0]
        return float(on_left), float(on_right)

    def placement_costs(self, stance: Pose2, stance_side: str, new: np.ndarray, friction: np.ndarray) -> np.ndarray:
        return self._query(PLACE, stance_side == "l", stance, new, friction)[0]

    def step_costs(self, stance: Pose2, stance_side: str, new: np.ndarray,
                   friction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        new, friction = _rows(new, friction)
        return _step_kernel(stance_side == "l", float(stance[0]), float(stance[1]), float(stance[2]),
                            new[:, 0], new[:, 1], new[:, 2], friction, *self._tables_args)

    @property
    def effective_rcof(self) -> np.ndarray:
        """The f_RCOF this oracle holds to Q, in the tables' shape (kind, x, y, yaw, timing pair):
        the tables' with the swing's conservative placements and ``rcof_margin``."""
        return self._rcof.reshape(self.tables.rcof.shape)

    def friction_floor(self) -> float:
        """Just below the least f_RCOF in the tables: a transition needs RCOF ≤ Q, so at or below
        this no entry (hence no interpolation, which takes the corners' maximum) fits."""
        finite = self._rcof[np.isfinite(self._rcof)]
        return float(np.nextafter(finite.min(), 0.0)) if finite.size else math.inf

    def min_step_costs(self, reach: ReachRegion) -> tuple[float, float]:
        """(cheapest lift, cheapest placement) over the whole table: an interpolated cost is a convex
        combination of grid values and a clamped pose reads grid values, so no answer is lower."""
        out = []
        for kind in (LIFT, PLACE):
            finite = self._cost[kind][np.isfinite(self._cost[kind])]
            out.append(float(finite.min()) if finite.size else math.inf)
        return out[0], out[1]


def _rows(poses: np.ndarray, friction) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) float64 poses and (N,) float64 friction (a scalar is repeated), contiguous."""
    poses = np.ascontiguousarray(np.atleast_2d(poses), dtype=np.float64)
    friction = np.ascontiguousarray(friction, dtype=np.float64)
    if friction.shape != (len(poses),):
        if friction.size != 1:
            raise ValueError(f"{friction.size} friction values for {len(poses)} poses")
        friction = np.full(len(poses), float(friction.reshape(-1)[0]))
    return poses, friction


def _undominated(cost: np.ndarray, rcof: np.ndarray,
                 shape: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per kind and grid cell, the timing pairs a query in that cell can answer with (CSR: start, list).

    A pair t is left out when another pair u needs no more friction at every corner of the cell and
    costs less at every corner (or no more, and comes first): then u is feasible wherever t is and
    at least as cheap at any point of the cell (costs interpolate linearly, RCOFs take the corners'
    maximum), so the answer with and without t is the same. The kept pairs are ordered by their
    cheapest corner, and ``beats[kind, cell, u, t]`` (u costs less than t at every corner, or no more
    and comes first) lets a query skip t once some feasible u beats it."""
    cells = [max(n - 1, 1) for n in shape]
    n_t = cost.shape[-1]
    starts, lists = np.zeros((2, int(np.prod(cells)) + 1), np.int64), []
    beats = np.zeros((2, int(np.prod(cells)), n_t, n_t), np.bool_)
    order = np.arange(n_t)
    for kind in range(2):
        count = 0
        for ci, (i, j, k) in enumerate(np.ndindex(*cells)):
            corners = sorted({(min(i + a, shape[0] - 1) * shape[1] + min(j + b, shape[1] - 1)) * shape[2]
                              + min(k + c, shape[2] - 1) for a in (0, 1) for b in (0, 1) for c in (0, 1)})
            c, r = cost[kind, corners], rcof[kind, corners]  # (corners, timings)
            r_le = np.all(r[:, :, None] <= r[:, None, :], axis=0)  # [u, t]: u needs no more friction than t
            c_lt = np.all(c[:, :, None] < c[:, None, :], axis=0)
            c_le = np.all(c[:, :, None] <= c[:, None, :], axis=0)
            dominated = (r_le & (c_lt | (c_le & (order[:, None] < order[None, :])))).any(axis=0)
            keep = np.flatnonzero(~dominated)
            keep = keep[np.argsort(c[:, keep].min(axis=0), kind="stable")]  # cheapest lower bound first
            lists.append(keep)
            # [u, t]: a feasible u makes t pointless anywhere in the cell, whatever t's own RCOF
            beats[kind, ci] = c_lt | (c_le & (order[:, None] < order[None, :]))
            count += len(keep)
            starts[kind, ci + 1] = count
    per_kind = len(lists) // 2
    flat = [np.concatenate(lists[k * per_kind:(k + 1) * per_kind]) for k in range(2)]
    offset = np.array([0, len(flat[0])])
    return starts + offset[:, None], np.concatenate(flat).astype(np.int64), beats


@nb.njit(cache=True)
def _cell(v, axis):
    """Lower index and weight of the upper neighbour of ``v`` on ``axis``, clamped to its ends."""
    n = len(axis)
    if n == 1 or v <= axis[0]:
        return 0, 0.0
    if v >= axis[n - 1]:
        return n - 2, 1.0
    i = 0
    while axis[i + 1] <= v:  # a few points per axis: a scan beats a bisection
        i += 1
    return i, (v - axis[i]) / (axis[i + 1] - axis[i])


@nb.njit(cache=True)
def _relative(stance_left, sx, sy, syaw, mx, my, myaw):
    """The moving sole in the stance sole's frame, mirrored to a left stance sole."""
    c, s = math.cos(syaw), math.sin(syaw)
    dx, dy = mx - sx, my - sy
    x, y = c * dx + s * dy, -s * dx + c * dy
    a = (myaw - syaw + math.pi) % (2.0 * math.pi) - math.pi
    if not stance_left:
        y, a = -y, -a
    return x, y, a


@nb.njit(cache=True)
def _corners(x, y, a, ax, ay, aa, idx, w):
    """Into ``idx``/``w`` (length 8): flat pose indices and weights of the grid points around
    (x, y, a) with weight > 1e-12; returns their count and the cell's flat index."""
    ix, wx = _cell(x, ax)
    iy, wy = _cell(y, ay)
    ia, wa = _cell(a, aa)
    ny, na = len(ay), len(aa)
    cell = (ix * max(ny - 1, 1) + iy) * max(na - 1, 1) + ia
    n = 0
    for dx in range(2):
        fx = wx if dx else 1.0 - wx
        if fx <= 1e-12:
            continue
        for dy in range(2):
            fy = wy if dy else 1.0 - wy
            if fy <= 1e-12:
                continue
            for da in range(2):
                fa = wa if da else 1.0 - wa
                if fa <= 1e-12:
                    continue
                idx[n] = ((ix + dx) * ny + iy + dy) * na + ia + da
                w[n] = fx * fy * fa
                n += 1
    return n, cell


@nb.njit(cache=True)
def _timing_values(kind, x, y, a, ax, ay, aa, cost, rcof, t):
    """Interpolated cost and the cell's largest RCOF at timing pair ``t`` (inf if a corner failed)."""
    idx, w = np.empty(8, np.int64), np.empty(8)
    n, _ = _corners(x, y, a, ax, ay, aa, idx, w)
    c_sum, r_max = 0.0, 0.0
    for j in range(n):
        cv, rv = cost[kind, idx[j], t], rcof[kind, idx[j], t]
        if not (math.isfinite(cv) and math.isfinite(rv)):
            return math.inf, math.inf
        c_sum += w[j] * cv
        r_max = max(r_max, rv)
    return c_sum, r_max


@nb.njit(cache=True)
def _entry(kind, stance_left, stance, moving, t, ax, ay, aa, cost, rcof):
    x, y, a = _relative(stance_left, stance[0], stance[1], stance[2], moving[0], moving[1], moving[2])
    return _timing_values(kind, x, y, a, ax, ay, aa, cost, rcof, t)


@nb.njit(cache=True)
def _best(x, y, a, fr, ax, ay, aa, cost, rcof, cand_start, cand, beats, beats_rest, idx, w, found):
    """The cheapest timing pair whose RCOF ≤ ``fr``: (cost, index, rcof), (inf, -1, inf) if none
    (ties: the first pair), from one kind's tables (``cost``, ``rcof``: (pose, timing pair);
    ``cand_start``, ``beats``: that kind's part of ``_undominated``'s). Only the cell's undominated
    pairs are tried, cheapest first, and a pair is skipped once a feasible pair found before it
    beats it at every corner.
    ``idx``, ``w`` (8) and ``found`` (timing pairs) are scratch space: no allocation per query."""
    best_c, best_t, best_r = math.inf, -1, math.inf
    if not fr > 0.0:
        return best_c, best_t, best_r
    n, cell = _corners(x, y, a, ax, ay, aa, idx, w)
    n_found = 0
    for q in range(cand_start[cell], cand_start[cell + 1]):
        t = cand[q]
        beaten = False
        for f in range(n_found):
            if beats[cell, found[f], t]:
                beaten = True
                break
        if beaten:
            continue
        ok, c_sum, r_max = True, 0.0, 0.0
        for j in range(n):
            rv = rcof[idx[j], t]
            if not rv <= fr:  # too little friction here (or a failed run: inf)
                ok = False
                break
            if rv > r_max:
                r_max = rv
            c_sum += w[j] * cost[idx[j], t]
        if not ok or c_sum == math.inf:
            continue
        found[n_found] = t
        n_found += 1
        if c_sum < best_c or (c_sum == best_c and t < best_t):
            best_c, best_t, best_r = c_sum, t, r_max
        if beats_rest[q]:  # it beats every pair after it in the list (typically the first one does)
            break
    return best_c, best_t, best_r


@nb.njit(cache=True)
def _query_kernel(kind, stance_left, sx, sy, syaw, mx, my, myaw, friction, ax, ay, aa, cost, rcof, cand_start, cand,
                  beats, beats_rest):
    n = len(mx)
    idx, w, found = np.empty(8, np.int64), np.empty(8), np.empty(cost.shape[2], np.int64)
    cost_k, rcof_k, start_k, beats_k = cost[kind], rcof[kind], cand_start[kind], beats[kind]
    out_c = np.full(n, np.inf)
    out_t = np.full(n, -1, np.int64)
    out_r = np.full(n, np.inf)
    for i in range(n):
        x, y, a = _relative(stance_left, sx, sy, syaw, mx[i], my[i], myaw[i])
        out_c[i], out_t[i], out_r[i] = _best(x, y, a, friction[i], ax, ay, aa, cost_k, rcof_k, start_k, cand, beats_k,
                                             beats_rest, idx, w, found)
    return out_c, out_t, out_r


@nb.njit(cache=True)
def _step_kernel(stance_left, sx, sy, syaw, nx, ny, nyaw, friction, ax, ay, aa, cost, rcof, cand_start, cand, beats,
                 beats_rest):
    """Per row: the cost of putting the other sole down there, and (where that is feasible) of then
    lifting the stance sole from the double support it makes, standing on the new sole."""
    n = len(nx)
    idx, w, found = np.empty(8, np.int64), np.empty(8), np.empty(cost.shape[2], np.int64)
    cost_p, rcof_p, start_p, beats_p = cost[PLACE], rcof[PLACE], cand_start[PLACE], beats[PLACE]
    cost_l, rcof_l, start_l, beats_l = cost[LIFT], rcof[LIFT], cand_start[LIFT], beats[LIFT]
    place = np.full(n, np.inf)
    lift = np.full(n, np.inf)
    for i in range(n):
        x, y, a = _relative(stance_left, sx, sy, syaw, nx[i], ny[i], nyaw[i])
        place[i] = _best(x, y, a, friction[i], ax, ay, aa, cost_p, rcof_p, start_p, cand, beats_p, beats_rest,
                         idx, w, found)[0]
        if not math.isfinite(place[i]):
            continue
        x, y, a = _relative(not stance_left, nx[i], ny[i], nyaw[i], sx, sy, syaw)
        lift[i] = _best(x, y, a, friction[i], ax, ay, aa, cost_l, rcof_l, start_l, cand, beats_l, beats_rest,
                        idx, w, found)[0]
    return place, lift
