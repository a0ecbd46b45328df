"""Filling the oracle tables offline by running the whole lower pipeline (paper section IV-A), one
job per (kind, grid pose, timing pair) on dask.distributed (``batch.engine``).

Each job plans ``planning.oracle_samples.sample_plan``'s walk with ``WholeBodyPlanner`` and reads
f_cost / f_RCOF of the sampled stance (``WholeBodyResult.stance_window``). A run whose SQP does not
converge, whose ZMP does not reach its tolerance, that raises, or whose worker dies gives inf (the
planner then avoids that transition at that timing): the tables promise only what the pipeline
delivered, and ``meta["failures"]`` counts why.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from friction_walk.batch.engine import JobFailure, dask_client, run_jobs
from friction_walk.errors import FrictionWalkError
from friction_walk.planning.oracle_samples import SAMPLED_STANCE, sample_plan
from friction_walk.planning.oracle_tables import FORMAT_VERSION, LIFT, PLACE, OracleGrid, OracleTables


@dataclass(frozen=True)
class SampleResult:
    kind: int  # LIFT or PLACE
    pose: int  # index into OracleGrid.poses
    timing: int  # index into OracleGrid.timing_pairs
    cost: float  # f_cost over the sampled stance [N²·m²·s]; inf = the pipeline failed
    rcof: float  # f_RCOF over it
    status: str  # "ok", or why the run counts as failed


_PLANNER = None


def run_sample(job: tuple) -> SampleResult:
    """One pipeline run: job = (kind, pose index, timing index, rel, p, fill timing). The planner is
    built once per worker process and kept."""
    global _PLANNER
    kind, pose, timing, rel, p, fill = job
    if _PLANNER is None:
        from friction_walk.wholebody.pipeline import WholeBodyPlanner
        _PLANNER = WholeBodyPlanner()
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


def sample_jobs(grid: OracleGrid, fill: tuple[float, float]) -> list[tuple]:
    """Every (kind, pose index, timing index, rel, p, fill) of ``grid``."""
    poses, pairs = grid.poses, grid.timing_pairs
    return [(kind, i, j, tuple(float(v) for v in poses[i]), tuple(float(v) for v in pairs[j]), fill)
            for kind in (LIFT, PLACE) for i in range(len(poses)) for j in range(len(pairs))]


def build_tables(grid: OracleGrid, fill_timing: tuple[float, float] | None = None, workers: int | None = None,
                 progress: bool = True, scheduler: str | None = None) -> OracleTables:
    """Run the pipeline on every (kind, pose, timing pair) of ``grid``: on a local Dask cluster of
    ``workers`` processes (default: the cores), on the scheduler at ``scheduler``
    (``tcp://HOST:PORT``, its workers able to import friction_walk), or with ``workers=1`` and no
    scheduler in this process. ``fill_timing``: the other stances' timing (default: the middle
    grid timing, both phases)."""
    mid = grid.timings[len(grid.timings) // 2]
    fill = tuple(float(v) for v in (fill_timing or (mid, mid)))
    jobs = sample_jobs(grid, fill)
    shape = (2, len(grid.x), len(grid.y), len(grid.yaw), len(grid.timing_pairs))
    cost, rcof = np.full(shape, math.inf), np.full(shape, math.inf)
    failures: dict[str, int] = {}
    t0 = time.perf_counter()
    if workers == 1 and not scheduler:
        from tqdm import tqdm
        for job in tqdm(jobs, desc="oracle tables", unit="run", disable=not progress):
            _store(run_sample(job), grid, cost, rcof, failures)
    else:
        with dask_client(scheduler, workers) as client:
            for i, r in run_jobs(client, run_sample, jobs, "oracle tables", progress):
                if isinstance(r, JobFailure):
                    kind, pose, timing = jobs[i][:3]
                    r = SampleResult(kind, pose, timing, math.inf, math.inf, f"lost: {r.reason}")
                _store(r, grid, cost, rcof, failures)
    meta = {"format_version": FORMAT_VERSION, "grid": asdict(grid), "fill_timing": list(fill),
            "runs": len(jobs), "failures": failures, "build_time_s": round(time.perf_counter() - t0, 1),
            "pipeline": "WholeBodyPlanner (config/wholebody.yaml) on planning/oracle_samples.sample_plan"}
    return OracleTables(grid, cost, rcof, json.loads(json.dumps(meta)))  # as a load gives it back


def _store(r: SampleResult, grid: OracleGrid, cost: np.ndarray, rcof: np.ndarray, failures: dict[str, int]) -> None:
    ix, iy, ia = np.unravel_index(r.pose, (len(grid.x), len(grid.y), len(grid.yaw)))
    cost[r.kind, ix, iy, ia, r.timing], rcof[r.kind, ix, iy, ia, r.timing] = r.cost, r.rcof
    if r.status != "ok":
        key = r.status.split(":")[0]
        failures[key] = failures.get(key, 0) + 1
