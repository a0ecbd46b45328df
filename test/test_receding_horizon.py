"""The receding horizon's bookkeeping (receding_horizon.py): where the next plan takes over, and
its parameters. The walks themselves are in test_run_scenario.py."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from friction_walk.receding_horizon import (RecedingHorizonError, RecedingHorizonParams, Segment, kept_sole_friction,
                                            next_seam)
from friction_walk.wholebody.plans import straight_plan


def _segment(steps: int, offset: float = 0.0) -> Segment:
    """A straight plan of ``steps`` steps whose stance k starts at k seconds (its whole body's clock)."""
    plan = straight_plan(steps)
    times = np.repeat(np.arange(len(plan.stances), dtype=float), 2) + np.tile([0.0, 0.5], len(plan.stances))
    return Segment(plan, SimpleNamespace(waypoint_times=times), offset)


def test_the_next_seam_is_the_double_support_a_horizon_of_steps_on():
    seg = _segment(4)  # DS SS DS SS DS SS DS SS DS: stances 0..8, double supports at even indices
    assert next_seam(seg, 0.0, 1) == 2 and next_seam(seg, 0.0, 2) == 4
    assert next_seam(seg, 2.0, 1) == 4  # from a seam: one step further
    assert next_seam(seg, 2.3, 1) == 4 and next_seam(seg, 2.3, 0) == 4  # the next double support
    assert next_seam(seg, 6.0, 1) is None  # only the goal is left: nothing to replan
    assert next_seam(_segment(4, offset=10.0), 12.0, 1) == 4  # on the walk's clock


def _with_friction(plan):
    """``plan`` with each sole's Q set to a value that names its stance and side (0.4x left, 0.6x right)."""
    from dataclasses import replace

    return [replace(st, left=st.left and replace(st.left, friction=0.4 + 0.01 * k),
                    right=st.right and replace(st.right, friction=0.6 + 0.01 * k))
            for k, st in enumerate(plan.stances)]


def test_a_replan_knows_the_q_of_the_soles_that_stay_down_until_its_start_and_only_those():
    stances = _with_friction(straight_plan(4))  # DS SS DS SS ...: stance k starts at k s
    starts = np.arange(len(stances), dtype=float)
    lifts = [("l" if st.left is None else "r") for st in stances[1::2]]
    down = {"l": 0, "r": 1}
    # at 0.5 s (double support 0), a replan from double support 2: the sole that does not lift in
    # stance 1 stays down, the other lands anew in stance 2 (read from the map)
    keep = kept_sole_friction(stances, starts, 0.5, 2)
    stays = "r" if lifts[0] == "l" else "l"
    assert keep[down[stays]] == pytest.approx((0.4 if stays == "l" else 0.6) + 0.02) and keep[1 - down[stays]] == 0.0
    # in the single support (1.5 s) the lifted sole is in the air: unknown, the stance sole is known
    keep = kept_sole_friction(stances, starts, 1.5, 2)
    assert keep[down[stays]] > 0.0 and keep[1 - down[stays]] == 0.0
    # two steps on, both soles move before stance 4: nothing known
    assert kept_sole_friction(stances, starts, 0.5, 4) == (0.0, 0.0)
    # standing in double support 2, a replan from it keeps both; before the plan starts, nothing
    assert kept_sole_friction(stances, starts, 2.2, 2) == pytest.approx((0.42, 0.62))
    assert kept_sole_friction(stances, starts, -1.0, 2) == (0.0, 0.0)


def test_a_timetable_of_the_whole_body_timings_gives_the_same_seams():
    """The ROS mission knows the running trajectory by its stances' (Δt, Δt') only."""
    from friction_walk.receding_horizon import next_seam_in, stance_starts, timings_of

    seg = _segment(4, offset=3.0)
    starts = stance_starts(timings_of(seg.wholebody), t0=seg.stance_start(0))
    assert starts == pytest.approx([seg.stance_start(k) for k in range(len(seg.plan.stances))])
    for now in (0.0, 3.0, 5.0, 5.3, 9.5, 11.0):
        for h in (0, 1, 2):
            assert next_seam_in(seg.plan.stances, starts, now, h) == next_seam(seg, now, h)


def test_bad_parameters_are_refused():
    for bad in ({"horizon_steps": 0}, {"blend_s": -0.1}, {"slip_limit": 0.0}, {"force_ratio_share": -0.1},
                {"force_load_share": 0.0}, {"force_load_share": 1.5}, {"force_window_s": 0.0}):
        with pytest.raises(RecedingHorizonError):
            RecedingHorizonParams(**bad)


def test_a_plan_is_cut_at_the_double_support_a_number_of_steps_on():
    from friction_walk.receding_horizon import truncated

    plan = straight_plan(6)  # 13 stances
    cut = truncated(plan, 4)
    assert len(cut.stances) == 9 and cut.stances[-1].double_support and cut.extra["truncated_from"] == 13
    assert cut.stances == plan.stances[:9]
    assert truncated(plan, 6) is plan and truncated(plan, None) is plan  # nothing to cut
    with pytest.raises(RecedingHorizonError):
        RecedingHorizonParams(horizon_steps=2, wholebody_steps=2)


def _walks_without_a_slip(scenario, trajectory) -> None:
    """The real PyBullet robot executes ``trajectory``: no fall, no slip of 5 mm."""
    from friction_walk.sim.execution import Executor
    from friction_walk.sim.world import SimWorld

    world = SimWorld.build(scenario)
    try:
        report = Executor(world).run(trajectory, settle=1.0)
    finally:
        world.close()
    assert not report.fell, report.fall_reason
    assert report.max_slip < 0.005


@pytest.fixture(scope="module")
def straight_walk():
    """A 4-step straight walk's whole body on the lab floor, and its world (PyBullet)."""
    from friction_walk.scenario import load_scenario
    from friction_walk.wholebody.pipeline import WholeBodyPlanner

    scenario = load_scenario(Path(__file__).resolve().parents[1] / "scenarios" / "lab_wood_ceramic.yaml")
    planner = WholeBodyPlanner(scenario=scenario)
    plan = straight_plan(4)
    return scenario, planner, plan, planner.plan(plan)


@pytest.mark.parametrize("into", [0.0, 0.15])
def test_a_halt_stops_the_robot_in_the_double_support_it_is_in_without_a_fall(straight_walk, into):
    """The robot is told to stop ``into`` s after it enters the double support after its first
    step: it comes to rest there, both soles on that stance, continuous in position, and it
    does not fall or slip (the real PyBullet robot executes it)."""
    from friction_walk.model.leg_ik import LegIK
    from friction_walk.receding_horizon import halt

    scenario, planner, plan, wb = straight_walk
    seg = Segment(plan, wb, 0.0)
    now = float(wb.waypoint_times[4]) + into - 0.1  # stance 2 begins at waypoint 4; the halt comes 0.1 s later
    made = halt(wb.trajectory, seg, now, lambda held, q: planner.plan(held, q_start=q), LegIK(planner.robot))
    assert not isinstance(made, str), made
    assert made.offset == pytest.approx(now + 0.1, abs=0.006) and seg.handed_over == 2
    assert made.plan.stances[0].left == plan.stances[2].left and made.plan.stances[0].right == plan.stances[2].right
    traj = made.trajectory
    before = traj.times < made.offset - 1e-9
    assert np.allclose(traj.positions[before], [wb.trajectory.sample(t) for t in traj.times[before]], atol=1e-9)
    step = np.abs(np.diff(traj.positions, axis=0)).max()
    assert step < 0.02  # no jump anywhere (the fastest joint moves < 4 rad/s at 200 Hz)
    assert np.abs(traj.positions[-1] - traj.positions[-40]).max() < 1e-3  # at rest at the end
    _walks_without_a_slip(scenario, traj)
    assert halt(traj, made, made.offset + 0.5, None, None) == "the robot is halted already"


def test_no_halt_is_left_once_the_last_double_support_is_past_its_midstance(straight_walk):
    from friction_walk.receding_horizon import halt

    _, planner, plan, wb = straight_walk
    late = float(wb.times[-1])
    assert halt(wb.trajectory, Segment(plan, wb, 0.0), late, None, None) == "no double support is left to stop in"


def test_a_recorded_replan_that_fell_walks_when_its_stabilizer_continues_from_the_running_waist():
    """A live lab_cloth replan that fell (recorded with rosbag, test/fixtures): after a slow step the
    replan's stabilized start lay 2-3 cm and 7 cm/s from where the robot was at the seam. Its
    stabilization continued from the running waist, the two meet there, and switching to the
    replan at the seam with no blend at all walks on in PyBullet."""
    import json

    from friction_walk.model.leg_ik import LegIK
    from friction_walk.planning.footsteps import FootstepPlan
    from friction_walk.receding_horizon import seam_time
    from friction_walk.scenario import load_scenario
    from friction_walk.wholebody.pipeline import WholeBodyPlanner
    from friction_walk.wholebody.stitching import stitch

    root = Path(__file__).resolve().parents[1]
    pair = json.loads((root / "test" / "fixtures" / "lab_cloth_replan_pair.json").read_text())
    scenario = load_scenario(root / "scenarios" / f"{pair['scenario']}.yaml")
    planner = WholeBodyPlanner(scenario=scenario)
    plan, replan, k = FootstepPlan.from_json(pair["plan"]), FootstepPlan.from_json(pair["replan"]), pair["seam_stance"]
    old = planner.plan(plan)
    seg = Segment(plan, old, 0.0)
    start, seam = seg.replan_from(k), seam_time(seg, k)
    dt = float(old.times[1] - old.times[0])
    i_old = int(round(seam / dt))
    at_rest = planner.plan(replan, q_start=start.q)
    new = planner.plan(replan, q_start=start.q, running=start.waist)
    i_new = int(round(new.waypoint_times[0] / dt))
    assert np.abs(at_rest.q[i_new, :2] - old.q[i_old, :2]).max() > 0.01  # the recorded case still shows it
    np.testing.assert_allclose(new.q[i_new, :2], old.q[i_old, :2], atol=1e-6)
    joined = stitch(old.trajectory, old, 0.0, new, seam, float(new.waypoint_times[0]), 0.0, LegIK(planner.robot),
                    soles_from="new")
    _walks_without_a_slip(scenario, joined)


def test_the_monitor_alarms_on_a_slip_past_the_limit_and_a_held_ratio_near_q():
    """monitor_alarms, what both the library walk and the ROS mission act on: a slip past the
    limit; a held force ratio at or above force_ratio_share x Q; nothing where Q is unknown
    (inf), the ratio not yet held (NaN) or the force check is off."""
    from friction_walk.receding_horizon import monitor_alarms

    params = RecedingHorizonParams(slip_limit=0.005, force_ratio_share=0.9)
    q = {"l": 0.5, "r": np.inf}.__getitem__
    soles = {"l": (3, 0.001, 0.44), "r": (2, 0.006, 5.0)}
    got = monitor_alarms(soles, q, 1.5, params)
    assert [(a.kind, a.foot, a.touchdown) for a in got] == [("slip", "r", 2)]
    assert got[0].value == 0.006 and got[0].limit == 0.005 and got[0].time_s == 1.5
    soles["l"] = (3, 0.001, 0.45)  # 0.9 x 0.5
    got = monitor_alarms(soles, q, 1.6, params)
    assert [(a.kind, a.foot) for a in got] == [("slip", "r"), ("force", "l")]
    assert got[1].limit == pytest.approx(0.45) and got[1].value == 0.45
    assert [a.kind for a in monitor_alarms({"l": (3, 0.0, np.nan)}, q, 0.0, params)] == []
    off = RecedingHorizonParams(force_ratio_share=0.0)
    assert monitor_alarms({"l": (3, 0.0, 10.0)}, q, 0.0, off) == []


def test_after_a_halt_the_soles_alarm_only_on_more_than_they_held_standing():
    """The CI livelock of the live force-alarm test: standing on ceramic after a halt, the right
    sole held 0.18 against a limit of 0.178, and every walk planned on from there alarmed in its
    first double support and halted again. StoodSoles drops those alarms, still alarms on a
    stance sole whose demand grows past the standing one, and forgets a sole once it lifts."""
    from friction_walk.receding_horizon import StoodSoles, monitor_alarms

    params = RecedingHorizonParams(force_ratio_share=0.2)
    q = {"l": 0.888, "r": 0.888}.__getitem__  # limit 0.1776
    stood = StoodSoles()

    def seen(soles):  # {foot: (loaded, ratio)} -> the alarms that count
        stood.observe({f: v for f, v in soles.items()})
        return stood.keep(monitor_alarms({f: (1, 0.0, r) for f, (_, r) in soles.items()}, q, 0.0, params))

    assert [a.foot for a in seen({"l": (True, 0.18), "r": (True, 0.10)})] == ["l"]  # walking: counts
    stood.stand()  # a halt's hold began
    assert seen({"l": (True, 0.18), "r": (True, 0.10)}) == []
    assert seen({"l": (True, 0.185), "r": (True, np.nan)}) == []  # standing still: what it holds standing
    stood.stand()  # a second call while standing keeps what was held
    assert stood.held["l"] == pytest.approx(0.185)
    assert seen({"l": (True, 0.18), "r": (False, np.nan)}) == []  # the right lifts: the left stands on
    assert stood.standing is False and "r" not in stood.held
    got = seen({"l": (True, 0.25), "r": (False, np.nan)})  # the step asks more of the left: alarm
    assert [(a.foot, a.value) for a in got] == [("l", 0.25)]
    assert [a.foot for a in seen({"l": (True, 0.10), "r": (True, 0.19)})] == ["r"]  # landed anew: watched
    assert [a.kind for a in stood.keep(monitor_alarms({"l": (1, 0.01, np.nan)}, q, 0.0, params))] == ["slip"]


def test_the_quantile_under_a_foot_is_that_of_the_stance_running_then():
    from friction_walk.planning.footsteps import FootPlacement, PlannedStance
    from friction_walk.receding_horizon import quantile_under

    a, b = FootPlacement(0.0, 0.1, 0.0, friction=0.4), FootPlacement(0.0, -0.1, 0.0, friction=0.8)
    c = FootPlacement(0.1, 0.1, 0.0, friction=0.3)
    stances = [PlannedStance(a, b), PlannedStance(None, b), PlannedStance(c, b)]
    starts = [1.0, 2.0, 3.0]
    assert quantile_under(stances, starts, "l", 0.5) == 0.4  # before the first: the first
    assert quantile_under(stances, starts, "l", 2.5) == np.inf  # in the air
    assert quantile_under(stances, starts, "r", 2.5) == 0.8
    assert quantile_under(stances, starts, "l", 9.0) == 0.3


def test_a_broken_step_is_left_to_the_seams_replan_replanned_before_or_halted_for():
    """The map check's answer (receding_horizon.answer_to_broken_step) on a timetable whose stance k
    begins at k s, double supports at even k."""
    from friction_walk.receding_horizon import answer_to_broken_step

    seg = _segment(4)
    stances, starts = list(seg.plan.stances), [seg.stance_start(k) for k in range(len(seg.plan.stances))]
    # the next seam's replan takes over at 4, before the step from 5 onto 6: left to it
    assert answer_to_broken_step(stances, starts, 0.5, 5, 4, 1.0) == ("leave", None)
    assert answer_to_broken_step(stances, starts, 0.5, 4, 4, 1.0) == ("leave", None)
    # broken before the takeover: the first double support at least the lead ahead
    assert answer_to_broken_step(stances, starts, 0.5, 3, 4, 1.0) == ("replan", 2)
    assert answer_to_broken_step(stances, starts, 1.2, 3, 4, 1.0) == ("halt", None)  # 2 is 0.8 s ahead
    assert answer_to_broken_step(stances, starts, 1.2, 3, 4, 0.5) == ("replan", 2)
    assert answer_to_broken_step(stances, starts, 1.2, 5, None, 1.0) == ("replan", 4)  # no replan to come
    # nothing before the broken step is far enough ahead, or the step is the running one
    assert answer_to_broken_step(stances, starts, 2.5, 2, None, 1.0) == ("halt", None)
