"""Benchmark of whole-body planning: trajectory optimization (eq. 6, SQP) for straight plans of 5, 25
and 51 stances with its iterations, and the FFT ZMP stabilization of the 25-stance trajectory, as
medians of repeated runs; plus the whole pipeline against the duration of the motion it plans.

Targets on the 2-core CPU machine (DESIGN.md section 7): optimization of 25 stances <= 1 s and linear
in stances (51 stances <= 2.2x the 25-stance time; the paper: 40 s), stabilization <= 50 ms (the
paper: 2 s).

``--qp-solver osqp`` runs the SQP's QPs on OSQP instead of config/wholebody.yaml's (PIQP).

Usage: python bench/bench_wholebody.py [--repeats 3] [--qp-solver piqp|osqp]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from friction_walk.benchmarking import machine_info, median_seconds
from friction_walk.wholebody.params import QP_SOLVERS, load_wholebody_params
from friction_walk.wholebody.pipeline import WholeBodyPlanner
from friction_walk.wholebody.plans import flat_scenario, straight_plan
from friction_walk.wholebody.schedule import build_schedule


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--qp-solver", choices=QP_SOLVERS, default=None, help="default: config/wholebody.yaml's")
    args = parser.parse_args()
    params = load_wholebody_params()
    if args.qp_solver:
        params = params.replace(sqp=replace(params.sqp, qp_solver=args.qp_solver))
    print(f"machine: {machine_info()}; QP solver {params.sqp.qp_solver}")
    plans = {n: straight_plan(n, 0.12) for n in (2, 12, 25)}
    planner = WholeBodyPlanner(scenario=flat_scenario(plans[25]), params=params)
    for steps, plan in plans.items():
        schedule = build_schedule(plan)
        q0 = planner.standing_start(plan)
        last = {}

        def optimize() -> None:
            last["sqp"] = planner.optimize(schedule, q0)[1].report

        t = median_seconds(optimize, args.repeats)
        rep = last["sqp"]
        target = {25: "  (target <= 1 s)", 51: "  (target <= 2.2x the 25-stance time)"}.get(len(plan.stances), "")
        print(f"optimization, {len(plan.stances):2d} stances ({len(schedule)} waypoints, {len(schedule) * 30} variables): "
              f"{t:6.2f} s median, {rep.iterations} QPs / {rep.accepted} steps, {rep.osqp_iterations} solver iterations, "
              f"max violation {rep.max_violation:.1e}{target}")
    plan = plans[12]
    schedule = build_schedule(plan)
    sqp = planner.optimize(schedule, planner.standing_start(plan))[1]
    motion = planner.interpolate(schedule, sqp.Q)
    out = {}

    def stabilize() -> None:
        out["r"] = planner.stabilize(motion)

    t = median_seconds(stabilize, args.repeats)
    errs = ", ".join(f"{1000 * e:.1f}" for e in out["r"].errors)
    rate = planner.params.stabilization.sample_rate
    print(f"stabilization, 25 stances ({len(motion.samples)} samples at {rate:.0f} Hz): {t * 1000:6.0f} ms median, "
          f"max ZMP error per iteration [mm] {errs}  (target <= 50 ms)")
    res = {}

    def pipeline() -> None:
        res["r"] = planner.plan(plan)

    t = median_seconds(pipeline, 1, warmup=0)
    r = res["r"]
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in r.timings_s.items())
    print(f"whole pipeline, 25 stances: {t:.2f} s ({stages}) for a {r.duration:.1f} s motion "
          f"({plan.duration:.1f} s without padding): planning / execution = {t / r.duration:.2f}")


if __name__ == "__main__":
    main()
