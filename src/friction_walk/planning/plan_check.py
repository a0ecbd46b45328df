"""Does the running plan still hold on the newest map? (issue 22: the world changes while the robot walks)

Why: a replan is made on the map of its instant. When the world changes just after it (a towel
reaches the map 1.7 s after it fell, a moment after the replan that led the robot beside it was
made), the steps it joined on were judged on ground that is no longer there, and the next seam's
replan comes only once the robot stands in one of them: in a stance the change boxes in, with no way
on and too late to halt before it. Checked against every new map instead, such a plan is known bad
as soon as the map shows it, while the robot can still plan again or stop before the bad step.

The steps the robot has yet to take are judged as the footstep search judged them (StanceGraph):
each sole that lands by the terrain test and its friction rule, each swing, landing box and trunk
box clear of obstacles, and each transition by the oracle at the friction the map reads now. A
transition holds while the oracle gives it the very timing it gave at the plan's Q: at a lower Q the
feasible timings are a subset of those at the planned one, so the plan's (the cheapest of the larger
set) is still the cheapest exactly when it is still feasible. The soles that are down when the check
starts keep the Q their plan read (nothing comes between a loaded sole and the floor, and the
camera sees around it at best), and so does ground the map cannot judge (no points, or too few of
the sole supported on a flat, smooth plane: the body hides the ground near the feet): only what the
map *shows* breaks a plan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from friction_walk.cloud import FrictionCloud
from friction_walk.errors import FrictionWalkError
from friction_walk.materials import MaterialTable
from friction_walk.planning.config import PlannerConfig
from friction_walk.planning.footsteps import FootPlacement, PlannedStance
from friction_walk.planning.oracle import Oracle
from friction_walk.planning.stance_graph import NONE, Placement, StanceGraph
from friction_walk.planning.terrain import FrictionCapSource, Terrain

SIDES = {"l": "left", "r": "right"}


@dataclass(frozen=True)
class SoleReading:
    """One sole of the plan as the check read it."""

    stance: int  # the first stance it is down in (index into the checked stances)
    foot: str  # "l" | "r"
    planned: float  # the Q the plan counted on (NaN: not given)
    now: float  # the Q the map reads now (the planned one where the sole is down or the map cannot judge it)
    seen: bool  # the map judged this sole (False: it was down at the start, or the map cannot see it)


@dataclass(frozen=True)
class PlanCheck:
    """``broken``: the index of the first stance whose next transition no longer holds (the robot may
    stand in it, but not go on from it as planned); None when every step still holds."""

    broken: int | None
    reason: str  # one line a person can act on ("" when nothing broke)
    soles: tuple[SoleReading, ...]


def _known(q: float) -> bool:
    return 0.0 < q < math.inf  # NaN compares False


def check_plan(cloud: FrictionCloud, stances: list[PlannedStance], oracle: Oracle, config: PlannerConfig,
               sole: tuple[float, float], blind: bool = False, materials: MaterialTable | None = None,
               caps: FrictionCapSource | None = None, margin: float = 0.6, first: int = 0) -> PlanCheck:
    """Judge the steps of ``stances`` (``stances[0]``: the stance the robot is in now, its soles
    down) on ``cloud`` (module docstring). ``blind``: the friction-blind planner's plan, judged on
    its geometry only (it reads no friction). ``margin`` [m]: the cloud is cropped to the soles'
    bounding box grown by this (the trunk box and the swings lie within it). ``first``: the index
    of ``stances[0]`` in the running plan, from which the reason numbers stances (``broken`` and
    ``SoleReading.stance`` index ``stances`` itself)."""
    if not stances:
        return PlanCheck(None, "", ())
    # each distinct placement once: (foot, pose) -> the graph's extra key
    feet: list[tuple[str, FootPlacement]] = []
    index: dict[tuple[str, float, float, float], int] = {}
    keyed: list[dict[str, int]] = []
    for s in stances:
        row = {}
        for foot, f in s.contacts().items():
            k = (foot, round(f.x, 6), round(f.y, 6), round(f.yaw, 6))
            if k not in index:
                index[k] = len(feet)
                feet.append((foot, f))
            row[foot] = index[k]
        keyed.append(row)
    xy = np.array([[f.x, f.y] for _, f in feet])
    flat = cloud.flat_valid()
    pts = flat.xyz
    near = np.all((pts[:, :2] >= xy.min(axis=0) - margin) & (pts[:, :2] <= xy.max(axis=0) + margin), axis=1)
    if not near.any():
        return PlanCheck(None, "", ())  # the map shows nothing of the way: nothing breaks the plan
    try:
        terrain = Terrain(flat.select(near), config.terrain, materials, caps)
    except FrictionWalkError:
        return PlanCheck(None, "", ())
    graph = StanceGraph(terrain, oracle, config.stance, sole, [Placement(f.x, f.y, f.yaw) for _, f in feet],
                        config.blind_friction if blind else None)
    base = graph.n_grid  # extra key of feet[i]: base + i
    readings: dict[int, SoleReading] = {}
    for i in keyed[0].values():  # down now: what its plan read, at the height the map shows if it can
        foot, f = feet[i]
        q = f.friction if _known(f.friction) else config.blind_friction
        graph.hold(base + i, q, graph.height(base + i) if graph.contact_ok(base + i) else f.z)
        readings[i] = SoleReading(0, foot, f.friction if _known(f.friction) else math.nan, q, False)

    def sole_words(foot: str, f: FootPlacement, j: int) -> str:
        return f"the {SIDES[foot]} sole of stance {first + j} at ({f.x:.2f}, {f.y:.2f})"

    last_down: dict[str, int] = {foot: i for foot, i in keyed[0].items()}  # each foot's latest placement
    for j in range(len(stances) - 1):
        now, nxt = keyed[j], keyed[j + 1]
        for foot, i in nxt.items():
            if i in readings:
                continue
            _, f = feet[i]
            key = base + i
            planned = f.friction if _known(f.friction) else math.nan
            if graph.contact_ok(key):
                readings[i] = SoleReading(j + 1, foot, planned, graph.true_friction(key), True)
            elif graph.unseen(key):
                q = planned if _known(planned) else config.blind_friction
                graph.hold(key, q, f.z)
                readings[i] = SoleReading(j + 1, foot, planned, q, False)
            else:
                readings[i] = SoleReading(j + 1, foot, planned, math.nan, True)
                return PlanCheck(j, f"the map now shows {sole_words(foot, f, j + 1)} cannot be stood on: "
                                    f"{graph.reason(key)}", tuple(readings.values()))
            if len(nxt) == 2 and foot not in now:  # a placement: the swing and the stance it makes
                why = graph.step_obstruction(base + last_down[foot] if foot in last_down else NONE, key,
                                             base + nxt["l"], base + nxt["r"])
                if why:
                    return PlanCheck(j, f"the map now shows {why} at {sole_words(foot, f, j + 1)}",
                                     tuple(readings.values()))
        for foot, i in nxt.items():
            last_down[foot] = i
        if blind or nxt == now:
            continue
        s, t = (tuple(base + row[foot] if foot in row else NONE for foot in "lr") for row in (now, nxt))
        got = graph.transition(s, t)
        involved = {*now.values(), *nxt.values()}
        planned = [readings[i].planned for i in involved]
        q_new = min(readings[i].now for i in involved)
        low = min(involved, key=lambda i: readings[i].now)
        words = (f"{sole_words(readings[low].foot, feet[low][1], readings[low].stance)} reads friction quantile "
                 f"{q_new:.2f} (the plan counted on {readings[low].planned:.2f})")
        if got is None:
            return PlanCheck(j, f"the step from stance {first + j} no longer fits the friction: {words}, below "
                                "the RCOF of even the slowest step", tuple(readings.values()))
        if all(_known(q) for q in planned):
            p = [None if k == NONE else graph.placement(k) for k in (*s, *t)]
            was = oracle.transition(p[0], p[1], p[2], p[3], min(planned))
            if was is not None and not np.allclose(was.timing, got.timing, rtol=0.0, atol=1e-9):
                return PlanCheck(j, f"the step from stance {first + j} needs a slower timing than planned: {words}, "
                                    f"below the RCOF of its planned timing", tuple(readings.values()))
    return PlanCheck(None, "", tuple(readings.values()))
