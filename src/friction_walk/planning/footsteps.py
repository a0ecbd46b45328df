"""Footstep plans: the stances the footstep planner chooses and the timings the oracle gives them.

A plan alternates double support (both feet in contact) and single support (one foot). Each stance
carries the timing p = (Δt, Δt') of DESIGN.md section 1: Δt [s] from the start of the stance to its
midstance waypoint, Δt' [s] from the midstance to the start of the next stance. The whole-body
optimizer puts its two waypoints per stance at those instants.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from friction_walk.errors import FrictionWalkError


class PlanFormatError(FrictionWalkError):
    """A plan file or message that does not describe a valid plan."""


@dataclass(frozen=True)
class FootPlacement:
    """A sole on the terrain: sole-frame position [m], yaw [rad], and the friction there."""

    x: float
    y: float
    yaw: float
    z: float = 0.0
    friction: float = math.inf  # the (1-η)-quantile Q under the sole; inf = not evaluated

    def as_list(self) -> list[float]:
        return [self.x, self.y, self.yaw]


@dataclass(frozen=True)
class PlannedStance:
    left: FootPlacement | None
    right: FootPlacement | None
    timing: tuple[float, float] = (0.0, 0.0)  # (Δt, Δt') [s]

    def __post_init__(self) -> None:
        if self.left is None and self.right is None:
            raise PlanFormatError("a stance needs at least one foot in contact")
        if min(self.timing) < 0 or not all(math.isfinite(t) for t in self.timing):
            raise PlanFormatError(f"stance timing {self.timing} must be finite and >= 0")

    @property
    def double_support(self) -> bool:
        return self.left is not None and self.right is not None

    def contacts(self) -> dict[str, FootPlacement]:
        """{'l': ..., 'r': ...} of the feet in contact."""
        return {s: f for s, f in (("l", self.left), ("r", self.right)) if f is not None}


@dataclass(frozen=True)
class FootstepPlan:
    plan_found: bool
    stances: tuple[PlannedStance, ...] = ()
    cost: float = math.inf
    epsilon: float = math.inf  # suboptimality bound reached
    expansions: int = 0
    planning_time_s: float = 0.0
    reason: str = ""  # why no plan (one line a person can act on); "" when found
    extra: dict = field(default_factory=dict)  # planner-specific figures (iterations, ...)

    @property
    def duration(self) -> float:
        return sum(s.timing[0] + s.timing[1] for s in self.stances)

    def footsteps(self) -> list[tuple[str, FootPlacement]]:
        """Each distinct sole placement of the plan once, in order: ('l' | 'r', placement)."""
        seen, out = set(), []
        for s in self.stances:
            for side, f in s.contacts().items():
                key = (side, round(f.x, 3), round(f.y, 3), round(f.yaw, 3))
                if key not in seen:
                    seen.add(key)
                    out.append((side, f))
        return out

    def to_json(self) -> dict:
        """The plan.json content of DESIGN.md section 6."""
        def foot(f: FootPlacement | None):
            return None if f is None else [f.x, f.y, f.yaw]

        out = {
            "plan_found": self.plan_found,
            "stances": [{"left": foot(s.left), "right": foot(s.right), "timing": list(s.timing),
                         "friction": {k: (None if math.isinf(v.friction) else v.friction) for k, v in
                                      (("left", s.left), ("right", s.right)) if v is not None},
                         "z": {k: v.z for k, v in (("left", s.left), ("right", s.right)) if v is not None}}
                        for s in self.stances],
            "cost": self.cost if math.isfinite(self.cost) else None,
            "epsilon": self.epsilon if math.isfinite(self.epsilon) else None,
            "expansions": self.expansions,
            "planning_time_s": self.planning_time_s,
        }
        if not self.plan_found:
            out["reason"] = self.reason
        out.update(self.extra)
        return out

    @classmethod
    def from_json(cls, data: dict) -> "FootstepPlan":
        try:
            stances = []
            for s in data["stances"]:
                fr, zs = s.get("friction", {}), s.get("z", {})
                feet = {}
                for k in ("left", "right"):
                    v = s.get(k)
                    q = fr.get(k)
                    feet[k] = None if v is None else FootPlacement(float(v[0]), float(v[1]), float(v[2]),
                                                                   float(zs.get(k, 0.0)),
                                                                   math.inf if q is None else float(q))
                stances.append(PlannedStance(feet["left"], feet["right"], tuple(float(t) for t in s["timing"])))
            cost, eps = data.get("cost"), data.get("epsilon")
            return cls(bool(data["plan_found"]), tuple(stances), math.inf if cost is None else float(cost),
                       math.inf if eps is None else float(eps), int(data.get("expansions", 0)),
                       float(data.get("planning_time_s", 0.0)), str(data.get("reason", "")))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise PlanFormatError(f"not a footstep plan: {exc!r}") from None

    def save(self, path: Path) -> None:
        Path(path).write_text(json.dumps(self.to_json(), indent=2) + "\n")

    @classmethod
    def load(cls, path: Path) -> "FootstepPlan":
        try:
            return cls.from_json(json.loads(Path(path).read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            raise PlanFormatError(f"cannot read plan {path}: {exc}") from None
