"""How fast the whole-body pipeline can make the robot walk, and what friction that needs (issue 19):
straight plans of 6 steps, every phase (Δt, Δt') of double and single support the same, each
optimized, interpolated and ZMP-stabilized, then executed in PyBullet on flat floors of high and of
grass-like friction. Per gait: the time per step, f_RCOF (the friction the pipeline says the motion
needs, the spin moment included: wholebody/evaluation.py), the ZMP error per stabilization
iteration, and per floor what PyBullet made of it (fall, slip). One run per gait and floor.

Then the oracle's own sampled transitions (planning/oracle_samples.sample_plan: a placement and a
lift at three relative poses) on the phases of the tables' grid: the f_RCOF and cost they hold
(``friction_walk build-oracle`` samples the same way).

Usage: python bench/bench_gait.py
"""

from __future__ import annotations

import time

from friction_walk.benchmarking import machine_info
from friction_walk.errors import FrictionWalkError
from friction_walk.planning.oracle_samples import SAMPLED_STANCE, sample_plan
from friction_walk.planning.oracle_tables import LIFT, PLACE
from friction_walk.sim.execution import Executor
from friction_walk.sim.world import SimWorld
from friction_walk.wholebody.pipeline import WholeBodyPlanner
from friction_walk.wholebody.plans import flat_scenario, straight_plan

#: (phase Δt = Δt' of every stance [s], step length [m])
GAITS = ((1.2, 0.12), (0.55, 0.12), (0.3, 0.12), (0.55, 0.2), (0.4, 0.2), (0.3, 0.2), (0.25, 0.2), (0.2, 0.2))
#: the floors' physical μ: high friction, and grass near its table quantile (scenarios/grass_crossing.yaml)
FLOORS = (1.0, 0.38)
#: relative poses (x, y, yaw) of the right sole to the left one, and phases [s] for the sampled transitions
POSES = ((0.12, -0.2, 0.0), (0.2, -0.2, 0.0), (0.0, -0.24, 0.25))
PHASES = (1.2, 0.55, 0.4, 0.3, 0.25)
FILL = (0.55, 0.55)  # the other stances' timing: the middle of the tables' grid, as build-oracle takes


def main() -> None:
    print(f"machine: {machine_info()}")
    for phase, step in GAITS:
        plan = straight_plan(6, step, double_support=(phase, phase), single_support=(phase, phase))
        label = f"{4 * phase:.2f} s a step of {step:.2f} m (every phase {phase} s)"
        t = time.perf_counter()
        try:
            res = WholeBodyPlanner(scenario=flat_scenario(plan)).plan(plan)
        except FrictionWalkError as exc:
            print(f"{label}: the pipeline fails: {exc}")
            continue
        planning = time.perf_counter() - t
        outcomes = []
        for mu in FLOORS:
            world = SimWorld.build(flat_scenario(plan, friction=mu))
            try:
                rep = Executor(world).run(res.trajectory, settle=1.0)
            finally:
                world.close()
            fell = f"fell ({rep.fall_reason})" if rep.fell else "walked"
            outcomes.append(f"on μ {mu:g} {fell}, slip {1000 * rep.max_slip:.1f} mm")
        errors = ", ".join(f"{1000 * e:.0f}" for e in res.stabilization_errors)
        print(f"{label}: f_RCOF {res.rcof:.3f}, ZMP error per iteration [mm] {errors}; in PyBullet "
              f"{'; '.join(outcomes)}; planned in {planning:.1f} s", flush=True)
    planner = WholeBodyPlanner()
    print(f"sampled transitions (fill timing {FILL[0]} s): f_RCOF (cost) at phases {', '.join(f'{p:g}' for p in PHASES)} s")
    for kind, name in ((PLACE, "place"), (LIFT, "lift")):
        for rel in POSES:
            cells = []
            for phase in PHASES:
                try:
                    cost, rcof = planner.plan(sample_plan(kind, rel, (phase, phase), FILL)).stance_window(
                        SAMPLED_STANCE[kind])
                    cells.append(f"{rcof:.3f} ({cost:.0f})")
                except FrictionWalkError as exc:
                    cells.append(f"fails ({str(exc)[:60]})")
            print(f"  {name} at {rel}: " + ", ".join(cells))


if __name__ == "__main__":
    main()
