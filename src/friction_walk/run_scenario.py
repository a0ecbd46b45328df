"""The whole chain on a scenario (DESIGN.md sections 1 and 6): friction cloud (ground truth, or
SegNet on the head camera's view) → footstep plan → whole-body optimization → interpolation →
stabilization → execution in PyBullet → ``result.json`` and pictures.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from dataclasses import replace as dataclass_replace
from pathlib import Path

import cv2
import numpy as np

from friction_walk.cloud import FrictionCloud
from friction_walk.contact_records import calibration, executed_contacts, stance_windows, with_mixtures
from friction_walk.errors import FrictionWalkError
from friction_walk.knowledge.friction_memory import footstep_key
from friction_walk.materials import MaterialTable, load_materials
from friction_walk.model.dimensions import sole_size
from friction_walk.paths import DEFAULT_MODEL
from friction_walk.planning.config import for_segmentation, load_planner_config
from friction_walk.planning.footsteps import FootstepPlan
from friction_walk.planning.friction_map import FrictionMap, FrictionMapParams
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.plan_plot import plot_cloud, plot_plan, plot_plans
from friction_walk.planning.scenario_planning import default_oracle, plan_on_cloud, warm_up
from friction_walk.scenario import FootPose, Scenario, Stance, load_scenario
from friction_walk.sim.execution import ExecutionReport, Executor
from friction_walk.sim.snapshots import robot_snapshot
from friction_walk.sim.world import SimWorld

PERCEPTIONS = ("ground-truth", "segnet")
#: the goal counts as reached with both soles within these of it when the trajectory ends
GOAL_POSITION_TOLERANCE = 0.05  # [m]
GOAL_YAW_TOLERANCE = math.radians(10.0)  # [rad]
#: [m] a sole that moves this far while in contact slipped: the walk was not safe (issue 19's line
#: between a safe crossing and a slip; PyBullet's touch-downs settle by a millimetre or two)
SLIP_LIMIT = 0.01


class RunScenarioError(FrictionWalkError):
    """A run that cannot go on (bad option, no perception model)."""


@dataclass(frozen=True)
class RunResult:
    summary: dict  # the content of result.json
    plan: FootstepPlan
    execution: ExecutionReport | None


def head_scan_clouds(world: SimWorld, perception, camera=None) -> list[tuple[FrictionCloud, np.ndarray]]:
    """The robot's head scan at its start stance (at the feet, then ahead; config/world.yaml
    ``head_scan``) through ``perception`` (a FrictionPerception), at the world's camera or
    ``camera``: per view the cloud in the map frame with the robot's own body filtered out, and the
    camera's position (the sensor origin the friction map weighs views by)."""
    from friction_walk.perception.self_filter import SelfFilter

    self_filter = SelfFilter(world.robot)
    out = []
    for _, q, frame in world.head_scan(camera):
        _, cloud = perception.cloud(frame.rgb, frame.depth, frame.camera, "camera")
        out.append((self_filter.apply(cloud.transformed(frame.pose, "map"), q), frame.pose[:3, 3].copy()))
    return out


def head_scan_map_params(eta: float, policy: str = "fuse") -> FrictionMapParams:
    """The friction map the footstep planner node builds by default: 1 voxel per planner
    ``cloud_spacing`` (0.01 m), views fused (planning/friction_map.py)."""
    return FrictionMapParams(voxel_size=load_planner_config().cloud_spacing, eta=eta, policy=policy)


def perceived_cloud(world: SimWorld, model: Path, eta: float, camera=None, perception=None) -> FrictionCloud:
    """SegNet on the head camera's views at the start stance (``head_scan_clouds``), fused in the
    map frame as the footstep planner node fuses its clouds (``head_scan_map_params``), each view
    weighed from its camera's position. ``camera`` (default the world's) and ``perception``
    (default the model at ``eta``) are for callers that evaluate the same map at another size."""
    from friction_walk.perception.pipeline import FrictionPerception, PerceptionParams

    perception = perception or FrictionPerception(model, PerceptionParams(eta=eta))
    fused = FrictionMap(head_scan_map_params(eta), "map")
    for cloud, origin in head_scan_clouds(world, perception, camera):
        fused.add(cloud, origin)
    world.body.command_positions(world.q_start[7:], world.gains)
    return fused.cloud()


def planning_config(perception: str, config=None):
    """The planner config (default config/planner.yaml) for clouds of ``perception``: a
    segmentation's with the border of zero-friction regions on (planning.config.for_segmentation)."""
    config = config or load_planner_config()
    return config if perception == "ground-truth" else for_segmentation(config)


