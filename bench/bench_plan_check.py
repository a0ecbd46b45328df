"""Benchmark of the map check (planning/plan_check.py): the running plan's remaining steps judged on
a newer map, as the footstep planner node's ``~check`` answers the mission after each new map
(at most every 0.5 s while the robot walks). The lab_cloth plan from its start and from half way,
on its own ground-truth map (every step holds), and the towel_dropped plan on the map with the
towel (broken at the step onto it); the same map with dense SegNet-like class rows too.
Medians of repeats.

Usage: python bench/bench_plan_check.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics

import numpy as np
import yaml

from friction_walk.benchmarking import machine_info, timed_runs
from friction_walk.model.dimensions import sole_size
from friction_walk.paths import SCENARIO_DIR
from friction_walk.planning.config import load_planner_config
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.plan_check import check_plan
from friction_walk.planning.scenario_planning import default_oracle, plan_on_cloud
from friction_walk.scenario import load_scenario, parse_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    config, sole = load_planner_config(), sole_size()
    oracle = default_oracle(config=config)
    print(f"bench_plan_check on {machine_info()}")
    lab = load_scenario(SCENARIO_DIR / "lab_cloth.yaml")
    lab_cloud = ground_truth_cloud(lab, config.cloud_spacing, config.eta)
    lab_plan = list(plan_on_cloud(lab_cloud, lab, config=config, oracle=oracle, from_camera=False).plan.stances)
    data = yaml.safe_load((SCENARIO_DIR / "towel_dropped.yaml").read_text())
    change = data.pop("changes")[0]
    before = parse_scenario(data)
    towel_plan = list(plan_on_cloud(ground_truth_cloud(before, config.cloud_spacing, config.eta), before,
                                    config=config, oracle=oracle, from_camera=False).plan.stances)
    towel = ground_truth_cloud(parse_scenario({**data, "floor": data["floor"] + change["floor"]}),
                               config.cloud_spacing, config.eta)
    rng = np.random.default_rng(0)
    dense = rng.dirichlet(np.full(towel.probabilities.shape[1], 0.2), len(towel.xyz)).astype(np.float32)
    noisy = dataclasses.replace(towel, probabilities=(0.9 * towel.probabilities + 0.1 * dense).astype(np.float32))
    half = len(lab_plan) // 2
    cases = [("lab_cloth, its own map, all steps", lab_cloud, lab_plan),
             (f"lab_cloth, its own map, from stance {half}", lab_cloud, lab_plan[half:]),
             ("towel_dropped, the towel's map", towel, towel_plan),
             ("towel_dropped, the towel's map, SegNet-like rows", noisy, towel_plan)]
    for name, cloud, stances in cases:
        check = check_plan(cloud, stances, oracle, config, sole)
        times = timed_runs(lambda: check_plan(cloud, stances, oracle, config, sole), args.repeats)
        verdict = "holds" if check.broken is None else f"broken at stance {check.broken}"
        print(f"  {name} ({len(stances)} stances, {len(cloud.xyz)} map points): "
              f"{1e3 * statistics.median(times):.1f} ms median of {args.repeats}; {verdict}")


if __name__ == "__main__":
    main()
