"""Executed contacts (contact_records.py): per planned stance and foot, the measured friction demand
while loaded, on forces averaged over 20 ms, against the plan's Q and the floor's true μ."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from friction_walk.contact_records import calibration, executed_contacts, stance_windows
from friction_walk.planning.footsteps import FootPlacement, FootstepPlan, PlannedStance
from friction_walk.sim.execution import ExecutionReport, FootTrace, held_ratio, sustained_ratio

DT = 0.005  # the execution's 200 Hz samples


def test_a_one_sample_impact_is_not_a_sustained_demand():
    n = np.full(20, 600.0)
    f = np.full(20, 60.0)
    f[10] = 540.0  # one 5 ms sample at ratio 0.9
    loaded = np.ones(20, bool)
    assert sustained_ratio(n, f, loaded, 4) == pytest.approx((3 * 60.0 + 540.0) / (4 * 600.0))
    assert sustained_ratio(n, f, loaded, 1) == pytest.approx(0.9)


def test_a_run_shorter_than_the_window_falls_back_to_its_samples_and_unloaded_samples_never_count():
    n = np.array([0.0, 100.0, 100.0, 0.0, 0.0])
    f = np.array([50.0, 30.0, 20.0, 80.0, 0.0])
    loaded = n > 60.0
    assert sustained_ratio(n, f, loaded, 4) == pytest.approx(0.3)
    assert np.isnan(sustained_ratio(n, f, np.zeros(5, bool), 4))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 800.0), st.floats(0.0, 400.0)), min_size=0, max_size=30),
       st.integers(1, 8), st.floats(0.0, 700.0))
def test_held_ratio_is_the_largest_ratio_of_window_averages_over_fully_loaded_windows(samples, window, load):
    """What the execution monitor compares with Q (Executor.loaded_ratio): brute force over every
    window of ``window`` samples that are all loaded; NaN when there is none."""
    n = np.array([a for a, _ in samples], float)
    f = np.array([b for _, b in samples], float)
    loaded = n >= max(load, 1e-3)
    expect = [f[i:i + window].sum() / n[i:i + window].sum() for i in range(len(n) - window + 1)
              if loaded[i:i + window].all()]
    got = held_ratio(n, f, loaded, window)
    if expect:
        assert got == pytest.approx(max(expect), rel=1e-9, abs=1e-12)
    else:
        assert np.isnan(got)


def _trace(normal, tangential, slip, material, limit):
    normal = np.asarray(normal, float)
    contact = normal > 60.0
    return FootTrace(normal, np.asarray(tangential, float), contact,
                     np.where(contact, np.asarray(tangential, float) / np.maximum(normal, 1e-9), np.nan),
                     np.asarray(slip, float), np.zeros((len(normal), 2)), np.asarray(material, int),
                     np.asarray(limit, float))


def test_contacts_follow_the_stance_windows_and_leave_out_feet_never_loaded():
    # 0.2 s: stance 0 is a double support over [0, 0.1), stance 1 a left single support from 0.1 s
    t = np.arange(40) * DT
    left = _trace(np.full(40, 500.0), np.r_[np.full(20, 50.0), np.full(20, 275.0)], np.r_[np.zeros(30), np.full(10, 0.008)],
                  np.full(40, 3), np.full(40, 0.6))
    right = _trace(np.r_[np.full(20, 300.0), np.zeros(20)], np.r_[np.full(20, 30.0), np.zeros(20)], np.zeros(40),
                   np.full(40, 7), np.full(40, 0.9))
    report = ExecutionReport(t, {"l": left, "r": right}, np.ones(40), np.zeros(40), False, "", None, np.zeros(3))
    lf, rf = FootPlacement(0.0, 0.1, 0.0, friction=0.5), FootPlacement(0.0, -0.1, 0.0, friction=0.8)
    plan = FootstepPlan(True, (PlannedStance(lf, rf, (0.05, 0.05)), PlannedStance(lf, None, (0.1, 0.0))))
    windows = stance_windows(np.array([0.0, 0.05, 0.1, 0.15]), 2, np.inf)
    assert windows == [(0.0, 0.1), (0.1, np.inf)]
    names = tuple(f"m{i}" for i in range(14))
    contacts = executed_contacts(report, plan, windows, [0.1, 0.3], names)
    assert [(c.stance, c.foot) for c in contacts] == [(0, "l"), (0, "r"), (1, "l")]
    first, second = contacts[0], contacts[2]
    assert first.measured_rcof == pytest.approx(0.1) and second.measured_rcof == pytest.approx(0.55)
    assert first.material == "m3" and contacts[1].material == "m7" and second.true_friction == pytest.approx(0.6)
    assert not first.slipped and second.slipped and second.slip_m == pytest.approx(0.008)
    assert second.planned_rcof == 0.3 and second.quantile == 0.5
    got = calibration(contacts)
    assert got == {"contacts": 3, "with_quantile": 3, "rcof_within_quantile": 2, "with_true_friction": 3,
                   "rcof_within_true_friction": 3, "slipped": 1}
    assert calibration([c.as_dict() for c in contacts]) == got  # as result.json holds them


def test_the_reports_measured_rcof_is_the_sustained_one_and_the_peak_is_kept_apart():
    t = np.arange(40) * DT
    f = np.full(40, 60.0)
    f[20] = 540.0  # a touch-down impulse
    foot = _trace(np.full(40, 600.0), f, np.zeros(40), np.full(40, 3), np.full(40, 0.9))
    idle = _trace(np.zeros(40), np.zeros(40), np.zeros(40), np.full(40, 3), np.full(40, 0.9))
    report = ExecutionReport(t, {"l": foot, "r": idle}, np.ones(40), np.zeros(40), False, "", None, np.zeros(3))
    assert report.sustained_window == 4
    assert report.max_sustained_rcof == pytest.approx((3 * 60.0 + 540.0) / 2400.0)
    assert report.max_rcof == pytest.approx(0.9)
    summary = report.summary()
    assert summary["max_measured_rcof"] == report.max_sustained_rcof and summary["max_peak_rcof"] == report.max_rcof


def test_the_mixture_under_a_sole_is_the_mean_of_its_floor_points_probabilities():
    from friction_walk.cloud import FrictionCloud
    from friction_walk.contact_records import sole_mixture

    xs, ys = np.meshgrid(np.arange(-0.5, 0.5, 0.01), np.arange(-0.3, 0.3, 0.01))
    xyz = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)]).astype(np.float32)
    probs = np.zeros((len(xyz), 14), np.float32)
    probs[xyz[:, 0] < 0.0, 13] = 1.0  # wood behind x = 0
    probs[xyz[:, 0] >= 0.0, 8] = 1.0  # ceramic ahead
    xyz[np.hypot(xyz[:, 0] - 0.3, xyz[:, 1]) < 0.02, 2] = 0.2  # a box top: not floor
    n = len(xyz)
    cloud = FrictionCloud(xyz, np.zeros((n, 3), np.uint8), np.zeros(n, np.uint8), np.ones(n, np.float32),
                          np.ones(n, np.float32), probabilities=probs)
    mix = np.array(sole_mixture(cloud, 0.06, 0.0, 0.0, (0.24, 0.13)))  # a quarter of it behind x = 0
    assert mix.sum() == pytest.approx(1.0) and mix[13] == pytest.approx(0.25, abs=0.03) and mix[8] == pytest.approx(0.75, abs=0.03)
    assert sole_mixture(cloud, 3.0, 0.0, 0.0, (0.24, 0.13)) is None  # off the map


def test_footsteps_are_found_from_the_contact_alone():
    """Left: down 0-0.2 s with 10 ms of chatter at 0.1 s (one footstep), then a 30 ms graze; right:
    down from 0.15 s, drifting 8 mm (a slip), never lifting. No plan is needed."""
    from friction_walk.contact_records import executed_footsteps

    t = np.arange(80) * DT
    ln = np.r_[np.full(20, 500.0), np.zeros(2), np.full(18, 500.0), np.zeros(20), np.full(6, 400.0), np.zeros(14)]
    lt = np.where(ln > 0, 50.0, 0.0)
    rn = np.r_[np.zeros(30), np.full(50, 400.0)]
    rt = np.where(rn > 0, 120.0, 0.0)
    rxy = np.zeros((80, 2))
    rxy[30:, 0] = np.linspace(0.3, 0.308, 50)
    left = _trace(ln, lt, np.zeros(80), np.full(80, 3), np.full(80, 0.6))
    right = FootTrace(rn, rt, rn > 60, np.where(rn > 60, rt / np.maximum(rn, 1e-9), np.nan), np.zeros(80), rxy,
                      np.full(80, 3), np.full(80, 0.6), np.full(80, 0.25))
    report = ExecutionReport(t, {"l": left, "r": right}, np.ones(80), np.zeros(80), False, "", None, np.zeros(3))
    steps = executed_footsteps(report)
    assert [(s.foot, s.touchdown) for s in steps] == [("l", 0.0), ("r", pytest.approx(0.15))]
    lstep, rstep = steps
    assert lstep.liftoff == pytest.approx(39 * DT) and lstep.measured_rcof == pytest.approx(0.1) and not lstep.slipped
    assert rstep.x == pytest.approx(0.3) and rstep.yaw == pytest.approx(0.25) and rstep.measured_rcof == pytest.approx(0.3)
    assert rstep.slipped and rstep.slip_m == pytest.approx(0.008)
