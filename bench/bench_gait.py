"""How fast the whole-body pipeline can make the robot walk (issue 19's question): straight plans of
5 steps with shorter phases and longer steps, each optimized, interpolated and ZMP-stabilized, then
executed in PyBullet on a flat high-friction floor. Per gait: the time per step, f_RCOF (the
friction the pipeline says the motion needs), the ZMP error per stabilization iteration, and what
PyBullet made of it (fall, slip, the largest measured contact RCOF). One run per gait.

Then the oracle's own sampled transitions (planning/oracle_build.sample_plan: a placement and a
lift at three relative poses) on phases of 0.5 down to 0.2 s: the f_RCOF and cost a wider timing
grid would put in the tables (``friction_walk build-oracle`` samples the same way).

Usage: python bench/bench_gait.py
"""

from __future__ import annotations

import time

from friction_walk.benchmarking import machine_info
from friction_walk.errors import FrictionWalkError
from friction_walk.planning.oracle_build import SAMPLED_STANCE, sample_plan
from friction_walk.planning.oracle_tables import LIFT, PLACE
from friction_walk.sim.execution import Executor
from friction_walk.sim.world import SimWorld
from friction_walk.wholebody.pipeline import WholeBodyPlanner
from friction_walk.wholebody.plans import flat_scenario, straight_plan

#: (double support (Δt, Δt'), single support (Δt, Δt') [s], step length [m]); the first is the
#: default of straight_plan, the rest faster or longer
GAITS = (((0.4, 0.2), (0.25, 0.25), 0.12), ((0.2, 0.1), (0.2, 0.2), 0.12), ((0.15, 0.1), (0.15, 0.15), 0.12),
         ((0.2, 0.1), (0.2, 0.2), 0.20), ((0.1, 0.1), (0.15, 0.15), 0.20), ((0.1, 0.05), (0.12, 0.12), 0.25))
#: relative poses (x, y, yaw) of the right sole to the left one, and phases [s] for the sampled transitions
POSES = ((0.12, -0.2, 0.0), (0.2, -0.2, 0.0), (0.0, -0.24, 0.25))
PHASES = (0.5, 0.3, 0.25, 0.2)


def main() -> None:
    print(f"machine: {machine_info()}")
    for ds, ss, step in GAITS:
        plan = straight_plan(5, step, double_support=ds, single_support=ss)
        scenario = flat_scenario(plan)
        label = f"{sum(ds) + sum(ss):.2f} s a step of {step:.2f} m (DS {ds}, SS {ss})"
        t = time.perf_counter()
        try:
            res = WholeBodyPlanner(scenario=scenario).plan(plan)
        except FrictionWalkError as exc:
            print(f"{label}: the pipeline fails: {exc}")
            continue
        planning = time.perf_counter() - t
        world = SimWorld.build(scenario)
        try:
            rep = Executor(world).run(res.trajectory, settle=1.0)
        finally:
            world.close()
        errors = ", ".join(f"{1000 * e:.0f}" for e in res.stabilization_errors)
        executed = max(tr.max_rcof for tr in rep.feet.values())
        outcome = f"fell ({rep.fall_reason})" if rep.fell else "walked"
        print(f"{label}: f_RCOF {res.rcof:.3f}, ZMP error per iteration [mm] {errors}; in PyBullet {outcome}, "
              f"slip {1000 * rep.max_slip:.1f} mm, largest contact RCOF {executed:.2f}; planned in {planning:.1f} s")
    planner = WholeBodyPlanner()
    print(f"sampled transitions (fill timing 0.8 s): f_RCOF (cost) at phases {', '.join(f'{p:g}' for p in PHASES)} s")
    for kind, name in ((PLACE, "place"), (LIFT, "lift")):
        for rel in POSES:
            cells = []
            for phase in PHASES:
                try:
                    cost, rcof = planner.plan(sample_plan(kind, rel, (phase, phase), (0.8, 0.8))).stance_window(
                        SAMPLED_STANCE[kind])
                    cells.append(f"{rcof:.3f} ({cost:.0f})")
                except FrictionWalkError as exc:
                    cells.append(f"fails ({str(exc)[:60]})")
            print(f"  {name} at {rel}: " + ", ".join(cells))


if __name__ == "__main__":
    main()
