"""Benchmark of the terrain lookup the planner calls: microseconds per sole evaluation (plane fit,
support, and the friction under the sole) by the sole-mixture rule (DESIGN.md section 4: the
quantile of the class probabilities averaged over the sole) against the minimum rule, on the
lab_cloth ground-truth cloud (one-hot rows) and on the same cloud with dense SegNet-like rows.
Medians of repeats; batches of 2000 random placements through ``Terrain.sole_batch``, as the
planner evaluates them (a few yaws per position). Then the time to build the terrain of each cloud,
with and without the border of zero-friction regions that planning from a segmentation adds
(planning/zero_border.py).

Usage: python bench/bench_terrain.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics

import numpy as np

from friction_walk.benchmarking import machine_info, timed_runs
from friction_walk.model.dimensions import sole_size
from friction_walk.paths import SCENARIO_DIR
from friction_walk.planning.config import for_segmentation, load_planner_config
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.terrain import Terrain
from friction_walk.scenario import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    config = load_planner_config()
    scenario = load_scenario(SCENARIO_DIR / "lab_cloth.yaml")
    gt = ground_truth_cloud(scenario, config.cloud_spacing, config.eta)
    rng = np.random.default_rng(0)
    dense = rng.dirichlet(np.full(gt.probabilities.shape[1], 0.2), len(gt.xyz)).astype(np.float32)
    noisy = dataclasses.replace(gt, probabilities=(0.9 * gt.probabilities + 0.1 * dense).astype(np.float32))
    xmin, xmax, ymin, ymax = scenario.bounds
    n_pos, yaws_per = 500, 4
    xs, ys = rng.uniform(xmin + 0.2, xmax - 0.2, n_pos), rng.uniform(ymin + 0.2, ymax - 0.2, n_pos)
    group = np.arange(0, n_pos * yaws_per + 1, yaws_per, dtype=np.int64)
    yaws = rng.uniform(-np.pi, np.pi, n_pos * yaws_per)
    length, width = sole_size()
    margin = config.stance.friction_margin
    print(f"machine: {machine_info()}")
    print(f"{len(yaws)} soles per batch ({n_pos} positions x {yaws_per} yaws), cloud of {len(gt.xyz)} points, "
          f"median of {args.repeats}")
    print(f"{'cloud':22s} {'rule':8s} {'us/sole':>8s}")
    for name, cloud in (("ground truth (one-hot)", gt), ("SegNet-like (dense)", noisy)):
        for rule in ("minimum", "mixture"):
            terrain = Terrain(cloud, dataclasses.replace(config.terrain, sole_friction=rule))
            times = timed_runs(lambda: terrain.sole_batch(xs, ys, group, yaws, length, width, None, margin),
                               args.repeats)
            print(f"{name:22s} {rule:8s} {1e6 * statistics.median(times) / len(yaws):8.2f}")
    # what planning from a segmentation adds once per terrain: the border of zero-friction regions
    bordered = for_segmentation(config).terrain
    for name, cloud in (("ground truth (one-hot)", gt), ("SegNet-like (dense)", noisy)):
        plain = statistics.median(timed_runs(lambda: Terrain(cloud, config.terrain), args.repeats))
        border = statistics.median(timed_runs(lambda: Terrain(cloud, bordered), args.repeats))
        print(f"{name:22s} terrain built in {1e3 * plain:6.1f} ms, with the zero-friction border "
              f"({bordered.zero_border} m) {1e3 * border:6.1f} ms")


if __name__ == "__main__":
    main()
