"""The oracle's sampled transitions as footstep plans (paper section IV-A).

For every kind, grid pose ``rel`` of the moving sole (relative to a left stance sole) and timing
pair p, ``batch/oracle_build.py`` runs the whole lower pipeline on one short walk from
``sample_plan`` and reads f_cost / f_RCOF of the sampled stance over the time it stands for
(``WholeBodyResult.stance_window``). Each walk is a steady gait around the sampled stance —
double support, single support, double support, single support, double support, the feet
alternating, each step the mirror image of the next — so the lower levels see the transition as
they see it inside a plan:

- PLACE(rel, p): standing on the left sole (timing p), the right sole swings from the mirror
  image (-x, y, -yaw) of ``rel`` to ``rel``; then the left sole steps on.
- LIFT(rel, p): double support with the right sole at ``rel`` (timing p), the COM moving from the
  right sole (it was just stood on) to the left one, and the right sole lifted.

The other stances take ``fill_timing``.
"""

from __future__ import annotations

import math

from friction_walk.planning.footsteps import FootPlacement, FootstepPlan, PlannedStance
from friction_walk.planning.oracle_tables import LIFT, PLACE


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
