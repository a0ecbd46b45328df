"""Benchmark of the simulated world: physics steps per second with the robot standing (with and
without the contact measurement of execution), and render time per camera frame at 1024x544 and
640x480. Medians of repeated runs.

Usage: python bench/bench_sim.py [--repeats 5]
"""

from __future__ import annotations

import argparse

import numpy as np

from friction_walk.benchmarking import machine_info, median_seconds
from friction_walk.paths import SCENARIO_DIR
from friction_walk.scenario import load_scenario
from friction_walk.sim.camera import CameraModel
from friction_walk.sim.execution import Executor, JointTrajectory
from friction_walk.sim.world import SimWorld


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    world = SimWorld.build(load_scenario(SCENARIO_DIR / "lab_cloth.yaml"))
    steps = 1000
    t = median_seconds(lambda: world.step(steps), args.repeats)
    print(f"machine: {machine_info()}")
    print(f"physics, robot standing:            {steps / t:8.0f} steps/s  ({steps} steps in {t * 1e3:.0f} ms)")
    q = world.q_start[7:]
    traj = JointTrajectory(np.array([0.0, 1.0]), tuple(world.robot.joint_names), np.stack([q, q]))
    ex = Executor(world)
    t = median_seconds(lambda: ex.run(traj), args.repeats)
    print(f"execution with contact measurement: {1.0 / t * 1000:8.0f} steps/s  (1 s simulated in {t * 1e3:.0f} ms)")
    for w, h in ((1024, 544), (640, 480)):
        cam = CameraModel.from_fov(w, h, 80.0)
        t = median_seconds(lambda: world.render_camera("left", cam), args.repeats)
        print(f"render {w}x{h} (rgb + depth + labels): {t * 1e3:8.1f} ms/frame")
    world.close()


if __name__ == "__main__":
    main()
