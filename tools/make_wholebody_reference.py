"""Write the reference waypoints that test/wholebody/test_reference_waypoints.py compares the
optimizer against: the SQP's waypoints of a few fixed plans (a straight walk, and a walk past a low
box that the swing foot must clear), so that a speed-up that changes the answer is caught.

Regenerate only when the optimization is meant to change (and say so in the commit):
    python tools/make_wholebody_reference.py --out test/wholebody/data/reference_waypoints.npz
"""

from __future__ import annotations

import argparse

import numpy as np

from friction_walk.wholebody.params import load_wholebody_params
from friction_walk.wholebody.pipeline import WholeBodyPlanner
from friction_walk.wholebody.plans import flat_scenario, straight_plan
from friction_walk.wholebody.schedule import build_schedule

#: name -> (steps, step length [m], obstacles as in scenario files)
CASES = {
    "straight_5_stances": (2, 0.12, ()),
    "past_a_box_9_stances": (4, 0.15, ({"center": [0.27, 0.21, 0.03], "size": [0.06, 0.06, 0.06], "yaw": 0.3},)),
}


def reference_waypoints(name: str) -> tuple[np.ndarray, float]:
    """(T, nq) optimized waypoints of case ``name`` and the SQP's final cost."""
    steps, length, obstacles = CASES[name]
    plan = straight_plan(steps, length)
    planner = WholeBodyPlanner(params=load_wholebody_params(), scenario=flat_scenario(plan, obstacles))
    _, result = planner.optimize(build_schedule(plan), planner.standing_start(plan))
    return result.Q, result.report.cost


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    out = {}
    for name in CASES:
        out[name], cost = reference_waypoints(name)
        print(f"{name}: {len(out[name])} waypoints, cost {cost:.6g}")
    np.savez_compressed(args.out, **out)


if __name__ == "__main__":
    main()
