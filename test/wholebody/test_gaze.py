"""The head looking where the robot is about to step (wholebody/gaze.py, issue 22)."""

from __future__ import annotations

import numpy as np
import pytest

from friction_walk.config import ConfigError
from friction_walk.wholebody.gaze import CAMERA_FRAME, Gaze, landings
from friction_walk.wholebody.params import GazeParams
from friction_walk.wholebody.plans import straight_plan
from friction_walk.wholebody.schedule import build_schedule


@pytest.fixture(scope="module")
def looking(robot, params, five_stance_plan):
    """The whole-body planner of a walk that replans: its head looks at the steps ahead."""
    from friction_walk.wholebody.pipeline import WholeBodyPlanner
    from friction_walk.wholebody.plans import flat_scenario

    return WholeBodyPlanner(robot, params.looking_ahead(), flat_scenario(five_stance_plan))


def _axis_miss(robot, q, target) -> float:
    """[m] how far ``target`` lies from the camera's optical axis at configuration ``q``."""
    cam = robot.frame_pose(q, CAMERA_FRAME)
    d = target - cam[:3, 3]
    axis = cam[:3, 2]
    return float(np.linalg.norm(d - axis * (d @ axis)))


def test_pointing_puts_targets_around_the_robot_on_the_optical_axis(robot, looking, rng):
    gaze = Gaze(robot)
    q0 = looking.standing_start(straight_plan(1))
    targets = np.column_stack([rng.uniform(0.3, 2.0, 20), rng.uniform(-0.6, 0.6, 20), np.zeros(20)])
    angles = gaze.point_at(np.tile(q0, (20, 1)), targets)
    for a, t in zip(angles, targets):
        q = q0.copy()
        q[gaze.q_index] = a
        assert _axis_miss(robot, q, t) < 0.005, (t, a)


def _diagonal_plan(steps: int, step: float, drift: float):
    """``straight_plan`` sheared to the left: each foot ``drift`` m left per metre ahead."""
    from dataclasses import replace

    plan = straight_plan(steps, step)
    moved = lambda f: None if f is None else replace(f, y=f.y + drift * f.x)  # noqa: E731
    return replace(plan, stances=tuple(replace(s, left=moved(s.left), right=moved(s.right)) for s in plan.stances))


def test_the_head_turns_to_the_steps_ahead_slowly_and_comes_back_to_rest(robot, looking, planner):
    """Over a walk to the front left: the neck starts at the standing posture, turns left (the
    camera on the stances 0.8 m on), never faster than the cap, and is back at rest when the
    stances left are all in the standing view, by the end."""
    plan = _diagonal_plan(8, 0.15, 0.4)
    schedule = build_schedule(plan)
    q0 = looking.standing_start(plan)
    waypoints = looking.optimize(schedule, q0)[1].Q
    motion = looking.interpolate(schedule, waypoints)
    gaze = Gaze(robot)
    still = planner.interpolate(schedule, waypoints).q[:, gaze.q_index]  # gaze off (the default): held
    np.testing.assert_allclose(still, np.tile(q0[gaze.q_index], (len(still), 1)), atol=1e-12)
    neck = motion.q[:, gaze.q_index]
    times = motion.samples.times
    dt = float(times[1] - times[0])
    np.testing.assert_allclose(neck[0], q0[gaze.q_index], atol=1e-12)
    np.testing.assert_allclose(neck[-1], q0[gaze.q_index], atol=0.02)
    assert np.abs(np.diff(neck, axis=0)).max() / dt <= GazeParams().max_rate + 1e-9
    assert neck[:, 0].max() > 0.1  # it looks to the left, where the walk goes
    when, where = landings(times, motion.contacts, motion.soles)
    assert len(when) == 8
    # a second before the 4th touch-down the camera looks at the stances to come, within the lag of
    # the rate cap; the standing posture's view would miss them by 0.4 m
    i = int(np.searchsorted(times, when[3] - 1.0))
    straight = motion.q[i].copy()
    straight[gaze.q_index] = q0[gaze.q_index]
    assert min(_axis_miss(robot, motion.q[i], c) for c in where[3:]) < 0.15
    assert min(_axis_miss(robot, straight, c) for c in where[3:]) > 0.3


def test_a_standing_plan_holds_the_head(robot, looking):
    from friction_walk.planning.footsteps import FootstepPlan

    plan = straight_plan(1)
    held = FootstepPlan(True, plan.stances[:1])
    q0 = looking.standing_start(plan)
    result = looking.plan(held, q_start=q0)
    gaze = Gaze(robot)
    np.testing.assert_allclose(result.q[:, gaze.q_index], np.tile(q0[gaze.q_index], (len(result.q), 1)), atol=1e-12)


def test_bad_gaze_parameters_are_refused():
    for bad in ({"iterations": 0}, {"time_constant_s": 0.0}, {"max_rate": -1.0}):
        with pytest.raises(ConfigError):
            GazeParams(**bad)
