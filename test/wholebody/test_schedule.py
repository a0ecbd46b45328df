"""Waypoints of a footstep plan: times from (Δt, Δt'), contacts, support polygons, hover targets."""

from __future__ import annotations

import numpy as np
import pytest

from friction_walk.planning.footsteps import FootPlacement, FootstepPlan, PlannedStance
from friction_walk.wholebody.plans import straight_plan
from friction_walk.wholebody.schedule import ScheduleError, build_schedule, convex_polygon


def test_two_waypoints_per_stance_at_the_plan_timing():
    plan = straight_plan(2, 0.1, double_support=(0.4, 0.2), single_support=(0.3, 0.25))
    s = build_schedule(plan)
    assert len(s) == 2 * len(plan.stances) == 10
    np.testing.assert_allclose(s.times[:5], [0.0, 0.4, 0.6, 0.9, 1.15])
    assert [w.stance for w in s.waypoints] == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4]
    assert s.end_hold == 0.2


def test_com_support_drops_feet_about_to_lift_and_just_landed():
    s = build_schedule(straight_plan(2, 0.1, first="r"))
    support = [w.support for w in s.waypoints]
    # DS start: both; DS mid: only the foot that stays (left); SS: left; landing DS start: left only
    assert support[:6] == [("l", "r"), ("l",), ("l",), ("l",), ("l",), ("r",)]
    assert support[-1] == ("l", "r")
    assert s.segment_contacts[2] == ("l",) and s.segment_contacts[4] == ("l", "r")


def test_swing_foot_hovers_over_old_then_new_placement():
    s = build_schedule(straight_plan(2, 0.1, first="r"))
    assert s.waypoints[2].swing["r"][0, 3] == pytest.approx(0.0)  # lift-off above the old placement
    assert s.waypoints[3].swing["r"][0, 3] == pytest.approx(0.1)  # midstance above the new one
    assert s.swing_sides(3) == ("r",)


def test_polygon_of_two_soles_is_their_hull():
    s = build_schedule(straight_plan(1, 0.1))
    poly = s.waypoints[0].polygon
    assert poly.signed_distance(np.array([0.0, 0.0])) < 0  # between the feet
    assert poly.signed_distance(np.array([0.0, 0.2])) > 0
    square = convex_polygon(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]]))
    assert len(square.corners) == 4
    np.testing.assert_allclose(square.centroid, [0.5, 0.5])


@pytest.mark.parametrize("stances, match", [
    ((PlannedStance(FootPlacement(0, .1, 0), None, (0.3, 0.3)),), "double support"),
    ((PlannedStance(FootPlacement(0, .1, 0), FootPlacement(0, -.1, 0), (0.0, 0.3)),
      PlannedStance(FootPlacement(0, .1, 0), FootPlacement(0, -.1, 0), (0.3, 0.0))), "timing|add or remove"),
])
def test_bad_plans_are_reported(stances, match):
    with pytest.raises(ScheduleError, match=match):
        build_schedule(FootstepPlan(True, stances))


def test_no_plan_is_reported():
    with pytest.raises(ScheduleError, match="no footstep plan"):
        build_schedule(FootstepPlan(False, reason="goal unreachable"))
