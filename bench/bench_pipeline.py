"""Benchmark of the whole chain on the lab scenarios: planning time (footstep + whole body) against
the duration of the walk it plans (the paper's total was about equal to its 60 s walk; target here
≤ 0.05: DESIGN.md section 7), and the time of each stage. The planner's set-up (oracle tables and
their bounds, numba's cache: run_scenario pays it before the footstep clock) is printed apart. One run per scenario (each is ~20 s).

Usage: python bench/bench_pipeline.py [--out DIR]
"""

from __future__ import annotations

import argparse
import tempfile

from friction_walk.benchmarking import machine_info
from friction_walk.paths import SCENARIO_DIR
from friction_walk.run_scenario import run_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    print(f"machine: {machine_info()}")
    for name in ("lab_wood_ceramic", "lab_cloth"):
        out = args.out or tempfile.mkdtemp(prefix=f"bench_{name}_")
        s = run_scenario(SCENARIO_DIR / f"{name}.yaml", out).summary
        t = s["timings_s"]
        planning = t["footstep_planning"] + sum(v for k, v in t.items() if k.startswith("wholebody_"))
        walk = s["trajectory_duration_s"]
        print(f"{name}: {s['n_stances']} stances, walk {walk:.1f} s, planning {planning:.2f} s "
              f"(ratio {planning / walk:.3f}; footstep {t['footstep_planning']:.2f} s, whole body "
              f"{planning - t['footstep_planning']:.2f} s; before them, once per process, the planner's set-up "
              f"{t.get('planner_setup', 0.0):.2f} s), execution in PyBullet {t['execution']:.1f} s, "
              f"reached_goal={s['reached_goal']}")


if __name__ == "__main__":
    main()
