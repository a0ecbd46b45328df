"""Walking with the eyes open (issue 22): receding-horizon replanning while the robot walks.

The robot executes a few steps of its plan (the horizon); while it does, the chain plans again
from the double support where those steps end, on the newest view of the world, and the new
whole-body trajectory takes over there (wholebody/stitching.py: continuous in position and
velocity). Planning is overlapped with walking: the new plan is made when the segment before the
seam begins, and it is late when its wall time exceeds the time to the seam (a real robot would
stop and wait there; the simulation does not, and the walk reports each late plan). A replan that
finds no plan, or no converged whole body, leaves the current plan running: the robot walks on
and tries again at the next seam.

The loop is independent of where the plans come from: ``replan(stance, q_seam)`` is the
caller's (run_scenario: the world's view at that moment, the footstep planner, the whole body).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from friction_walk.errors import FrictionWalkError
from friction_walk.planning.footsteps import FootstepPlan, PlannedStance
from friction_walk.sim.execution import ExecutionReport, Executor
from friction_walk.model.leg_ik import LegIKError
from friction_walk.wholebody.stitching import StitchError, stitch


class RecedingHorizonError(FrictionWalkError):
    """Bad receding-horizon parameters."""


@dataclass(frozen=True)
class RecedingHorizonParams:
    horizon_steps: int = 1  # footsteps executed from a plan before the next plan takes over
    blend_s: float = 0.25  # [s] blend of the old into the new trajectory after the seam (capped to the seam's double support)

    def __post_init__(self) -> None:
        if self.horizon_steps < 1:
            raise RecedingHorizonError(f"the horizon must be at least one step, got {self.horizon_steps}")
        if not self.blend_s >= 0.0:
            raise RecedingHorizonError(f"blend_s must be >= 0 s, got {self.blend_s}")


@dataclass
class Segment:
    """A plan in execution: its footsteps, its whole body, and when (on the walk's clock) the whole
    body's time 0 is."""

    plan: FootstepPlan
    wholebody: object  # WholeBodyResult
    offset: float  # [s]
    handed_over: int | None = None  # the stance where the next plan took over (None: it ran to its end)

    def stance_start(self, k: int) -> float:
        """[s] on the walk's clock: when stance ``k`` begins."""
        return self.offset + float(self.wholebody.waypoint_times[2 * k])

    def stance_duration(self, k: int) -> float:
        wt = self.wholebody.waypoint_times
        return float(wt[2 * k + 2] - wt[2 * k]) if 2 * k + 2 < len(wt) else np.inf


@dataclass(frozen=True)
class Replan:
    """One replan while walking."""

    time_s: float  # [s] walk clock when it was made (the world it saw)
    seam_s: float  # [s] where its plan would take over
    stance: int  # index, in the plan running then, of the double support it starts from
    found: bool  # footsteps and a converged whole body
    spliced: bool  # it took over
    reason: str  # why not, in words ("" when it did)
    n_stances: int
    planning_wall_s: float  # [s] footsteps + whole body
    late: bool  # planning_wall_s exceeded seam_s - time_s
    plan: FootstepPlan | None = None

    def as_dict(self) -> dict:
        return {"time_s": self.time_s, "seam_s": self.seam_s, "stance": self.stance, "found": self.found,
                "spliced": self.spliced, "reason": self.reason, "n_stances": self.n_stances,
                "planning_wall_s": self.planning_wall_s, "late": self.late}


@dataclass
class RecedingWalk:
    """What the walk did: the execution, the plans that ran (in order, each from its seam), the
    replans and the stitched trajectory."""

    report: ExecutionReport
    segments: list[Segment]
    replans: list[Replan] = field(default_factory=list)
    trajectory: object = None  # JointTrajectory executed

    @property
    def late_plans(self) -> int:
        return sum(r.late for r in self.replans)

    def executed(self) -> tuple[FootstepPlan, list[tuple[float, float]], list[float]]:
        """The stances walked, in order (each plan's from its seam up to where the next took over),
        as one plan, with each stance's window on the walk's clock and its whole body's f_RCOF
        there: what the one-shot run judges its contacts by."""
        stances, windows, rcof = [], [], []
        for seg in self.segments:
            n = len(seg.plan.stances) if seg.handed_over is None else seg.handed_over
            for k in range(n):
                end = seg.stance_start(k + 1) if k + 1 < len(seg.plan.stances) else np.inf
                stances.append(seg.plan.stances[k])
                windows.append((seg.stance_start(k), end))
                rcof.append(seg.wholebody.stance_rcof(k))
        first = self.segments[0].plan
        plan = FootstepPlan(True, tuple(stances), sum(s.plan.cost for s in self.segments[-1:]), first.epsilon,
                            sum(s.plan.expansions for s in self.segments),
                            sum(s.plan.planning_time_s for s in self.segments))
        return plan, windows, rcof


#: replan(stance to start from, configuration there, walk time) -> (plan, whole body) or a reason
ReplanFn = Callable[[PlannedStance, np.ndarray, float], "tuple[FootstepPlan, object] | str"]


def next_seam(segment: Segment, now: float, horizon_steps: int) -> int | None:
    """The stance where the next plan takes over: the double support ``horizon_steps`` footsteps
    after the stance running at ``now``, strictly after ``now`` and before the plan's last stance
    (there is nothing left to replan at the goal); None when there is none."""
    stances = segment.plan.stances
    current = max(k for k in range(len(stances)) if segment.stance_start(k) <= now + 1e-9) \
        if segment.stance_start(0) <= now + 1e-9 else 0
    steps = 0
    for k in range(current + 1, len(stances) - 1):
        was, this = stances[k - 1], stances[k]
        if this.double_support and not was.double_support:
            steps += 1
        if steps >= horizon_steps and this.double_support and segment.stance_start(k) > now + 1e-9:
            return k
    return None


def walk(executor: Executor, plan: FootstepPlan, wholebody, replan: ReplanFn, ik,
         params: RecedingHorizonParams = RecedingHorizonParams(), settle: float = 1.0,
         on_step: Callable[[float], None] | None = None) -> RecedingWalk:
    """Execute ``plan``'s ``wholebody`` trajectory, replanning at each seam (module docstring);
    ``ik``: the robot's LegIK (the blends solve the legs)."""
    segment = Segment(plan, wholebody, 0.0)
    trajectory = wholebody.trajectory
    executor.begin(trajectory, settle=settle, on_step=on_step)
    out = RecedingWalk(report=None, segments=[segment])  # type: ignore[arg-type]
    dt = executor.world.robot_config.simulation.time_step
    first = next_seam(segment, 0.0, params.horizon_steps)
    # the first plan was made from this very view: it serves up to the first seam, and the first
    # replan is made when the robot gets there, for the seam after; each later one when the robot
    # reaches the seam the previous replan was for
    when = None if first is None else segment.stance_start(first)
    while when is not None and not executor.finished:
        executor.advance(max(0, int(np.ceil((when - executor.time) / dt - 1e-9))))
        if executor.finished:
            break
        now = executor.time
        k = next_seam(segment, now, params.horizon_steps)
        if k is None:
            break
        local = segment.wholebody.times
        i = int(np.argmin(np.abs(local - (segment.stance_start(k) - segment.offset))))
        seam = segment.offset + float(local[i])
        when = seam
        t0 = time.perf_counter()
        made = replan(segment.plan.stances[k], segment.wholebody.waypoints[2 * k], now)
        wall = time.perf_counter() - t0
        late = wall > seam - now
        if isinstance(made, str):
            out.replans.append(Replan(now, seam, k, False, False, made, 0, wall, late))
            continue
        new_plan, new_wb = made
        start = float(new_wb.waypoint_times[0])
        blend = min(params.blend_s, 0.8 * segment.stance_duration(k), 0.8 * _first_duration(new_wb))
        try:
            trajectory = stitch(trajectory, segment.wholebody, segment.offset, new_wb, seam, start, blend, ik)
        except (StitchError, LegIKError) as exc:
            out.replans.append(Replan(now, seam, k, True, False, f"cannot join the new plan: {exc}",
                                      len(new_plan.stances), wall, late))
            continue
        executor.splice(trajectory)
        segment.handed_over = k
        segment = Segment(new_plan, new_wb, seam - start)
        out.segments.append(segment)
        out.replans.append(Replan(now, seam, k, True, True, "", len(new_plan.stances), wall, late, new_plan))
    while not executor.finished:
        executor.advance(1000)
    out.report = executor.report()
    out.trajectory = trajectory
    return out


def _first_duration(wholebody) -> float:
    wt = wholebody.waypoint_times
    return float(wt[2] - wt[0]) if len(wt) > 2 else float(wt[-1] - wt[0])
