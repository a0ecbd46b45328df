"""Hermite interpolation: through the waypoints, at rest there, at the plan's times, unit quaternions."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from friction_walk.wholebody.interpolation import (InterpolationError, contact_sides, hermite, interpolate,
                                                   sample_times, slerp)
from friction_walk.wholebody.plans import straight_plan
from friction_walk.wholebody.schedule import build_schedule


@pytest.fixture(scope="module")
def schedule():
    return build_schedule(straight_plan(2, 0.12))


@pytest.fixture(scope="module")
def waypoints(robot, schedule):
    rng = np.random.default_rng(1)
    return np.stack([robot.random_configuration(rng, pin.SE3.Random().homogeneous) for _ in range(len(schedule))])


def test_hermite_profile():
    s = np.linspace(0, 1, 101)
    h = hermite(s)
    assert h[0] == 0 and h[-1] == 1 and np.all(np.diff(h) >= 0)
    slope = np.gradient(h, s)
    assert abs(slope[0]) < 0.05 and abs(slope[-1]) < 0.05 and slope.max() == pytest.approx(1.5, abs=1e-3)


def test_samples_cover_pads_and_motion(schedule):
    samples = sample_times(schedule, 200.0, 1.0, 1.5)
    assert samples.dt == 0.005
    np.testing.assert_allclose(samples.waypoint_times, schedule.times + 1.0)
    assert samples.times[-1] == pytest.approx(schedule.times[-1] + 1.0 + schedule.end_hold + 1.5)
    assert (samples.segment == -1).sum() == 200  # 1 s of padding before the first waypoint


def test_passes_through_waypoints_at_rest(robot, schedule, waypoints):
    samples = sample_times(schedule, 200.0, 1.0, 1.0)
    Q = interpolate(waypoints, samples)
    np.testing.assert_allclose(np.linalg.norm(Q[:, 3:7], axis=1), 1.0, atol=1e-12)
    for t, wt in enumerate(samples.waypoint_times):
        i = int(np.argmin(np.abs(samples.times - wt)))
        assert abs(samples.times[i] - wt) < 1e-9
        np.testing.assert_allclose(pin.difference(robot.model, Q[i], waypoints[t]), 0.0, atol=1e-9)
        # zero derivative: one sample away, a joint has moved by 3 (dt/T)² of its segment's change
        for k, nb in ((i - 1, t - 1), (i + 1, t + 1)):
            if 0 <= nb < len(waypoints):
                seg = abs(samples.waypoint_times[nb] - wt)
                bound = 3.1 * (samples.dt / seg) ** 2 * np.abs(waypoints[nb, 7:] - waypoints[t, 7:]) + 1e-12
                assert np.all(np.abs(Q[k, 7:] - Q[i, 7:]) <= bound)
    assert np.abs(Q[:200, 7:] - waypoints[0, 7:]).max() == 0.0  # held during the lead-in


def test_zero_roll_stays_zero_between_waypoints(robot, schedule):
    rng = np.random.default_rng(2)
    wps = []
    for _ in range(len(schedule)):
        yaw, pitch = rng.uniform(-1, 1, 2)
        base = pin.utils.rpyToMatrix(0.0, pitch, yaw)
        wps.append(robot.configuration(pin.SE3(base, rng.normal(size=3)).homogeneous))
    Q = interpolate(np.stack(wps), sample_times(schedule, 200.0, 0.5, 0.5))
    rot = np.stack([robot.base_pose(q)[:3, :3] for q in Q])
    assert np.abs(np.arctan2(rot[:, 2, 1], rot[:, 2, 2])).max() < 1e-12


def test_slerp_midpoint_halves_the_angle():
    qa = np.array([[0.0, 0.0, 0.0, 1.0]])
    qb = np.array([[0.0, 0.0, np.sin(0.5), np.cos(0.5)]])  # 1 rad about z
    mid = slerp(qa, qb, np.array([0.5]))
    np.testing.assert_allclose(mid, [[0.0, 0.0, np.sin(0.25), np.cos(0.25)]], atol=1e-12)


def test_contacts_per_sample(schedule):
    samples = sample_times(schedule, 100.0, 0.5, 0.5)
    sides = contact_sides(schedule, samples)
    assert sides[0] == ("l", "r") and sides[-1] == ("l", "r")
    assert ("l",) in sides and ("r",) in sides


def test_wrong_waypoint_count_is_reported(schedule, waypoints):
    with pytest.raises(InterpolationError, match="waypoints"):
        interpolate(waypoints[:3], sample_times(schedule, 100.0, 0.5, 0.5))
