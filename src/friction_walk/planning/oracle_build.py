"""Filling the oracle tables offline by running the whole lower pipeline (paper section IV-A).

For every kind, grid pose ``rel`` of the moving sole (relative to a left stance sole) and timing
pair p, one short walk is optimized, interpolated and stabilized by ``WholeBodyPlanner``, and
f_cost / f_RCOF of the sampled stance are read over the time it stands for
(``WholeBodyResult.stance_window``). Each walk is a steady gait around the sampled stance —
double support, single support, double support, single support, double support, the feet
alternating, each step the mirror image of the next — so the lower levels see the transition as
they see it inside a plan:

- PLACE(rel, p): standing on the left sole (timing p), the right sole swings from the mirror
  image (-x, y, -yaw) of ``rel`` to ``rel``; then the left sole steps on.
- LIFT(rel, p): double support with the right sole at ``rel`` (timing p), the COM moving from the
  right sole (it was just stood on) to the left one, and the right sole lifted.

The other stances take ``fill_timing``. A run whose SQP does not converge, whose ZMP does not
reach its tolerance, or that raises gives inf (the planner then avoids that transition at that
timing): the tables promise only what the pipeline delivered.
"""

from __future__ import annotations

import json
import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
import os
import time
from dataclasses import asdict, dataclass

import numpy as np
from tqdm import tqdm

from friction_walk.errors import FrictionWalkError
from friction_walk.planning.footsteps import FootPlacement, FootstepPlan, PlannedStance
from friction_walk.planning.oracle_tables import LIFT, PLACE, FORMAT_VERSION, OracleGrid, OracleTables


@dataclass(frozen=True)
class SampleResult:
    kind: int  # LIFT or PLACE
    pose: int  # index into OracleGrid.poses
    timing: int  # index into OracleGrid.timing_pairs
    cost: float  # f_cost over the sampled stance [N²·m²·s]; inf = the pipeline failed
    rcof: float  # f_RCOF over it
    status: str  # "ok", or why the run counts as failed


def compose(base: tuple[float, float, float], rel: tuple[float, float, float]) -> tuple[float, float, float]:
    """The pose ``rel`` (x, y, yaw in ``base``'s frame) in the world."""
    c, s = math.cos(base[2]), math.sin(base[2])
    return base[0] + c * rel[0] - s * rel[1], base[1] + s * rel[0] + c * rel[1], base[2] + rel[2]


def inverse(rel: tuple[float, float, float]) -> tuple[float, float, float]:
    """The base's pose in the frame of ``rel``."""
    c, s = math.cos(rel[2]), math.sin(rel[2])
    return -c * rel[0] - s * rel[1], s * rel[0] - c * rel[1], -rel[2]


def _mirror_step(rel: tuple[float, float, float]) -> tuple[float, float, float]:
    """Where a sole that ends at ``rel`` started in a steady gait (the mirror image in x and yaw)."""
    return -rel[0], rel[1], -rel[2]


#: the stance of ``sample_plan``'s walk whose window each kind reads
SAMPLED_STANCE = {PLACE: 1, LIFT: 2}


def sample_plan(kind: int, rel: tuple[float, float, float], timing: tuple[float, float],
                fill_timing: tuple[float, float]) -> FootstepPlan:
    """The walk of the module docstring for ``kind`` with the right sole at ``rel`` of the left one."""
    left = (0.0, 0.0, 0.0)
    right = compose(left, rel)
    lr = SAMPLED_STANCE[kind]

    def ds(a, b, t):
        return PlannedStance(FootPlacement(*a), FootPlacement(*b), t)

    def ss(a, b, t):
        return PlannedStance(None if a is None else FootPlacement(*a), None if b is None else FootPlacement(*b), t)

    def t(k):
        return timing if k == lr else fill_timing

    if kind == PLACE:  # the right sole swings to rel while the left one stands, then the left steps on
        r_prev = compose(left, _mirror_step(rel))
        l_next = compose(right, _mirror_step(inverse(rel)))
        stances = (ds(left, r_prev, t(0)), ss(left, None, t(1)), ds(left, right, t(2)), ss(None, right, t(3)),
                   ds(l_next, right, t(4)))
    else:  # the left sole was just put down beside the right one; the COM moves onto it, the right lifts
        l_prev = compose(right, _mirror_step(inverse(rel)))
        r_next = compose(left, _mirror_step(rel))
        stances = (ds(l_prev, right, t(0)), ss(None, right, t(1)), ds(left, right, t(2)), ss(left, None, t(3)),
                   ds(left, r_next, t(4)))
    return FootstepPlan(True, stances)


