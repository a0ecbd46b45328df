"""Hand-made footstep plans (straight walks) for tests, benchmarks and demos of whole-body planning."""

from __future__ import annotations

from friction_walk.planning.footsteps import FootPlacement, FootstepPlan, PlannedStance
from friction_walk.scenario import Scenario, parse_scenario


def straight_plan(steps: int, step_length: float = 0.12, width: float = 0.2, x0: float = 0.0,
                  double_support: tuple[float, float] = (0.4, 0.2), single_support: tuple[float, float] = (0.25, 0.25),
                  first: str = "r") -> FootstepPlan:
    """DS, SS, DS, ... , DS: ``steps`` steps ahead along +x, each foot landing ``step_length`` [m]
    ahead of the other (the last one alongside it); feet at y = ±width/2; timings (Δt, Δt') [s]."""
    feet = {"l": FootPlacement(x0, width / 2.0, 0.0), "r": FootPlacement(x0, -width / 2.0, 0.0)}
    stances = [PlannedStance(feet["l"], feet["r"], double_support)]
    side = first
    for k in range(steps):
        other = "l" if side == "r" else "r"
        support = {other: feet[other], side: None}
        stances.append(PlannedStance(support["l"], support["r"], single_support))
        x = feet[other].x + (step_length if k < steps - 1 else 0.0)
        feet[side] = FootPlacement(x, feet[side].y, 0.0)
        stances.append(PlannedStance(feet["l"], feet["r"], double_support))
        side = other
    return FootstepPlan(True, tuple(stances))


def flat_scenario(plan: FootstepPlan, obstacles: tuple[dict, ...] = (), name: str = "flat",
                  friction: float = 1.0) -> Scenario:
    """A high-friction wooden floor around ``plan``, starting at its first stance and ending at its last;
    ``obstacles`` as in scenario files ({center, size, yaw})."""
    first, last = plan.stances[0], plan.stances[-1]
    feet = [f for s in plan.stances for f in s.contacts().values()]
    xs, ys = [f.x for f in feet], [f.y for f in feet]
    return parse_scenario({
        "name": name,
        "floor": [{"material": "wood", "x": [min(xs) - 0.6, max(xs) + 0.6], "y": [min(ys) - 0.9, max(ys) + 0.9]}],
        "true_friction": {"wood": friction},
        "obstacles": [dict(o) for o in obstacles],
        "start": {"left": first.left.as_list(), "right": first.right.as_list()},
        "goal": {"left": last.left.as_list(), "right": last.right.as_list()},
    })
