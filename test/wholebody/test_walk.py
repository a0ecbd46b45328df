"""The robot walks the whole-body trajectory in PyBullet: a straight plan of 11 stances (5 steps
of 0.12 m) on a flat high-friction floor, from the standing posture to double support."""

from __future__ import annotations

import numpy as np
import pytest

from friction_walk.sim.execution import Executor
from friction_walk.sim.world import SimWorld
from friction_walk.wholebody.pipeline import WholeBodyPlanner
from friction_walk.wholebody.plans import flat_scenario, straight_plan


@pytest.fixture(scope="module")
def walk(robot, params):
    plan = straight_plan(5, 0.12)
    scenario = flat_scenario(plan)
    result = WholeBodyPlanner(robot, params, scenario).plan(plan)
    world = SimWorld.build(scenario, robot=robot)
    try:
        report = Executor(world).run(result.trajectory, settle=1.0)
    finally:
        world.close()
    return plan, result, report


@pytest.mark.slow
def test_walks_without_falling_or_slipping(walk):
    plan, result, report = walk
    assert len(plan.stances) == 11
    assert 0.8 <= sum(plan.stances[1].timing + plan.stances[2].timing) <= 1.2  # [s] per step
    assert not report.fell, report.fall_reason
    assert report.max_slip < 0.01
    assert report.times[-1] >= result.duration


@pytest.mark.slow
def test_soles_end_on_the_final_stance(robot, walk):
    plan, _, report = walk
    final = plan.stances[-1]
    for side, foot in (("l", final.left), ("r", final.right)):
        pose = robot.frame_pose(report.final_configuration, f"{side}_sole")
        assert np.hypot(pose[0, 3] - foot.x, pose[1, 3] - foot.y) < 0.05, side
        yaw = np.arctan2(pose[1, 0], pose[0, 0])
        assert abs(np.degrees(np.angle(np.exp(1j * (yaw - foot.yaw))))) < 10.0, side


@pytest.mark.slow
def test_each_foot_touched_down_where_planned(walk):
    """Every planned placement was stood on (the feet did not only end right: they stepped right)."""
    plan, _, report = walk
    for side, name in (("l", "left"), ("r", "right")):
        trace = report.feet[side]
        planned = {(getattr(s, name).x, getattr(s, name).y) for s in plan.stances if getattr(s, name) is not None}
        stood = trace.sole_xy[trace.in_contact]
        for xy in planned:
            assert np.min(np.linalg.norm(stood - np.array(xy), axis=1)) < 0.01, (side, xy)