def scenario_cloud(scenario: Scenario, perception: str, model: Path, world: SimWorld | None = None,
                   materials: MaterialTable | None = None) -> FrictionCloud:
    """The friction cloud planning works on: the scenario's ground truth (its friction from
    ``materials``' p.d.f.s, default config/materials.yaml), or SegNet on the robot's head scan (in
    ``world``, or a world built for the purpose)."""
    if perception not in PERCEPTIONS:
        raise RunScenarioError(f"unknown perception {perception!r}; choose one of {', '.join(PERCEPTIONS)}")
    config = load_planner_config()
    if perception == "ground-truth":
        return ground_truth_cloud(scenario, config.cloud_spacing, config.eta, materials)

    own = world is None
    world = world or SimWorld.build(scenario)
    try:
        return perceived_cloud(world, Path(model), config.eta)
    finally:
        if own:
            world.close()


def _reached(report: ExecutionReport, world: SimWorld, scenario: Scenario) -> tuple[bool, dict]:
    poses = world.body.link_poses()
    out, ok = {}, True
    for side, goal in (("l", scenario.goal.left), ("r", scenario.goal.right)):
        p = poses[f"{side}_sole"]
        dist = float(np.hypot(p[0, 3] - goal.x, p[1, 3] - goal.y))
        yaw = float(np.arctan2(p[1, 0], p[0, 0]))
        dyaw = abs((yaw - goal.yaw + np.pi) % (2 * np.pi) - np.pi)
        out[side] = {"position_error_m": dist, "yaw_error_rad": dyaw}
        ok &= dist <= GOAL_POSITION_TOLERANCE and dyaw <= GOAL_YAW_TOLERANCE
    return bool(ok and not report.fell), out


def _slip_per_material(report: ExecutionReport) -> dict[str, float]:
    """Per material, the largest slip [m] of a sole whose centre was on it: where the robot slid."""
    names = load_materials().names
    out: dict[str, float] = {}
    for trace in report.feet.values():
        for m in np.unique(trace.material[trace.in_contact]):
            key = names[m] if m >= 0 else "none"
            worst = float(trace.slip[trace.in_contact & (trace.material == m)].max())
            out[key] = max(out.get(key, 0.0), worst)
    return out


def _friction_demand(report: ExecutionReport, scenario: Scenario, near_limit: float = 0.95) -> dict:
    """The executed contacts against the true friction of the ground under each sole, while the
    contact carries at least the execution's contact force (config/world.yaml, ~10 % of the weight:
    touch-down and lift-off under near-zero normal force are no friction demand): the largest
    measured RCOF / true μ, where it happened, and how many such samples were within ``near_limit``
    of the limit (the contact at the edge of its friction cone). The true μ is the highest of the
    materials under the sole rectangle (``FootTrace.friction_limit``; the one under its centre
    where the trace has none): PyBullet's Coulomb contact never exceeds a contact point's μ, and a
    sole across wood and ceramic can push on the ceramic, so a ratio of 1 means the contact was at
    the limit, sliding or about to."""
    names = load_materials().names
    worst, where, at_limit, samples = 0.0, None, 0, 0
    for side, trace in report.feet.items():
        for i in np.flatnonzero(trace.in_contact):
            m = int(trace.material[i])
            if m < 0:
                continue
            has_limit = trace.friction_limit is not None and np.isfinite(trace.friction_limit[i])
            limit = float(trace.friction_limit[i]) if has_limit else \
                float(scenario.friction_at(*trace.sole_xy[i]))  # ≥ the centre's
            ratio = float(trace.rcof[i]) / limit
            samples += 1
            at_limit += ratio >= near_limit
            if ratio > worst:
                worst, where = ratio, {"foot": side, "time_s": float(report.times[i]), "material": names[m],
                                       "rcof": float(trace.rcof[i]), "normal_force_n": float(trace.normal_force[i]),
                                       "friction_limit": limit}
    return {"max_rcof_over_true_friction": worst, "worst_contact": where, "contact_samples": samples,
            "contact_samples_near_friction_limit": at_limit}


def stances_per_material(plan: FootstepPlan, scenario: Scenario) -> dict[str, int]:
    """Per material name, how many feet of the plan's stances stand on it (by the sole centre)."""
    names = load_materials().names
    counts: dict[str, int] = {}
    for s in plan.stances:
        for f in s.contacts().values():
            m = int(scenario.material_at(f.x, f.y))
            key = names[m] if m >= 0 else "none"
            counts[key] = counts.get(key, 0) + 1
    return counts