_PLANNER = None
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _worker_init() -> None:
    global _PLANNER
    from friction_walk.wholebody.pipeline import WholeBodyPlanner
    _PLANNER = WholeBodyPlanner()


def run_sample(job: tuple) -> SampleResult:
    """One pipeline run: job = (kind, pose index, timing index, rel, p, fill timing)."""
    kind, pose, timing, rel, p, fill = job
    if _PLANNER is None:
        _worker_init()
    try:
        result = _PLANNER.plan(sample_plan(kind, rel, p, fill))
    except FrictionWalkError as e:
        return SampleResult(kind, pose, timing, math.inf, math.inf, f"raised: {e}")
    if not result.sqp.converged:
        return SampleResult(kind, pose, timing, math.inf, math.inf, f"sqp {result.sqp.status}")
    if not result.stabilized:
        return SampleResult(kind, pose, timing, math.inf, math.inf, "zmp tolerance not reached")
    cost, rcof = result.stance_window(SAMPLED_STANCE[kind])
    return SampleResult(kind, pose, timing, cost, rcof, "ok")


def build_tables(grid: OracleGrid, fill_timing: tuple[float, float] | None = None, workers: int = 1,
                 progress: bool = True) -> OracleTables:
    """Run the pipeline on every (kind, pose, timing pair) of ``grid`` in ``workers`` processes."""
    poses, pairs = grid.poses, grid.timing_pairs
    mid = grid.timings[len(grid.timings) // 2]
    fill = tuple(float(v) for v in (fill_timing or (mid, mid)))
    jobs = [(kind, i, j, tuple(float(v) for v in poses[i]), tuple(float(v) for v in pairs[j]), fill)
            for kind in (LIFT, PLACE) for i in range(len(poses)) for j in range(len(pairs))]
    shape = (2, len(grid.x), len(grid.y), len(grid.yaw), len(pairs))
    cost, rcof = np.full(shape, math.inf), np.full(shape, math.inf)
    failures: dict[str, int] = {}
    t0 = time.perf_counter()
    with tqdm(total=len(jobs), desc="oracle tables", unit="run", disable=not progress) as bar:
        if workers > 1:
            ctx = multiprocessing.get_context("spawn")  # fresh interpreters: no forked Pinocchio/numba state
            saved = {k: os.environ.get(k) for k in _THREAD_VARS}
            os.environ.update({k: "1" for k in _THREAD_VARS})  # one BLAS thread per worker, read at its start
            try:
                # an executor, not a Pool: a worker that dies fails the build instead of hanging it
                with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker_init) as pool:
                    for r in pool.map(run_sample, jobs, chunksize=4):
                        _store(r, grid, cost, rcof, failures)
                        bar.update()
            except BrokenProcessPool as e:
                raise FrictionWalkError(f"a build-oracle worker process died ({e}); try --workers 1") from None
            finally:
                for k, v in saved.items():
                    if v is None:
                        os.environ.pop(k, None)
                    else:
                        os.environ[k] = v
        else:
            for job in jobs:
                _store(run_sample(job), grid, cost, rcof, failures)
                bar.update()
    meta = {"format_version": FORMAT_VERSION, "grid": asdict(grid), "fill_timing": list(fill),
            "runs": len(jobs), "failures": failures, "build_time_s": round(time.perf_counter() - t0, 1),
            "pipeline": "WholeBodyPlanner (config/wholebody.yaml) on planning/oracle_build.sample_plan"}
    return OracleTables(grid, cost, rcof, json.loads(json.dumps(meta)))  # as a load gives it back


def _store(r: SampleResult, grid: OracleGrid, cost: np.ndarray, rcof: np.ndarray, failures: dict[str, int]) -> None:
    ix, iy, ia = np.unravel_index(r.pose, (len(grid.x), len(grid.y), len(grid.yaw)))
    cost[r.kind, ix, iy, ia, r.timing], rcof[r.kind, ix, iy, ia, r.timing] = r.cost, r.rcof
    if r.status != "ok":
        key = r.status.split(":")[0]
        failures[key] = failures.get(key, 0) + 1
