"""Benchmark of the footstep planner: time to the first and to the optimal plan on both lab
scenarios (the paper: 20 s, 10 s with the cloth; DESIGN.md section 7's target ≤ 0.1 s to optimal),
expansions (of the folded stance graph: one per single support, StanceGraph.step_successors) per
second, two detours (1 m around a 0.4 m box, 2 m around a 1 m water patch), and how time grows with
goal distance (1, 2, 4, 8 m on a larger floor), with the peer's figures (humanoid_navigation's SBPL
footstep planner) beside them. Medians of repeats (one run for the 4 m and 8 m walks).

``--sole-friction minimum`` measures the stricter rule (default: config/planner.yaml's, the sole
mixture); ``--segnet`` also plans the lab scenes on the robot's own SegNet head scan (the fused map
run-scenario --perception segnet builds; a plan found or the reason why not).

``--cold`` also plans the lab scenes in fresh `friction_walk plan` processes, as a user sees it.

Usage: python bench/bench_planner.py [--repeats 3] [--max-distance 8] [--sole-friction R] [--segnet] [--cold]
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path
from dataclasses import replace

from friction_walk.benchmarking import machine_info
from friction_walk.paths import SCENARIO_DIR
from friction_walk.planning.config import ORACLE_KINDS, load_planner_config
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.scenario_planning import default_oracle, plan_on_cloud
from friction_walk.planning.terrain import SOLE_FRICTION_RULES
from friction_walk.scenario import load_scenario, parse_scenario


def _run(scenario, config, oracle, repeats, cloud=None):
    from_camera = cloud is not None
    cloud = cloud if from_camera else ground_truth_cloud(scenario, config.cloud_spacing, config.eta)
    rows = []
    for _ in range(repeats):
        plan = plan_on_cloud(cloud, scenario, config=config, oracle=oracle, from_camera=from_camera).plan
        its = plan.extra.get("iterations", [])
        rows.append((its[0]["time_s"] if its else float("nan"), plan.planning_time_s, plan.expansions,
                     plan.epsilon, len(plan.stances), plan.plan_found))
    first = statistics.median(r[0] for r in rows)
    total = statistics.median(r[1] for r in rows)
    exp = statistics.median(r[2] for r in rows)
    return first, total, exp, rows[-1][3], rows[-1][4], rows[-1][5], plan.reason


def _cold(repeats: int) -> None:
    """The lab scenes planned in fresh processes: the plan's own clock (plan.json) and the process's
    wall time (imports, numba's cache, the oracle tables and the movement bound, the cloud, the plot)."""
    import json
    import subprocess
    import sys
    import tempfile
    import time
    for name in ("lab_wood_ceramic", "lab_cloth"):
        clock, wall = [], []
        for _ in range(repeats):
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "friction_walk", "plan", str(SCENARIO_DIR / f"{name}.yaml"),
                                "--out", out], check=True, capture_output=True)
                wall.append(time.perf_counter() - t0)
                clock.append(json.loads((Path(out) / "plan.json").read_text())["planning_time_s"])
        print(f"{name + ' (cold process)':28s} plan {statistics.median(clock):6.3f} s, process {statistics.median(wall):6.2f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--max-distance", type=float, default=8.0)
    parser.add_argument("--oracle", choices=ORACLE_KINDS, default=None, help="default: config/planner.yaml's")
    parser.add_argument("--sole-friction", choices=SOLE_FRICTION_RULES, default=None,
                        help="default: config/planner.yaml's terrain.sole_friction")
    parser.add_argument("--segnet", action="store_true", help="also plan on the SegNet head scan of the lab scenes")
    parser.add_argument("--cold", action="store_true",
                        help="also plan each lab scene as a user does, in a fresh `friction_walk plan` process")
    args = parser.parse_args()
    config = load_planner_config()
    if args.oracle:
        config = replace(config, oracle_kind=args.oracle)
    if args.sole_friction:
        config = replace(config, terrain=replace(config.terrain, sole_friction=args.sole_friction))
    oracle = default_oracle(config=config)
    print(f"machine: {machine_info()}")
    print(f"oracle: {config.oracle_kind}, sole friction: {config.terrain.sole_friction}")
    print(f"{'scenario':28s} {'first [s]':>9s} {'final [s]':>9s} {'bound':>6s} {'stances':>7s} {'expansions':>10s} {'exp/s':>8s}")
    for name in ("lab_wood_ceramic", "lab_cloth"):
        scenario = load_scenario(SCENARIO_DIR / f"{name}.yaml")
        f, t, e, eps, n, ok, _ = _run(scenario, config, oracle, args.repeats)
        print(f"{name:28s} {f:9.3f} {t:9.3f} {eps:6.2f} {n:7d} {e:10.0f} {e / t:8.0f}")
        if args.segnet:
            from friction_walk.paths import DEFAULT_MODEL
            from friction_walk.run_scenario import scenario_cloud
            cloud = scenario_cloud(scenario, "segnet", DEFAULT_MODEL)
            f, t, e, eps, n, ok, why = _run(scenario, config, oracle, args.repeats, cloud)
            print(f"{name + ' (SegNet)':28s} {f:9.3f} {t:9.3f} {eps:6.2f} {n:7d} {e:10.0f} {e / max(t, 1e-9):8.0f}"
                  + ("" if ok else f"  no plan: {why}"))
    if args.cold:
        _cold(args.repeats)
    long_config = replace(config, search=replace(config.search, time_budget=60.0))
    start = {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]}
    detours = [  # (scenario, the peer's figure on the same kind of machine: DESIGN.md section 7)
        ({"name": "around_box_1m", "floor": [{"material": "wood", "x": [-0.5, 1.5], "y": [-0.8, 0.8]}],
          "obstacles": [{"center": [0.5, 0.0, 0.2], "size": [0.4, 0.4, 0.4]}], "start": start,
          "goal": {"left": [1.0, 0.1, 0.0], "right": [1.0, -0.1, 0.0]}}, "peer 3.1 s (Xeon) / 10.7 s (EPYC)"),
        ({"name": "around_water_2m", "floor": [{"material": "wood", "x": [-0.5, 2.5], "y": [-1.0, 1.0]},
                                               {"material": "water", "x": [0.5, 1.5], "y": [-0.5, 0.5]}],
          "start": start, "goal": {"left": [2.0, 0.1, 0.0], "right": [2.0, -0.1, 0.0]}}, ""),
    ]
    for data, peer in detours:
        f, t, e, eps, n, ok, _ = _run(parse_scenario(data), long_config, oracle, args.repeats)
        print(f"{data['name']:28s} {f:9.3f} {t:9.3f} {eps:6.2f} {n:7d} {e:10.0f} {e / t:8.0f}"
              + ("" if ok else "  (no plan within 60 s)") + (f"  [{peer}]" if peer else ""))
    peers = {1: "peer 0.25 s (Xeon)", 2: "peer 0.70 s (EPYC)", 4: "peer 10 s (Xeon) / 39.6 s (EPYC)",
             8: "peer: not optimal in 60 s"}
    d = 1.0
    while d <= args.max_distance:
        data = {"name": f"straight_{d:g}m", "floor": [{"material": "wood", "x": [-0.5, d + 0.5], "y": [-0.6, 0.6]}],
                "start": start, "goal": {"left": [d, 0.1, 0.0], "right": [d, -0.1, 0.0]}}
        f, t, e, eps, n, ok, _ = _run(parse_scenario(data), long_config, oracle, 1 if d > 2 else args.repeats)
        peer = peers.get(int(d), "")
        print(f"{data['name']:28s} {f:9.3f} {t:9.3f} {eps:6.2f} {n:7d} {e:10.0f} {e / t:8.0f}"
              + ("" if ok else "  (no plan within 60 s)") + (f"  [{peer}]" if peer else ""))
        d *= 2

if __name__ == "__main__":
    main()