def footsteps_per_material(plan: FootstepPlan, scenario: Scenario) -> dict[str, int]:
    """Per material name, how many of the plan's distinct footsteps land on it (by the sole centre;
    the start soles included): the paper's "times wood is stepped on"."""
    names = load_materials().names
    counts: dict[str, int] = {}
    for _, f in plan.footsteps():
        m = int(scenario.material_at(f.x, f.y))
        key = names[m] if m >= 0 else "none"
        counts[key] = counts.get(key, 0) + 1
    return counts


def perceived_friction(cloud: FrictionCloud, scenario: Scenario) -> dict[str, dict]:
    """What the cloud says on each true material of the floor: the median and 5th percentile of Q
    over its floor points there, and the share with Q > 0.05 (ground the planner can use at all)."""
    names = load_materials().names
    c = cloud.flat_valid() if cloud.organized else cloud
    floor = np.isfinite(c.xyz).all(axis=1) & (np.abs(c.xyz[:, 2]) < 0.03)
    xy, q = c.xyz[floor, :2], c.friction_quantile[floor]
    true = scenario.material_at(xy[:, 0], xy[:, 1])
    out = {}
    for m in np.unique(true[true >= 0]):
        qm = q[true == m]
        out[names[int(m)]] = {"points": int(qm.size), "median_q": float(np.median(qm)),
                              "p05_q": float(np.percentile(qm, 5)), "share_q_above_0.05": float(np.mean(qm > 0.05))}
    return out


