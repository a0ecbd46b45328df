"""Joining a replanned whole body onto the running one (wholebody/stitching.py, issue 22): the
joints continuous in position and velocity at the seam and after the blend, the soles held where
both trajectories put them while the two are blended."""

from __future__ import annotations

import numpy as np
import pytest

from friction_walk.planning.footsteps import FootstepPlan
from friction_walk.wholebody.kinematics import BatchKinematics
from friction_walk.wholebody.plans import straight_plan
from friction_walk.wholebody.stitching import StitchError, blend_configurations, smoothstep, stitch


def test_smoothstep_is_flat_at_both_ends():
    u = np.linspace(0.0, 1.0, 1001)
    w = smoothstep(u)
    d1, d2 = np.gradient(w, u), np.gradient(np.gradient(w, u), u)
    assert w[0] == 0.0 and w[-1] == 1.0 and np.all(np.diff(w) >= 0)
    assert abs(d1[0]) < 1e-3 and abs(d1[-1]) < 1e-3 and abs(d2[1]) < 0.1 and abs(d2[-2]) < 0.1


@pytest.fixture(scope="module")
def replanned(planner):
    """Four steps planned and optimized; at the double support after two of them (stance 4), the
    rest planned again as a replan does: from the old plan's optimized waypoint there."""
    old_plan = straight_plan(4, 0.12)
    old = planner.plan(old_plan)
    k = 4
    new = planner.plan(FootstepPlan(True, old_plan.stances[k:]), q_start=old.waypoints[2 * k])
    dt = float(old.times[1] - old.times[0])
    seam = float(old.times[int(round(old.waypoint_times[2 * k] / dt))])
    return old, new, seam, dt


def test_the_stitched_joints_are_continuous_in_position_and_velocity(replanned, planner):
    old, new, seam, dt = replanned
    start, blend = float(new.waypoint_times[0]), 0.25
    joined = stitch(old.trajectory, old, 0.0, new, seam, start, blend, planner.ik)
    before = joined.times < seam - 1e-9
    np.testing.assert_array_equal(joined.positions[before], old.trajectory.positions[old.times < seam - 1e-9])
    after = joined.times > seam + blend + 1e-9
    np.testing.assert_allclose(joined.positions[after], new.trajectory.positions[new.times > start + blend + 1e-9])
    assert np.allclose(np.diff(joined.times), dt)
    v = np.diff(joined.positions, axis=0) / dt
    jump = np.abs(np.diff(v, axis=0)).max(axis=1)  # per sample, the largest change of a joint's velocity
    own = max(np.abs(np.diff(np.diff(tr.positions, axis=0) / dt, axis=0)).max() for tr in (old.trajectory,
                                                                                          new.trajectory))
    for t in (seam, seam + blend):  # no step in velocity at either end of the blend
        i = int(np.argmin(np.abs(joined.times - t)))
        assert jump[i - 3:i + 3].max() <= own, (t, jump[i - 3:i + 3].max(), own)
    assert np.abs(np.diff(joined.positions, axis=0)).max() <= 1.5 * max(
        np.abs(np.diff(tr.positions, axis=0)).max() for tr in (old.trajectory, new.trajectory))


def test_a_replan_continued_from_the_running_waist_starts_where_and_as_fast_as_the_robot_goes(replanned, planner):
    """Planned with the running trajectory's waist state at the seam (``Segment.replan_from``),
    the replan's stabilized waist meets it there in position and velocity (without it, it starts
    from rest), and the stabilization still converges after the seam."""
    from friction_walk.receding_horizon import Segment

    old, _, seam, dt = replanned
    k = 4
    start = Segment(straight_plan(4, 0.12), old, 0.0).replan_from(k)
    assert start.at == pytest.approx(float(old.waypoint_times[2 * k]))
    new = planner.plan(FootstepPlan(True, straight_plan(4, 0.12).stances[k:]), q_start=start.q, running=start.waist)
    assert new.stabilized
    i_old, i_new = int(round(seam / dt)), int(round(new.waypoint_times[0] / dt))
    np.testing.assert_allclose(new.q[i_new, :2], old.q[i_old, :2], atol=1e-6)
    v_new = (new.q[i_new + 1, :2] - new.q[i_new - 1, :2]) / (2 * dt)
    v_old = (old.q[i_old + 1, :2] - old.q[i_old - 1, :2]) / (2 * dt)
    np.testing.assert_allclose(v_new, v_old, atol=1e-4)  # central differences of the continuation: O(dt²)
    np.testing.assert_allclose(start.waist.velocity, v_old, atol=1e-9)


def test_the_blend_keeps_both_soles_on_their_placements(replanned, planner, robot):
    old, new, seam, dt = replanned
    i_old, i_new = int(round(seam / dt)), int(round(new.waypoint_times[0] / dt))
    n = int(round(0.25 / dt)) + 1
    soles = {s: old.soles[s][i_old:i_old + n] for s in ("l", "r")}
    q = blend_configurations(old.q[i_old:i_old + n], new.q[i_new:i_new + n], smoothstep(np.linspace(0, 1, n)),
                             soles, planner.ik)
    kin = BatchKinematics(robot)
    poses = kin.joint_poses(q)
    for s in ("l", "r"):
        np.testing.assert_allclose(kin.frame_poses(poses, f"{s}_sole"), soles[s], atol=1e-6)
    waist = np.linalg.norm(new.q[i_new:i_new + n, :2] - old.q[i_old:i_old + n, :2], axis=1)
    assert waist.max() > 0.002  # the two waists really differ: the blend has work to do


def test_a_seam_where_a_sole_is_in_the_air_is_refused(replanned, planner):
    old, new, seam, dt = replanned
    one_step_later = float(old.waypoint_times[2 * 5])  # stance 5: a single support of the old plan
    with pytest.raises(StitchError, match="double support"):
        stitch(old.trajectory, old, 0.0, new, one_step_later, float(new.waypoint_times[0]), 0.25, planner.ik)


def test_a_seam_is_met_even_when_the_motion_needs_no_correction(planner, five_stance_plan):
    """The seam condition is not an afterthought of the ZMP iterations: with a tolerance every
    motion meets at once, the stabilized waist still passes through the running one."""
    from friction_walk.wholebody.schedule import build_schedule
    from friction_walk.wholebody.zmp import RunningWaist

    schedule = build_schedule(five_stance_plan)
    motion = planner.interpolate(schedule, planner.optimize(schedule, planner.standing_start(five_stance_plan))[1].Q)
    i = int(np.argmin(np.abs(motion.samples.times - motion.samples.waypoint_times[0])))
    waist = RunningWaist(motion.q[i, :2] + np.array([0.01, -0.02]), np.array([0.05, 0.0]))
    out = planner.stabilizer.stabilize(motion.q, motion.soles, motion.zmp_reference, motion.samples.dt, 10.0, 20,
                                       running=waist, seam=i)
    np.testing.assert_allclose(out.Q[i, :2], waist.xy, atol=1e-9)
