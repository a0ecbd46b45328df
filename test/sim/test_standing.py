"""The robot stands on a PyBullet floor under joint position control."""

from __future__ import annotations

from friction_walk.config import load_robot_config
from friction_walk.sim.standing import StandingSimulation


def test_stands_10_seconds_without_falling():
    sim = StandingSimulation(load_robot_config())
    try:
        report = sim.run(10.0)
    finally:
        sim.close()
    assert report.times[-1] == 10.0
    assert report.pelvis_height_range < 0.02
    assert report.max_sole_drift < 1e-3
    # the COM stays above the support area between the feet (soles 0.24 m x 0.13 m at y = ±0.1)
    assert abs(report.com[-1, 0]) < 0.12 and abs(report.com[-1, 1]) < 0.05