def run_scenario(path: Path | str, out: Path | str, perception: str = "ground-truth", planner: str = "friction",
                 model: Path | str = DEFAULT_MODEL, frames: int = 4, materials: MaterialTable | None = None,
                 friction_memory: Path | str | None = None, corrections: Path | str | None = None,
                 replan: "RecedingHorizonParams | None" = None) -> RunResult:
    """Run the whole pipeline; writes ``out``/result.json, cloud.png, plan.json, plan.png, zmp.png,
    walk_*.png (and memory.png with a friction memory). ``materials``: the friction p.d.f.s the planner believes (default
    config/materials.yaml; the ground-truth cloud is built from them; the floor's physics stays the
    scenario's). ``friction_memory``: a friction memory file (knowledge/friction_memory.py; a new
    one where it does not exist yet): the plan believes what it learned (per material, and the places
    where experience lowered friction cap it), and the run's executed contacts are added to it and
    saved. ``replan``: walk with receding-horizon replanning (receding_horizon.py): every few steps
    the chain plans again from where they end, on the world as it is then (ground-truth perception);
    result.json's ``replanning`` lists the replans, and replans.png overlays the plans (the
    whole-body figures, ``wholebody_cost``, ``planned_rcof`` and ``wholebody``, stay the first plan's)."""
    from friction_walk.wholebody.params import load_wholebody_params
    from friction_walk.wholebody.pipeline import WholeBodyPlanner
    from friction_walk.wholebody.plot import plot_zmp

    from friction_walk.knowledge.corrections import apply_corrections, load_corrections

    scenario = load_scenario(path)
    if replan is not None and perception != "ground-truth":
        raise RunScenarioError("replanning while walking runs on ground-truth perception only for now: the "
                               "head scan of the SegNet perception is made standing (issue 22)")
    regions = load_corrections(corrections, materials) if corrections is not None else []
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    config = load_planner_config()
    timings: dict[str, float] = {}
    summary: dict = {"scenario": scenario.name, "perception": perception, "planner": planner}
    memory = None
    if friction_memory is not None:
        from friction_walk.knowledge.friction_memory import FrictionMemory

        memory = FrictionMemory.load(friction_memory, materials) if Path(friction_memory).exists() \
            else FrictionMemory(materials)
        summary["friction_memory"] = {"file": str(friction_memory), "observations_before": len(memory.observations)}
        materials = memory.planning_materials(config.eta)
    world = SimWorld.build(scenario)
    try:
        t = time.perf_counter()
        # what the robot sees at the start: the world before any of the scenario's later changes
        cloud = scenario_cloud(world.scenario, perception, Path(model), world, materials)
        timings["perception"] = time.perf_counter() - t
        if regions:
            cloud = apply_corrections(cloud, regions, config.eta, materials)
            summary["corrections"] = {"file": str(corrections), "regions": [r.material for r in regions]}
        plot_cloud(cloud, out / "cloud.png", f"{scenario.name}: the friction cloud ({perception} perception)")
        summary["perceived_friction"] = perceived_friction(cloud, scenario)
        # what a process pays once, before its first plan: the oracle tables and their bounds, numba's
        # cache of the planner's kernels (a tiny plan loads them); timed apart from the plan itself
        t = time.perf_counter()
        oracle = default_oracle(world.robot, config)
        warm_up(oracle, config)
        timings["planner_setup"] = time.perf_counter() - t
        t = time.perf_counter()
        planned = plan_on_cloud(cloud, scenario, planner, planning_config(perception, config), oracle,
                                from_camera=perception != "ground-truth", materials=materials, caps=memory)
        plan = planned.plan
        timings["footstep_planning"] = time.perf_counter() - t
        plan.save(out / "plan.json")
        plot_plan(cloud, plan, scenario.start, scenario.goal, sole_size(), out / "plan.png",
                  f"{scenario.name} ({planner} planner, {perception} perception)")
        summary.update(plan_found=plan.plan_found, n_stances=len(plan.stances), cost=plan.cost if plan.plan_found else None)
        if not plan.plan_found:
            summary.update(reason=plan.reason, reached_goal=False, fell=False, max_slip_m=0.0, slipped=False,
                           safe=False, timings_s=timings)
            (out / "result.json").write_text(json.dumps(summary, indent=2) + "\n")
            return RunResult(summary, plan, None)
        # a walk that replans looks at the steps ahead (wholebody/gaze.py): its replans use what it sees
        wb_params = load_wholebody_params().looking_ahead(replan is not None)
        wb = WholeBodyPlanner(robot=world.robot, params=wb_params, scenario=scenario).plan(plan, q_start=world.q_start)
        timings.update({f"wholebody_{k}": v for k, v in wb.timings_s.items()})
        plot_zmp(wb, out / "zmp.png", f"{scenario.name}: multibody ZMP after stabilization")
        shots = np.linspace(0.0, wb.duration, frames)
        taken: list[np.ndarray] = []

        def snapshot(t_now: float) -> None:
            if len(taken) < frames and t_now >= shots[len(taken)]:
                taken.append(robot_snapshot(world.client, world.body.base_pose()[:3, 3]))
        t = time.perf_counter()
        if replan is None:
            report = Executor(world).run(wb.trajectory, settle=1.0, on_step=snapshot)
            walked_plan, windows = plan, stance_windows(wb.waypoint_times, len(plan.stances), np.inf)
            stance_rcof = [wb.stance_rcof(k) for k in range(len(plan.stances))]
            duration = wb.duration
        else:
            from friction_walk.knowledge.friction_memory import FrictionMemory
            from friction_walk.model.leg_ik import LegIK
            from friction_walk.receding_horizon import CapsBesides, truncated, walk

            # what the monitor learns mid-walk: the run's own memory, saved only with --friction-memory
            learning = memory if memory is not None else FrictionMemory(materials)
            observed: set[tuple] = set()
            bodies = [WholeBodyPlanner(robot=world.robot, params=wb_params, scenario=scenario)]  # rebuilt when boxes appear

            def replan_from(stance, origin, now: float):
                current = world.scenario  # the world as it is now: the changes due by the sim clock applied
                # what a slip taught mid-walk caps the places it happened (the memory's caps); the
                # materials keep the belief the walk began with (one slip is about a place, not about
                # every tile of its class; the material posteriors move between runs, with more evidence)
                seen = scenario_cloud(current, perception, Path(model), world, materials)
                if regions:
                    seen = apply_corrections(seen, regions, config.eta, materials)
                start = Stance(*(FootPose(f.x, f.y, f.yaw) for f in (stance.left, stance.right)))
                caps = CapsBesides(learning, [start.left, start.right], sole_size())
                again = plan_on_cloud(seen, dataclass_replace(current, start=start), planner, config, oracle,
                                      materials=materials, caps=caps, lift_first=origin.lift_first).plan
                if not again.plan_found:
                    return f"no footstep plan: {again.reason}"
                again = truncated(again, replan.wholebody_steps)
                if bodies[0].scenario.obstacles != current.obstacles:
                    bodies[0] = WholeBodyPlanner(robot=world.robot, params=wb_params, scenario=current)
                body = bodies[0].plan(again, q_start=origin.q, running=origin.waist)
                if not body.sqp.converged:
                    return f"the whole-body optimization did not converge ({body.sqp.status})"
                return again, body

            def stand(held, q):  # a halt after a failed replan: the robot stands where it is
                body = bodies[0].plan(held, q_start=q)
                return body if body.sqp.converged else f"cannot plan standing ({body.sqp.status})"

            def learn(so_far, executed) -> None:  # an alarm: the footsteps so far go to the memory
                contacts = with_mixtures(executed_contacts(executed, *so_far.executed(), load_materials().names),
                                         cloud, sole_size())
                fresh = [c.as_dict() for c in contacts if footstep_key(c.as_dict()) not in observed]
                learning.observe_contacts(fresh, sole_size())
                observed.update(footstep_key(c) for c in fresh)

            walked = walk(Executor(world), plan, wb, replan_from, LegIK(world.robot), replan, settle=1.0,
                          on_step=snapshot, on_alarm=learn, stand=stand)
            report = walked.report
            walked_plan, windows, stance_rcof = walked.executed()
            duration = walked.trajectory.duration
            summary["replanning"] = {"horizon_steps": replan.horizon_steps, "blend_s": replan.blend_s,
                                     "replans": [r.as_dict() for r in walked.replans],
                                     "spliced": sum(r.spliced for r in walked.replans),
                                     "late_plans": walked.late_plans,
                                     "halts": [{"time_s": t, "stops_at_s": at, "reason": why}
                                               for t, at, why in walked.halts],
                                     "alarms": [a.as_dict() for a in walked.alarms]}
            joined = iter(r for r in walked.replans if r.spliced)
            labels = ["plan at 0.0 s"] + [f"halted at {seg.offset:.1f} s" if "halt" in seg.plan.extra else
                                          (lambda r: f"plan at {r.time_s:.1f} s, from {r.seam_s:.1f} s")(next(joined))
                                          for seg in walked.segments[1:]]
            plot_plans(scenario_cloud(world.scenario, perception, Path(model), world, materials),
                       [seg.plan for seg in walked.segments], scenario.start, scenario.goal, sole_size(),
                       out / "replans.png", f"{scenario.name}: the plan at each replan over the world at the end "
                       f"({planner} planner, {walked.late_plans} of {len(walked.replans)} replans late)", labels)
        timings["execution"] = time.perf_counter() - t
        for i, img in enumerate(taken):
            cv2.imwrite(str(out / f"walk_{i}.png"), img[:, :, ::-1])
        reached, errors = _reached(report, world, scenario)
        # each contact against the friction demand of its own stance (a fast step on carpet says
        # nothing about a slow one on grass)
        margins = [f.friction - stance_rcof[k] for k, s in enumerate(walked_plan.stances)
                   for f in s.contacts().values() if math.isfinite(f.friction)]
        contacts = with_mixtures(executed_contacts(report, walked_plan, windows, stance_rcof, load_materials().names),
                                 cloud, sole_size())
        table = load_materials()
        # a sole on a zero-friction class (cloth, water, ...), e.g. a towel dropped after the plan
        untraversable = sorted({c.material for c in contacts if c.material in table.names
                                and not table.by_name(c.material).traversable})
        summary.update(
            reached_goal=reached, goal_errors=errors, fell=report.fell, fall_reason=report.fall_reason,
            max_slip_m=report.max_slip, slipped=report.max_slip >= SLIP_LIMIT,
            stepped_on_untraversable=untraversable,
            safe=reached and not report.fell and report.max_slip < SLIP_LIMIT and not untraversable,
            max_slip_per_material_m=_slip_per_material(report),
            max_measured_rcof=report.max_sustained_rcof, max_peak_rcof=report.max_rcof,
            **_friction_demand(report, scenario),
            stances_per_material=stances_per_material(walked_plan, scenario),
            footsteps_per_material=footsteps_per_material(walked_plan, scenario),
            trajectory_duration_s=duration, wholebody_cost=wb.cost, planned_rcof=wb.rcof,
            min_friction_margin=min(margins) if margins else None, timings_s=timings,
            wholebody=wb.summary(), contact_calibration=calibration(contacts),
            contacts=[c.as_dict() for c in contacts],
        )
        if memory is not None:
            seen_before = observed if replan is not None else set()  # learned mid-walk already
            summary["friction_memory"]["added"] = len(seen_before) + memory.observe_contacts(
                [c for c in summary["contacts"] if footstep_key(c) not in seen_before], sole_size())
            memory.save(friction_memory)
            from friction_walk.knowledge.memory_plot import plot_memory

            plot_memory(cloud, memory, config.eta, out / "memory.png",
                        f"{scenario.name}: the friction memory after this run ({len(memory.observations)} footsteps)")
        (out / "result.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
        return RunResult(summary, plan, report)
    finally:
        world.close()
