"""Joint angles at a past stamp from a short history of joint states."""

from __future__ import annotations

import numpy as np
import pytest

from friction_walk.model.joint_history import JointHistoryError, JointStateHistory

NAMES = ("a", "b", "c")


def test_interpolates_between_samples_and_holds_the_ends_within_the_gap():
    h = JointStateHistory(NAMES, max_gap=0.1)
    h.add(1.0, NAMES, [0.0, 1.0, 2.0])
    h.add(2.0, NAMES, [1.0, 1.0, 0.0])
    np.testing.assert_allclose(h.at(1.25), [0.25, 1.0, 1.5])
    np.testing.assert_allclose(h.at(2.05), [1.0, 1.0, 0.0])
    np.testing.assert_allclose(h.at(0.95), [0.0, 1.0, 2.0])
    with pytest.raises(JointHistoryError, match="covers 1.000 to 2.000 s"):
        h.at(2.2)
    assert h.span == (1.0, 2.0) and len(h) == 2


def test_joints_by_name_in_any_order_subsets_keep_their_last_angle_and_others_are_ignored():
    h = JointStateHistory(NAMES, initial=np.array([5.0, 6.0, 7.0]))
    h.add(1.0, ["c", "gripper", "a"], [3.0, 9.0, 1.0])
    np.testing.assert_allclose(h.at(1.0), [1.0, 6.0, 3.0])


def test_the_horizon_bounds_the_history_and_time_going_back_restarts_it():
    h = JointStateHistory(NAMES, horizon=1.0)
    for k in range(30):
        h.add(0.1 * k, NAMES, [k, 0, 0])
    assert h.span[0] >= 2.9 - 1.0 - 1e-9 and len(h) <= 11
    h.add(0.5, NAMES, [0, 0, 0])
    assert h.span == (0.5, 0.5)


def test_bad_samples_and_an_empty_history_are_named():
    h = JointStateHistory(NAMES)
    with pytest.raises(JointHistoryError, match="no joint state received yet"):
        h.at(0.0)
    with pytest.raises(JointHistoryError, match="names 2 joints but has 1"):
        h.add(0.0, ["a", "b"], [0.0])
    with pytest.raises(JointHistoryError, match="NaN"):
        h.add(0.0, ["a"], [float("nan")])
    with pytest.raises(JointHistoryError, match="shape"):
        JointStateHistory(NAMES, initial=np.zeros(2))


def test_adding_while_another_thread_reads_never_breaks_the_reader():
    # a ROS node adds /joint_states in one callback thread and reads at cloud stamps in another
    import threading

    from friction_walk.model.joint_history import JointHistoryError, JointStateHistory

    import sys

    history = JointStateHistory(["a"], horizon=1.0)  # ~1000 samples for the reader to walk through
    errors: list[BaseException] = []
    done = threading.Event()

    def reader():
        while not done.is_set():
            try:
                span = history.span
                if span:
                    history.at(0.5 * (span[0] + span[1]))
            except JointHistoryError:
                pass  # the stamp fell out of the history meanwhile: a clear, expected error
            except BaseException as e:  # noqa: BLE001 - what the race used to raise
                errors.append(e)
                return

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads often, as a loaded machine does
    try:
        t = threading.Thread(target=reader)
        t.start()
        for k in range(30000):
            history.add(k * 1e-3, ["a"], [float(k)])
        done.set()
        t.join()
    finally:
        sys.setswitchinterval(interval)
    assert not errors, f"reader failed: {errors[0]!r}"
