"""Walking with the eyes open (issue 22): receding-horizon replanning while the robot walks.

The robot executes a few steps of its plan (the horizon); while it does, the chain plans again
from the double support where those steps end, on the newest view of the world, and the new
whole-body trajectory takes over there (wholebody/stitching.py: continuous in position and
velocity). Planning is overlapped with walking: the new plan is made when the segment before the
seam begins, and it is late when its wall time exceeds the time to the seam (a real robot would
stop and wait there; the simulation does not, and the walk reports each late plan). A replan that
finds no plan, or no converged whole body, leaves the current plan running: the robot walks on
and tries again at the next seam.

The loop is independent of where the plans come from: ``replan(stance, start, now)`` is the
caller's (run_scenario: the world's view at that moment, the footstep planner, the whole body from
``start.q``, its stabilization continued from ``start.waist``, the waist as it moves there).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from types import SimpleNamespace

import numpy as np

from friction_walk.errors import FrictionWalkError
from friction_walk.model.leg_ik import LegIKError
from friction_walk.planning.footsteps import FootstepPlan, PlannedStance
from friction_walk.scenario import FootPose
from friction_walk.sim.execution import ExecutionReport, Executor
from friction_walk.wholebody.gaze import NECK_JOINTS
from friction_walk.wholebody.interpolation import nearest_sample
from friction_walk.wholebody.stitching import StitchError, stitch
from friction_walk.wholebody.zmp import RunningWaist, velocity_at


class RecedingHorizonError(FrictionWalkError):
    """Bad receding-horizon parameters."""


@dataclass(frozen=True)
class RecedingHorizonParams:
    horizon_steps: int = 1  # footsteps executed from a plan before the next plan takes over
    blend_s: float = 0.6  # [s] old-to-new blend of the waist and upper body after the seam (``join``)
    slip_limit: float = 0.005  # [m] a loaded sole drifting this far since touch-down triggers a replan (issue 22)
    monitor_period_s: float = 0.01  # [s] how often the monitor looks
    #: a loaded sole whose held friction demand (``Executor.loaded_ratio``) reaches this share of
    #: the quantile Q its plan counted on halts the robot (``halt``), which then plans on standing;
    #: 0 turns the check off. The planned demand may go up to Q; at 0.95 Q the robot is using
    #: friction that the ground holds with little more than the chance constraint's 1 - η.
    force_ratio_share: float = 0.95
    force_load_share: float = 0.3  # the force ratio counts while the sole carries this share of the weight
    force_window_s: float = 0.05  # [s] ... on forces averaged this long (held, not touch-down impulses)
    #: footsteps of each replan's whole body (its footstep plan cut there, ``truncated``): the
    #: next replan takes over long before the cut, and one that fails leaves the robot stopping
    #: there instead of walking on a stale plan; None: the whole walk to the goal
    wholebody_steps: int | None = 4
    #: a replan that finds no plan (or no whole body) stops the robot in the first double support
    #: it can still stop in (``halt``), and it plans on from there standing; False (and always
    #: after a slip: see ``walk``): the running plan goes on and the next seam tries again
    halt_on_failure: bool = True
    halt_hold_s: float = 3.0  # [s] how long a halted robot stands before its walk ends (replans may join on)
    halt_lead_s: float = 0.1  # [s] a halt is joined this long after it is asked for (its planning)
    min_blend_s: float = 0.05  # [s] the shortest blend a halt or a late join may have
    halt_blend_s: float = 0.6  # [s] how long a halting robot takes to come to rest (both soles held down)

    def __post_init__(self) -> None:
        if self.horizon_steps < 1:
            raise RecedingHorizonError(f"the horizon must be at least one step, got {self.horizon_steps}")
        if not self.blend_s >= 0.0:
            raise RecedingHorizonError(f"blend_s must be >= 0 s, got {self.blend_s}")
        if not self.slip_limit > 0.0 or not self.monitor_period_s > 0.0:
            raise RecedingHorizonError("slip_limit and monitor_period_s must be > 0")
        if not (self.force_ratio_share >= 0.0 and 0.0 < self.force_load_share <= 1.0 and self.force_window_s > 0):
            raise RecedingHorizonError("force_ratio_share must be >= 0, force_load_share in (0, 1], "
                                       "force_window_s > 0 s")
        if not (self.halt_hold_s > 0 and self.halt_lead_s >= 0 and self.min_blend_s > 0):
            raise RecedingHorizonError("halt_hold_s and min_blend_s must be > 0 s, halt_lead_s >= 0 s")
        if self.wholebody_steps is not None and self.wholebody_steps < self.horizon_steps + 1:
            raise RecedingHorizonError(f"wholebody_steps must exceed the horizon ({self.horizon_steps} steps), "
                                       f"got {self.wholebody_steps}")


@dataclass(frozen=True)
class ReplanStart:
    """Where a replan from a stance of a running segment starts."""

    q: np.ndarray  # (nq,) the configuration its whole body starts from (its first waypoint)
    at: float  # [s] on the walk's clock: the earliest it may take over
    #: the waist as executed there, which the replan's stabilization continues from (None: the
    #: robot stands still, and the replan starts at rest)
    waist: RunningWaist | None
    #: the sole the running plan lifts next ("l"/"r"), which the replan must lift first: the weight
    #: is shifting off it (None: the robot stands still, either may lift)
    lift_first: str | None = None


@dataclass
class Segment:
    """A plan in execution: its footsteps, its whole body, and when (on the walk's clock) the whole
    body's time 0 is."""

    plan: FootstepPlan
    wholebody: object  # WholeBodyResult
    offset: float  # [s]
    handed_over: int | None = None  # the stance where the next plan took over (None: it ran to its end)
    trajectory: object = None  # the executed trajectory once this plan was joined on (JointTrajectory)
    #: (first sample of ``wholebody`` it covers, (n, nq) configurations): the blend it was joined on with
    blend: tuple[int, np.ndarray] | None = None
    joined_at: float | None = None  # [s] on the walk's clock: its seam (None: the walk's first plan)

    def replan_from(self, k: int) -> "ReplanStart":
        """Where a replan from stance ``k`` starts: stance k's first optimizer waypoint at its start,
        as the whole body was planned, with the waist as executed there (its stabilization moves
        it) and the neck too (the gaze moves it); for a halted robot (``hold_plan``), its posture
        once it stands still (the hold's midstance: it has shifted its weight to the middle by
        then), at rest."""
        body = self.executed_body()
        if "halt" not in self.plan.extra:
            t = self.stance_start(k)
            i = nearest_sample(body.times, t - self.offset)
            velocity = velocity_at(body.q[:, :2], i, float(body.times[1] - body.times[0]))
            q = self.wholebody.waypoints[2 * k].copy()
            names = self.wholebody.trajectory.joint_names  # q = base (7) + these
            head = [7 + names.index(j) for j in NECK_JOINTS if j in names]
            q[head] = body.q[i, head]  # the head as it looks there (wholebody/gaze.py)
            return ReplanStart(q, t, RunningWaist(body.q[i, :2].copy(), velocity), next_lift(self.plan.stances, k))
        t = self.offset + float(self.wholebody.waypoint_times[min(1, len(self.wholebody.waypoint_times) - 1)])
        i = nearest_sample(body.times, t - self.offset)
        return ReplanStart(body.q[i], t, None)

    def executed_body(self):
        """The whole body as executed: ``wholebody`` with its first samples replaced by the blend
        it was joined on with (what a later seam inside that blend must start from)."""
        if self.blend is None:
            return self.wholebody
        i, q = self.blend
        full = self.wholebody.q.copy()
        full[i:i + len(q)] = q
        return SimpleNamespace(times=self.wholebody.times, q=full, soles=self.wholebody.soles)

    def stance_start(self, k: int) -> float:
        """[s] on the walk's clock: when stance ``k`` begins."""
        return self.offset + float(self.wholebody.waypoint_times[2 * k])

    def quantile_under(self, foot: str, now: float) -> float:
        """``quantile_under`` in this segment at ``now`` [s] on the walk's clock."""
        return quantile_under(self.plan.stances, [self.stance_start(k) for k in range(len(self.plan.stances))],
                              foot, now)


def quantile_under(stances, starts, foot: str, now: float) -> float:
    """The quantile Q a plan counted on under ``foot`` ("l"/"r") in the one of ``stances`` (beginning
    at ``starts`` [s]) that runs at ``now``; inf where that stance has the foot in the air or Q was
    not evaluated."""
    placement = stances[running_stance(starts, now)].contacts().get(foot)
    return math.inf if placement is None else float(placement.friction)


def monitor_alarms(soles: dict[str, tuple[int, float, float]], quantile: Callable[[str], float], now: float,
                   params: RecedingHorizonParams) -> list["Alarm"]:
    """What the execution monitor sees in ``soles`` ({foot: (touch-down, slip [m], held force
    ratio or NaN)}, as ``Executor`` or a robot's contact estimator reports them): each loaded sole
    that slid past ``params.slip_limit`` since its touch-down, and each whose held force ratio
    reached ``params.force_ratio_share`` of the Q the running plan counted on under it
    (``quantile(foot)``)."""
    out = [Alarm(now, "slip", s, n, d, params.slip_limit) for s, (n, d, _) in soles.items() if d > params.slip_limit]
    if params.force_ratio_share > 0.0:
        for s, (n, _, ratio) in soles.items():
            if np.isfinite(ratio):
                limit = params.force_ratio_share * quantile(s)
                if ratio >= limit:
                    out.append(Alarm(now, "force", s, n, ratio, limit))
    return out


@dataclass
class StoodSoles:
    """The friction demand each sole held while the robot stood after a halt, kept until that sole
    lifts: a force alarm on it counts only above that demand.

    A halt is the answer to a force alarm, and once the robot stands it can do nothing more
    about the soles it stands on: alarming on what they hold standing only halts it again where it
    stands. A sole's held ratio counts from its touch-down (on a robot, from the walk that started
    there), so the walk planned on from a halt started with the standing demand in it; when that
    reached the limit (a CI run: 0.18 against 0.178 on ceramic), each restarted walk alarmed in
    its first double support and halted again, 106 times. The demand a walk adds to a sole that
    has not lifted yet (the first step's stance sole carrying the whole weight) is still watched:
    it counts once it exceeds the standing one."""

    held: dict[str, float] = field(default_factory=dict)  # {foot: largest held ratio while standing}
    standing: bool = False  # no sole has lifted since the robot stood

    def stand(self) -> None:
        """The robot stands (a halt's hold has begun); repeated calls while it stands change nothing."""
        if not self.standing:
            self.standing, self.held = True, {"l": 0.0, "r": 0.0}

    def observe(self, soles: dict[str, tuple[bool, float]]) -> None:
        """``soles``: {foot: (loaded, held force ratio or NaN)} now. A sole that is not loaded has
        lifted: it is watched like any other from its next touch-down on."""
        for foot, (loaded, ratio) in soles.items():
            if foot not in self.held:
                continue
            if not loaded:
                del self.held[foot]
                self.standing = False
            elif self.standing and np.isfinite(ratio):
                self.held[foot] = max(self.held[foot], float(ratio))

    def keep(self, alarms: list["Alarm"]) -> list["Alarm"]:
        """``alarms`` without the force alarms on what a sole held standing."""
        return [a for a in alarms if a.kind != "force" or a.value > self.held.get(a.foot, -math.inf)]


def next_lift(stances, k: int) -> str | None:
    """The sole that lifts after double support ``k`` of ``stances`` ("l"/"r"), None if none does
    (the plan ends there, standing)."""
    if k + 1 >= len(stances) or not stances[k].double_support:
        return None
    nxt = stances[k + 1]
    return "l" if nxt.left is None else "r" if nxt.right is None else None


def kept_sole_friction(stances, starts, now: float, k: int) -> tuple[float, float]:
    """(left, right): for each sole that is down at ``now`` and stays where it is through double
    support ``k`` of ``stances`` (``starts``: each stance's start on the same clock), the Q the
    running plan counted on under it; 0.0 (unknown: the planner reads the map) for a sole in the
    air at ``now``, or that lands elsewhere before ``k``. FootstepPlanner.plan's ``stood_friction``
    for a replan from ``k``.

    Why: the robot stands on that sole, and a halted robot's stop replan already takes its plan's
    Q (``stood_friction``): the camera sees around a sole at best. Walking replans read the map
    instead, so the two disagreed. In a live towel walk (2026-12-24) the stop replan after a halt
    planned on, the first seam replan after it, with that sole still down, read the towel's
    border into it (Q 0) and halted the robot again: 9 halts, and the walk ended short. A sole
    that came down on ground that changed after its plan read it (a towel fallen just before it
    landed) keeps that stale Q here as after a halt: the monitor's slip and force alarms are what
    catch that sole."""
    c = int(np.searchsorted(np.asarray(starts, float), now + 1e-9, side="right")) - 1
    out = []
    for side in ("left", "right"):
        down = stances[c].contacts().get(side[0]) if 0 <= c <= k < len(stances) else None
        kept = down is not None and all(
            (f := stances[i].contacts().get(side[0])) is not None
            and abs(f.x - down.x) < 1e-6 and abs(f.y - down.y) < 1e-6 and abs(f.yaw - down.yaw) < 1e-6
            for i in range(c, k + 1))
        q = stances[k].contacts()[side[0]].friction if kept else 0.0
        out.append(float(q) if kept and 0.0 < q < math.inf else 0.0)
    return out[0], out[1]


def answer_to_broken_step(stances, starts, now: float, broken: int, regular: int | None,
                          lead: float) -> tuple[str, int | None]:
    """What a walking robot does when the map check (planning/plan_check.py) finds that the step
    from stance ``broken`` of ``stances`` (beginning at ``starts``) no longer holds on the newest
    map: ("leave", None) when the next seam's replan takes over at or before that stance
    (``regular``; None: no replan is to come), since it plans on a newer map still; ("replan", k)
    from the first double support before the broken step that begins at least ``lead`` s after
    ``now``; ("halt", None) when there is none. Why the lead: the footstep and whole-body planners
    both plan a replan before it can be joined on, and from a double support 0.5 s ahead the join
    came too late (live, 2026-12-24), so the robot walked onto the towel; a halt stops it in the
    first double support it still can."""
    if regular is not None and regular <= broken:
        return "leave", None
    k = next_seam_in(stances, starts, now + lead, 0)
    if k is None or k > broken:
        return "halt", None
    return "replan", k


def both_soles_until(segment: "Segment", k: int) -> float:
    """[s] on the walk's clock: until when double support ``k`` surely holds both soles still: its
    midstance (after it the trajectory heads for the next stance's lift-off), or the trajectory's
    end for the plan's last stance. Blends that must hold both soles end by then."""
    wt = segment.wholebody.waypoint_times
    if 2 * k + 2 < len(wt):
        return segment.offset + float(wt[2 * k + 1])
    return segment.offset + float(segment.wholebody.times[-1])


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
    #: "seam": the robot reached the last seam; "slip": the monitor saw a sole slide; "force": it saw
    #: a force ratio near Q and the robot could not halt; "stop": the
    #: running plan was cut short and ends with the robot standing (replans before it failed)
    trigger: str = "seam"

    def as_dict(self) -> dict:
        return {"trigger": self.trigger, "time_s": self.time_s, "seam_s": self.seam_s, "stance": self.stance,
                "found": self.found, "spliced": self.spliced, "reason": self.reason, "n_stances": self.n_stances,
                "planning_wall_s": self.planning_wall_s, "late": self.late}


@dataclass(frozen=True)
class Alarm:
    """What the execution monitor saw: a sole that slid, or one whose friction demand neared Q."""

    time_s: float  # [s] walk clock
    kind: str  # "slip" | "force"
    foot: str  # "l" | "r"
    touchdown: int  # which touch-down of that foot (from 1)
    value: float  # the slip [m], or the held force ratio
    limit: float  # what it crossed: slip_limit [m], or force_ratio_share * Q

    def as_dict(self) -> dict:
        return {"time_s": self.time_s, "kind": self.kind, "foot": self.foot, "touchdown": self.touchdown,
                "value": self.value, "limit": self.limit}


@dataclass
class RecedingWalk:
    """What the walk did: the execution, the plans that ran (in order, each from its seam), the
    replans and the stitched trajectory."""

    report: ExecutionReport
    segments: list[Segment]
    replans: list[Replan] = field(default_factory=list)
    trajectory: object = None  # JointTrajectory executed
    #: (when asked [s], where the robot stops [s] or None, why not "") for each halt (a failed
    #: replan, or a force alarm)
    halts: list[tuple[float, float | None, str]] = field(default_factory=list)
    alarms: list[Alarm] = field(default_factory=list)  # what the execution monitor saw, in order

    @property
    def late_plans(self) -> int:
        return sum(r.late for r in self.replans)

    def executed(self) -> tuple[FootstepPlan, list[tuple[float, float]], list[float]]:
        """The stances walked, in order (each plan's from its seam up to where the next took over),
        as one plan, with each stance's window on the walk's clock and its whole body's f_RCOF
        there: what the one-shot run judges its contacts by. Cost and ε are the first plan's (the
        later ones each priced only the walk from their seam)."""
        stances, windows, rcof = [], [], []
        for seg in self.segments:
            n = len(seg.plan.stances) if seg.handed_over is None else seg.handed_over
            for k in range(n):
                end = seg.stance_start(k + 1) if k + 1 < len(seg.plan.stances) else np.inf
                stances.append(seg.plan.stances[k])
                windows.append((seg.stance_start(k), end))
                rcof.append(seg.wholebody.stance_rcof(k))
        first = self.segments[0].plan
        plan = FootstepPlan(True, tuple(stances), first.cost, first.epsilon,
                            sum(s.plan.expansions for s in self.segments),
                            sum(s.plan.planning_time_s for s in self.segments))
        return plan, windows, rcof


#: replan(stance to start from, where its whole body starts, walk time) -> (plan, whole body) or a reason
ReplanFn = Callable[[PlannedStance, ReplanStart, float], "tuple[FootstepPlan, object] | str"]


class CapsBesides:
    """A friction memory's caps (planning/terrain.FrictionCapSource) everywhere but under the soles
    the robot stands on when it replans: it is there already and must step off. A slip it just
    felt there caps that place below any step the tables hold, which would leave no plan at all;
    every other placement, the slipped place included once the robot has left it, reads the caps."""

    def __init__(self, source, soles: list[FootPose], sole: tuple[float, float], margin: float = 0.02) -> None:
        self.source, self.soles, self.sole, self.margin = source, soles, sole, margin

    def friction_caps(self, xy: np.ndarray, probabilities: np.ndarray | None, eta: float) -> np.ndarray:
        caps = np.array(self.source.friction_caps(xy, probabilities, eta), dtype=float)
        for foot in self.soles:
            caps[foot.covers(xy, self.sole, self.margin)] = np.inf
        return caps


def _double_supports(stances, first: int = 1):
    """(k, footsteps completed since stance ``first - 1``) for each double support k from ``first``
    to the last but one: a footstep is completed where a double support follows a single one."""
    steps = 0
    for k in range(first, len(stances) - 1):
        was, this = stances[k - 1], stances[k]
        if this.double_support:
            steps += not was.double_support
            yield k, steps


def truncated(plan: FootstepPlan, steps: int | None) -> FootstepPlan:
    """``plan`` up to the double support ``steps`` footsteps on (the robot stops there unless a
    later plan takes over), marked ``extra["truncated_from"]``; the plan itself when it is no longer."""
    if steps is None:
        return plan
    for k, done in _double_supports(plan.stances):
        if done >= steps:
            return replace(plan, stances=plan.stances[:k + 1],
                           extra={**plan.extra, "truncated_from": len(plan.stances)})
    return plan


def next_seam(segment: Segment, now: float, horizon_steps: int) -> int | None:
    """The stance where the next plan takes over: the double support ``horizon_steps`` footsteps
    after the stance running at ``now``, strictly after ``now`` and before the plan's last stance
    (there is nothing left to replan at the goal); None when there is none."""
    stances = segment.plan.stances
    return next_seam_in(stances, [segment.stance_start(k) for k in range(len(stances))], now, horizon_steps)


def running_stance(starts, now: float) -> int:
    """The stance running at ``now``: the last of those beginning at ``starts`` [s] that has begun
    (0 before the first)."""
    return max((k for k in range(len(starts)) if starts[k] <= now + 1e-9), default=0)


def next_seam_in(stances, starts, now: float, horizon_steps: int) -> int | None:
    """``next_seam`` for stances beginning at ``starts`` [s] (any clock ``now`` is on): what the
    ROS mission, which knows the running trajectory only by its timetable, asks too."""
    current = running_stance(starts, now)
    for k, steps in _double_supports(stances, current + 1):
        if steps >= horizon_steps and starts[k] > now + 1e-9:
            return k
    return None


def stance_starts(timings, t0: float = 0.0) -> list[float]:
    """[s] when each stance begins, for stances timed (Δt, Δt') back to back from ``t0``."""
    out, t = [], float(t0)
    for dt, dt2 in timings:
        out.append(t)
        t += float(dt) + float(dt2)
    return out


def timings_of(wholebody) -> list[tuple[float, float]]:
    """Each stance's (Δt, Δt') as the whole-body trajectory executes it (its waypoint times: the
    start and the midstance of each stance; the last one's Δt' is 0: the trajectory holds it)."""
    wt = [float(t) for t in wholebody.waypoint_times]
    n = len(wt) // 2  # two waypoints a stance
    return [(wt[2 * k + 1] - wt[2 * k] if 2 * k + 1 < len(wt) else 0.0,
             wt[2 * k + 2] - wt[2 * k + 1] if 2 * k + 2 < len(wt) else 0.0) for k in range(n)]


def _sample_at_or_after(segment: Segment, t: float) -> float:
    """[s] on the walk's clock: the first sample of ``segment``'s whole body at or after ``t``."""
    dt = float(segment.wholebody.times[1] - segment.wholebody.times[0])
    return segment.offset + np.ceil((t - segment.offset) / dt - 1e-9) * dt


def seam_time(segment: Segment, k: int) -> float:
    """[s] on the walk's clock: where a plan from stance ``k`` of ``segment`` takes over (the start
    of stance k, on a sample of the running trajectory, where the stitch joins)."""
    local = segment.wholebody.times
    i = nearest_sample(local, segment.replan_from(k).at - segment.offset)
    return segment.offset + float(local[i])


def join(base, segment: Segment, k: int, plan: FootstepPlan, wholebody, blend_s: float, ik,
         earliest: float | None = None, min_blend_s: float = 0.05) -> Segment:
    """The segment of ``plan`` (its whole body planned from ``segment``'s waypoint at stance ``k``)
    taking over at ``seam_time(segment, k)``, or at ``earliest`` if that is later but still inside
    that double support, before its midstance, with ``min_blend_s`` to spare (a replan ready late:
    the double support lasts longer). Its ``trajectory`` is the walk's so far (``base``) stitched
    to it: over ``blend_s`` the waist and upper body go from the old trajectory to the new one, and
    the legs follow the new plan's soles (both soles agree at the seam; after it the feet, swing
    included, do what the new plan says).

    The new whole body's stabilization continues the running waist (``Segment.replan_from``), so
    both meet at the seam in position and velocity; the blend smooths what else differs (posture,
    a late join). Started at rest instead, after a slow step the new waist lay 2-4 cm off, and a
    0.25 s blend with both trajectories' soles made a recorded live lab_cloth replan fall 4 s later.
    Raises StitchError or LegIKError when they cannot be joined."""
    seam = seam_time(segment, k)
    end = both_soles_until(segment, k)
    if earliest is not None and earliest > seam:
        seam = _sample_at_or_after(segment, earliest)
        if not segment.plan.stances[k].double_support or seam + min_blend_s > end:
            raise StitchError(f"stance {k} is over by {seam - end + min_blend_s:.2f} s: the robot has walked on")
    # a halted robot stands still: the new plan joins on from its own start at rest (its stabilizer
    # prepares the first step while standing); a walking one from its first stance
    start = 0.0 if "halt" in segment.plan.extra else float(wholebody.waypoint_times[0])
    nxt = Segment(plan, wholebody, seam - start, joined_at=seam)
    blended: list = []
    nxt.trajectory = stitch(base, segment.executed_body(), segment.offset, wholebody, seam, start, blend_s, ik,
                            blended=blended, soles_from="new")
    nxt.blend = tuple(blended)
    return nxt


def hold_plan(stance: PlannedStance, hold_s: float, was: FootstepPlan | None = None,
              settle_s: float = 0.6) -> FootstepPlan:
    """A plan of one double support where a halted robot stands: ``settle_s`` [s] to shift its
    weight to the middle, then held to ``hold_s`` in all. It is marked ``extra["halt"]`` and cut
    (``truncated_from``): the walk goes on only if a replan joins on."""
    settle = min(settle_s, hold_s)
    return FootstepPlan(True, (replace(stance, timing=(settle, hold_s - settle)),), 0.0, 1.0, 0, 0.0,
                        extra={"halt": True, "truncated_from": len(was.stances) if was is not None else 1})


def halt(base, segment: Segment, now: float, stand, ik, params: RecedingHorizonParams = RecedingHorizonParams()
         ) -> Segment | str:
    """The robot stopping in the first double support of ``segment`` it can still stop in (joined
    ``params.halt_lead_s`` from ``now``, before that double support's midstance), or the reason it
    cannot. ``stand(plan, q)``: the whole body of a ``hold_plan`` from configuration ``q`` (a
    WholeBodyResult, or a reason). It is planned from the running trajectory's own (stabilized)
    posture at the double support's midstance, and blended in over ``params.halt_blend_s`` with
    both soles held down (``stitch(soles_from="new")``): the robot slows from the way it was
    going to rest, then stands (``params.halt_hold_s``).

    Measured on straight and lab walks, every other way tipped the robot over: planned from the
    double support's first optimizer waypoint (what replans start from), it reversed its weight
    shift within a quarter second; from the midstance optimizer waypoint, the waist swung sideways
    to the optimizer's posture; blended only up to the midstance (where the old trajectory starts
    to lift a sole), it had 0.15 s to stop the body's sideways motion.

    Halting needs no footstep planning: it is quick enough to come before the next footstep,
    which makes it the safe answer to a replan that failed because the ground ahead turned out
    unusable."""
    if "halt" in segment.plan.extra:
        return "the robot is halted already"
    earliest = now + params.halt_lead_s
    dt = float(segment.wholebody.times[1] - segment.wholebody.times[0])
    for j, st in enumerate(segment.plan.stances):
        end = both_soles_until(segment, j) if st.double_support else -np.inf
        if not st.double_support or end <= earliest + params.min_blend_s:
            continue
        seam = _sample_at_or_after(segment, max(earliest, segment.stance_start(j)))
        if seam + params.min_blend_s > end or seam > base.duration:
            continue
        held = hold_plan(st, params.halt_hold_s, segment.plan)
        body = segment.executed_body()
        mid = int(round((both_soles_until(segment, j) - segment.offset) / dt))
        standing = stand(held, body.q[min(mid, len(body.q) - 1)])
        if isinstance(standing, str):
            return standing
        nxt = Segment(held, standing, seam, joined_at=seam)
        blended: list = []
        try:
            nxt.trajectory = stitch(base, body, segment.offset, standing, seam, 0.0, params.halt_blend_s, ik,
                                    blended=blended, soles_from="new")
            nxt.blend = tuple(blended)
        except (StitchError, LegIKError) as exc:
            return f"cannot stop in stance {j}: {exc}"
        segment.handed_over = j
        return nxt
    return "no double support is left to stop in"


def _alarms(executor: Executor, running: Segment, params: RecedingHorizonParams, stood: StoodSoles) -> list[Alarm]:
    """What the monitor sees now: each loaded sole that slid past ``params.slip_limit`` since its
    touch-down, and each whose held force ratio reached ``params.force_ratio_share`` of the Q that
    ``running`` counted on under it (beyond what it held standing after a halt: ``stood``)."""
    now, soles = executor.time, sole_states(executor, params)
    stood.observe({s: (executor.loaded(s), ratio) for s, (_, _, ratio) in soles.items()})
    return stood.keep(monitor_alarms(soles, lambda foot: running.quantile_under(foot, now), now, params))


def sole_states(executor: Executor, params: RecedingHorizonParams) -> dict[str, tuple[int, float, float]]:
    """{foot: (touch-down, slip [m], held force ratio or NaN)} as the executor measures them now
    (``monitor_alarms``' input; the sim node publishes them)."""
    slips = executor.loaded_slip()
    ratios = executor.loaded_ratio(params.force_load_share, params.force_window_s)
    return {s: (n, d, ratios[s][1]) for s, (n, d) in slips.items()}


def walk(executor: Executor, plan: FootstepPlan, wholebody, replan: ReplanFn, ik,
         params: RecedingHorizonParams = RecedingHorizonParams(), settle: float = 1.0,
         on_step: Callable[[float], None] | None = None,
         on_alarm: Callable[["RecedingWalk", ExecutionReport], None] | None = None,
         stand: Callable[[FootstepPlan, np.ndarray], object] | None = None) -> RecedingWalk:
    """Execute ``plan``'s ``wholebody`` trajectory, replanning at each seam (module docstring);
    ``ik``: the robot's LegIK (the blends solve the legs). With ``stand`` (see ``halt``) and
    ``params.halt_on_failure``, a replan that fails halts the robot in the first double support it
    can still stop in, and the next replan is made from there at once (trigger "stop").

    The execution is monitored (``RecedingWalk.alarms``), and each alarm first calls
    ``on_alarm(walk so far, execution report so far)`` (the caller feeds the friction memory):
    - a loaded sole drifting more than ``params.slip_limit`` since it touched down: the robot plans
      again from the next double support, where the new plan takes over instead of the one made
      before the slip (it does not halt: standing on the sole that slid, it slid on);
    - a loaded sole whose held force ratio reaches ``params.force_ratio_share`` of the Q its plan
      counted on there: the robot halts in the next double support it can stop in (with
      ``stand``; else it replans as after a slip) and plans on from there standing.
    Once per touch-down and kind; after a halt, a sole that has not lifted since the robot stood
    alarms only on more than it held standing (``StoodSoles``)."""
    out = RecedingWalk(report=None, segments=[Segment(plan, wholebody, 0.0)])  # type: ignore[arg-type]
    running = out.segments[0]
    base = wholebody.trajectory  # the trajectory as it was when ``running`` took over
    executor.begin(base, settle=settle, on_step=on_step)
    dt = executor.world.robot_config.simulation.time_step
    chunk = max(1, int(round(params.monitor_period_s / dt)))
    first = next_seam(running, 0.0, params.horizon_steps)
    # the first plan was made from this very view: it serves up to the first seam, and the first
    # replan is made when the robot gets there, for the seam after; each later one when the robot
    # reaches the seam the previous replan was for
    when = None if first is None else running.stance_start(first)
    pending: Segment | None = None  # takes over at ``when``
    alarmed: set[tuple[str, str, int]] = set()  # (kind, foot, touch-down) that already raised an alarm
    stood = StoodSoles()  # what the soles held standing after the last halt (``StoodSoles``)
    stand_at: float | None = None  # [s] when the robot will stand in the halt it is coming to

    def stop(now: float, trigger: str) -> bool:
        """After a failed replan: halt (``halt``) if asked to; True when the robot will stop. Not
        after a slip: the next double support keeps the sole that slid, and standing there it slid
        on (wet_ceramic: 26 mm, then a fall), while stepping on took it off that ground safely."""
        nonlocal pending, when, stand_at
        if stand is None or trigger == "slip" or (trigger != "force" and not params.halt_on_failure):
            return False
        made = halt(base, running, now, stand, ik, params)
        if isinstance(made, str):
            out.halts.append((now, None, made))
            return False
        executor.splice(made.trajectory)
        pending, when, stand_at = made, made.offset, made.stance_start(0)
        out.halts.append((now, made.offset, ""))
        return True

    def plan_at(k: int, now: float, trigger: str) -> bool:
        """Plan from stance ``k`` of the running plan; True when the new plan was joined on."""
        nonlocal pending, when
        seam = seam_time(running, k)
        if seam <= now + 1e-9:  # the robot is there already: a plan can only take over ahead of it
            return False
        t0 = time.perf_counter()
        made = replan(running.plan.stances[k], running.replan_from(k), now)
        wall = time.perf_counter() - t0
        late = wall > seam - now
        if isinstance(made, str):
            out.replans.append(Replan(now, seam, k, False, False, made, 0, wall, late, trigger=trigger))
            return stop(now, trigger)
        new_plan, new_wb = made
        try:
            nxt = join(base, running, k, new_plan, new_wb, params.blend_s, ik)
        except (StitchError, LegIKError) as exc:
            out.replans.append(Replan(now, seam, k, True, False, f"cannot join the new plan: {exc}",
                                      len(new_plan.stances), wall, late, trigger=trigger))
            return stop(now, trigger)
        joined = nxt.trajectory
        executor.splice(joined)
        pending, when = nxt, seam
        running.handed_over = k
        out.replans.append(Replan(now, seam, k, True, True, "", len(new_plan.stances), wall, late, new_plan,
                                  trigger=trigger))
        return True

    while not executor.finished:
        if when is not None and executor.time >= when - 1e-9:  # at a seam: its plan takes over
            if pending is not None:
                running, base, pending = pending, pending.trajectory, None
                out.segments.append(running)
            k = next_seam(running, executor.time, params.horizon_steps)
            trigger = "seam"
            last = len(running.plan.stances) - 1
            if (k is None and "truncated_from" in running.plan.extra
                    and running.stance_start(last) > executor.time + 1e-9):
                k, trigger = last, "stop"  # the robot will stop at the end of this cut plan: plan on from there
            when = None
            if k is not None and not plan_at(k, executor.time, trigger) \
                    and running.stance_start(k) > executor.time + 1e-9:
                when = running.stance_start(k)  # no new plan: the running one goes on to its next seam
            continue
        steps = chunk if when is None else max(1, min(chunk, int(np.ceil((when - executor.time) / dt - 1e-9))))
        executor.advance(steps)
        if executor.finished:
            continue
        if stand_at is not None and executor.time >= stand_at - 1e-9:
            stood.stand()
            stand_at = None
        alarms = [a for a in _alarms(executor, running, params, stood) if (a.kind, a.foot, a.touchdown) not in alarmed]
        if not alarms:
            continue
        alarmed.update((a.kind, a.foot, a.touchdown) for a in alarms)
        out.alarms.extend(alarms)
        if on_alarm is not None:
            on_alarm(out, executor.report())
        trigger = "slip" if any(a.kind == "slip" for a in alarms) else "force"
        if trigger == "force" and stop(executor.time, "force"):
            continue  # halting: the robot plans on once it stands
        k = next_seam(running, executor.time, 0)  # the next double support
        if k is not None and (when is None or running.stance_start(k) <= when + 1e-9):
            # a new plan from there takes over instead of the one made before the alarm (joined on
            # ``base``, it replaces that one's splice); if none is found, that one stays
            kept = pending, when
            if not plan_at(k, executor.time, trigger):
                pending, when = kept
                if when is None:
                    when = running.stance_start(k)
    out.report = executor.report()
    out.trajectory = base if pending is None else pending.trajectory
    return out

