"""The ``friction_walk`` command line. Each subcommand is a thin shell over a library call.

Errors of the library (``FrictionWalkError``) end the command with a one-line message and exit
code 2; no traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from friction_walk.errors import FrictionWalkError


def _cmd_stand(args: argparse.Namespace) -> int:
    """Stand the robot on a flat floor in PyBullet, write a picture and a report."""
    import cv2

    from friction_walk.config import load_robot_config
    from friction_walk.plots import plot_standing
    from friction_walk.sim.standing import StandingSimulation

    if args.duration <= 0:
        raise FrictionWalkError(f"--duration must be positive, got {args.duration}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sim = StandingSimulation(load_robot_config(Path(args.config)))
    try:
        t0 = time.perf_counter()
        report = sim.run(args.duration)
        wall = time.perf_counter() - t0
        cv2.imwrite(str(out / "stand.png"), sim.snapshot()[:, :, ::-1])
    finally:
        sim.close()
    plot_standing(report, out / "stand_plot.png")
    summary = {
        "duration_s": args.duration,
        "fell": bool(report.pelvis_height_range > 0.02),
        "pelvis_height_start_m": float(report.pelvis_height[0]),
        "pelvis_height_range_m": report.pelvis_height_range,
        "max_sole_drift_m": report.max_sole_drift,
        "wall_time_s": wall,
    }
    (out / "stand.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"stood {args.duration:.1f} s in {wall:.1f} s: pelvis height varied {1000 * report.pelvis_height_range:.2f} mm, "
          f"soles drifted {1000 * report.max_sole_drift:.3f} mm -> {out}/stand.png, stand_plot.png, stand.json")
    return 0


def _cmd_generate_urdf(args: argparse.Namespace) -> int:
    """Write urdf/wabian2.urdf from urdf/wabian2_dimensions.yaml (or check it is up to date)."""
    from friction_walk.model.urdf_gen import generate_urdf
    from friction_walk.paths import ROBOT_URDF, URDF_DIMENSIONS

    text = generate_urdf(Path(args.dimensions))
    target = Path(args.out) if args.out else ROBOT_URDF
    if args.check:
        if not target.exists() or target.read_text() != text:
            raise FrictionWalkError(f"{target} is stale: run `friction_walk generate-urdf`")
        print(f"{target} is up to date with {URDF_DIMENSIONS}")
        return 0
    target.write_text(text)
    print(f"wrote {target}")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    """Render the head camera's view at the start stance: rgb.png, depth.npy, labels.png, camera_info.yaml."""
    import cv2
    import numpy as np
    import yaml

    from friction_walk.scenario import load_scenario
    from friction_walk.sim.world import LEFT_OPTICAL, SimWorld

    scenario = load_scenario(args.scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    world = SimWorld.build(scenario)
    try:
        camera = world.config.camera
        if args.width or args.height:
            if not (args.width and args.height and args.width >= 8 and args.height >= 8):
                raise FrictionWalkError("--width and --height go together and must be >= 8 px")
            camera = camera.scaled(args.width, args.height)
        frame = world.render_camera("left", camera)
        labels = world.label_image(frame.segmentation)
    finally:
        world.close()
    cv2.imwrite(str(out / "rgb.png"), frame.rgb[:, :, ::-1])
    np.save(out / "depth.npy", frame.depth.astype(np.float32), allow_pickle=False)
    cv2.imwrite(str(out / "labels.png"), labels)
    info = camera.camera_info(LEFT_OPTICAL)
    info["pose_in_world"] = {"rows": 4, "cols": 4, "data": frame.pose.reshape(-1).tolist()}
    (out / "camera_info.yaml").write_text(yaml.safe_dump(info, sort_keys=False))
    seen = sorted({int(v) for v in np.unique(labels)} - {255})
    print(f"{scenario.name}: {camera.width}x{camera.height} view, materials seen {seen} -> {out}/")
    return 0


def _cmd_textures(args: argparse.Namespace) -> int:
    """Write a contact sheet of the procedural material textures (one row per material)."""
    import cv2
    import numpy as np

    from friction_walk.materials import load_materials
    from friction_walk.sim.textures import contact_sheet

    names = load_materials().names
    half = (len(names) + 1) // 2
    seeds = tuple(range(args.seeds))
    left, right = (contact_sheet(part, seeds, args.tile, args.px_per_m) for part in (names[:half], names[half:]))
    if right.shape[0] < left.shape[0]:
        right = np.pad(right, ((0, left.shape[0] - right.shape[0]), (0, 0), (0, 0)), constant_values=255)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), np.hstack([left, right])[:, :, ::-1])
    print(f"wrote {out}: {len(names)} materials x {len(seeds)} seeds")
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    """Footstep planning only: DIR/plan.json (DESIGN.md section 6) and DIR/plan.png."""
    from friction_walk.model.dimensions import sole_size
    from friction_walk.planning.plan_plot import plot_plan
    from friction_walk.planning.scenario_planning import plan_on_cloud
    from friction_walk.knowledge.corrections import apply_corrections, load_corrections
    from friction_walk.planning.config import load_planner_config
    from friction_walk.run_scenario import planning_config, scenario_cloud
    from friction_walk.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    regions = load_corrections(args.corrections) if args.corrections else []
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cloud = apply_corrections(scenario_cloud(scenario, args.perception, Path(args.model)), regions,
                              load_planner_config().eta)
    plan = plan_on_cloud(cloud, scenario, args.planner, planning_config(args.perception),
                         from_camera=args.perception == "segnet").plan
    plan.save(out / "plan.json")
    plot_plan(cloud, plan, scenario.start, scenario.goal, sole_size(), out / "plan.png",
              f"{scenario.name} ({args.planner} planner, {args.perception} perception)")
    if plan.plan_found:
        print(f"{scenario.name}: plan of {len(plan.stances)} stances, cost {plan.cost:.0f}, bound {plan.epsilon:.2f}, "
              f"{plan.expansions} expansions in {plan.planning_time_s:.2f} s -> {out}/plan.json, plan.png")
        return 0
    print(f"{scenario.name}: no plan: {plan.reason} -> {out}/plan.json")
    return 1


def _cmd_replan(args: argparse.Namespace) -> int:
    """Plan again a request the footstep planner node saved when its plan failed
    (``~failed_plan_dir``): the map of that instant, the stances and the node's settings, offline.
    Writes DIR/plan.json and DIR/plan.png (the map's friction and the plan, or the start and goal)."""
    from friction_walk.model.dimensions import sole_size
    from friction_walk.planning.plan_plot import plot_plan
    from friction_walk.planning.plan_request import load_plan_request, replan

    request = load_plan_request(Path(args.request))
    plan = replan(request)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plan.save(out / "plan.json")
    name = Path(args.request).name
    plot_plan(request.cloud, plan, request.start, request.goal, sole_size(), out / "plan.png",
              f"{name} ({len(request.cloud.xyz)} map points)")
    print(f"{name}: live: {request.reason or 'no reason recorded'}")
    if plan.plan_found:
        print(f"{name}: replanned: {len(plan.stances)} stances, cost {plan.cost:.0f}, {plan.expansions} expansions "
              f"in {plan.planning_time_s:.2f} s -> {out}/plan.json, plan.png")
        return 0
    print(f"{name}: replanned: no plan: {plan.reason} -> {out}/plan.json, plan.png")
    return 1


def _cmd_build_oracle(args: argparse.Namespace) -> int:
    """Fill the oracle tables by running the whole-body pipeline (optimization, interpolation, ZMP
    stabilization) on every sampled transition of config/planner.yaml's oracle grid; write them as
    a versioned .npz, which the planner reads (oracle.kind: tables, the default)."""
    from friction_walk.planning.config import load_planner_config
    from friction_walk.batch.oracle_build import build_tables
    from friction_walk.planning.oracle_plot import plot_oracle_tables
    from friction_walk.planning.oracle_tables import OracleTables

    if args.plot_only and not args.plot:
        raise FrictionWalkError("--plot-only draws the tables: give --plot PNG")
    config = load_planner_config()
    out = Path(args.out) if args.out else config.oracle_tables
    if args.plot_only:
        tables = OracleTables.load(out)
    else:
        tables = build_tables(config.oracle_grid, workers=args.workers, progress=not args.quiet,
                              scheduler=args.scheduler)
        tables.save(out)
        m = tables.meta
        failed = f"{sum(m['failures'].values())} failed {m['failures']}" if m["failures"] else "none failed"
        print(f"oracle tables: {m['runs']} pipeline runs in {m['build_time_s']:.0f} s, {failed} -> {out}")
    if args.plot:
        print(f"picture of the tables -> {plot_oracle_tables(tables, args.plot)}")
    return 0


def _cmd_suite(args: argparse.Namespace) -> int:
    """Seeded random scenes, each walked friction-aware and friction-blind, from ground truth and
    from SegNet, on a local Dask cluster (or --scheduler): DIR/suite.json, suite.jsonl (as runs
    finish; --resume continues from it), report.md, the scenes and every run's files."""
    from friction_walk.suite.report import summarize
    from friction_walk.suite.runner import run_suite

    suite = run_suite(args.count, args.seed, args.out, tuple(args.planners.split(",")),
                      tuple(args.perceptions.split(",")), args.wet_share, args.workers, args.scheduler, args.resume,
                      progress=not args.quiet)
    for r in summarize(suite):
        rate = "-" if r["safe_rate"] is None else f"{r['safe_rate']:.2f}"
        print(f"{r['planner']:8s} {r['perception']:12s} safe on feasible scenes {r['safe']}/{r['feasible']} ({rate}); "
              f"infeasible without a plan {r['infeasible_no_plan']}/{r['infeasible']}; slipped {r['slipped']}, "
              f"fell {r['fell']}")
    print(f"{len(suite['runs'])} runs -> {args.out}/suite.json, {args.out}/report.md")
    return 0


def _cmd_experiment(args: argparse.Namespace) -> int:
    """The paper's section V-C in simulation: situation 1 (wood and ceramic) and situation 2 (a
    cloth laid where plan 1 stepped on the ceramic), each walked friction-aware and blind, from
    ground truth and SegNet, on a local Dask cluster (or --scheduler): DIR/experiment.md beside the
    paper's figures, experiment.json, the Fig. 6 pictures and every run's files."""
    from friction_walk.experiment.lab import run_lab_experiment

    result = run_lab_experiment(args.out, args.scene, args.cloth_on, tuple(args.perceptions.split(",")), args.model,
                                args.workers, args.scheduler, progress=not args.quiet)
    for situation, runs in result["situations"].items():
        for key, r in runs.items():
            what = (f"{r.get('n_stances')} stances, walked {r.get('trajectory_duration_s', 0):.1f} s, reached "
                    f"{r.get('reached_goal')}, fell {r.get('fell')}" if r.get("plan_found") else f"no plan: {r.get('reason')}")
            print(f"situation {situation} {key:24s} {what}")
    print(f"-> {args.out}/experiment.md, {args.out}/experiment.json")
    return 0


def _cmd_bag_to_clouds(args: argparse.Namespace) -> int:
    """Friction clouds (PLY with friction attributes) and quantile images from a ROS 1 bag, without ROS."""
    from friction_walk.perception.bag_to_clouds import bag_to_clouds
    from friction_walk.perception.pipeline import FrictionPerception, PerceptionParams

    perception = FrictionPerception(args.model, PerceptionParams(eta=args.eta))
    results = bag_to_clouds(Path(args.bag), Path(args.out), perception, args.max_frames,
                            depth_source=args.depth_source, baseline=args.baseline)
    for r in results:
        print(f"{r.stamp:.3f}: {r.points} points -> {r.ply}")
    print(f"{len(results)} frames -> {args.out}/")
    return 0


def _cmd_run_scenario(args: argparse.Namespace) -> int:
    """The whole pipeline on a scenario, executed in PyBullet: DIR/result.json and pictures."""
    from friction_walk.run_scenario import run_scenario

    replan = None
    if args.replan:
        from friction_walk.receding_horizon import RecedingHorizonParams

        replan = RecedingHorizonParams(horizon_steps=args.horizon, force_ratio_share=args.force_alarm)
    result = run_scenario(args.scenario, args.out, args.perception, args.planner, args.model,
                          friction_memory=args.friction_memory, corrections=args.corrections, replan=replan)
    s = result.summary
    if not s["plan_found"]:
        print(f"{s['scenario']}: no plan: {s.get('reason', '')} -> {args.out}/result.json")
        return 1
    replans = s.get("replanning")
    again = (f", {replans['spliced']} of {len(replans['replans'])} replans taken ({replans['late_plans']} late), "
             f"{len(replans['alarms'])} monitor alarms, {len(replans['halts'])} halts" if replans else "")
    print(f"{s['scenario']}: {s['n_stances']} stances, walked {s['trajectory_duration_s']:.1f} s{again}: reached_goal="
          f"{s['reached_goal']} fell={s['fell']} max_slip={1000 * s['max_slip_m']:.1f} mm -> {args.out}/result.json")
    return 0 if s["reached_goal"] else 1


def build_parser() -> argparse.ArgumentParser:
    from friction_walk import __version__
    from friction_walk.paths import CONFIG_DIR, URDF_DIMENSIONS

    parser = argparse.ArgumentParser(
        prog="friction_walk",
        description="Vision-based friction estimation and biped walking on slippery terrain "
                    "(Brandão et al.). PyBullet stands in for the robot.",
    )
    parser.add_argument("--version", action="version", version=f"friction_walk {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("stand", help="stand the robot in PyBullet and write a picture of it",
                       description=_cmd_stand.__doc__)
    p.add_argument("--duration", type=float, default=5.0, help="simulated time [s] (default 5)")
    p.add_argument("--out", default="out/stand", help="output folder (default out/stand)")
    p.add_argument("--config", default=str(CONFIG_DIR / "robot.yaml"), help="robot/simulation config YAML")
    p.set_defaults(func=_cmd_stand)

    from friction_walk.paths import DEFAULT_MODEL as _MODEL

    p = sub.add_parser("run-scenario", help="the whole pipeline on a scenario, executed in PyBullet",
                       description=_cmd_run_scenario.__doc__)
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--out", default="out/run", help="output folder (default out/run)")
    p.add_argument("--perception", default="ground-truth", choices=["ground-truth", "segnet"],
                   help="ground-truth: the scenario's materials; segnet: the model on the head camera's view")
    p.add_argument("--planner", default="friction", choices=["friction", "blind"], help="footstep planner")
    p.add_argument("--model", default=str(_MODEL), help="SegNet checkpoint for --perception segnet")
    p.add_argument("--friction-memory", default=None, metavar="FILE.npz",
                   help="plan on what this friction memory learned (per material and place), then add the run's executed "
                        "contacts to it (created when missing)")
    p.add_argument("--corrections", default=None, metavar="FILE.yaml",
                   help="an operator's corrections (YAML: regions of a polygon and a material, in the map "
                        "frame): the map takes those materials there for sure")
    p.add_argument("--replan", action="store_true",
                   help="replan while walking (receding horizon, ground-truth perception): every --horizon steps "
                        "the chain plans again from where they end, on the world as it is then")
    p.add_argument("--horizon", type=int, default=1, metavar="STEPS",
                   help="with --replan: footsteps executed from each plan before the next takes over (default 1)")
    p.add_argument("--force-alarm", type=float, default=0.95, metavar="SHARE",
                   help="with --replan: a loaded sole whose held force ratio reaches SHARE x the quantile Q its plan "
                        "counted on halts the robot, which plans on standing (default 0.95; 0: off)")
    p.set_defaults(func=_cmd_run_scenario)

    p = sub.add_parser("plan", help="plan footsteps for a scenario (plan.json and a picture)",
                       description=_cmd_plan.__doc__)
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--out", default="out/plan", help="output folder (default out/plan)")
    p.add_argument("--perception", default="ground-truth", choices=["ground-truth", "segnet"],
                   help="ground-truth: the scenario's materials (default); segnet: the model on the head camera")
    p.add_argument("--planner", default="friction", choices=["friction", "blind"],
                   help="friction: chance-constrained (default); blind: every surface has high friction")
    p.add_argument("--model", default=str(_MODEL), help="SegNet checkpoint for --perception segnet")
    p.add_argument("--corrections", default=None, metavar="FILE.yaml",
                   help="an operator's corrections (YAML: regions of a polygon and a material, in the map "
                        "frame): the map takes those materials there for sure")
    p.set_defaults(func=_cmd_plan)

    p = sub.add_parser("replan", help="plan again a failed request the footstep planner node saved (~failed_plan_dir)",
                       description=_cmd_replan.__doc__)
    p.add_argument("request", help="failed_plan_<stamp>.npz")
    p.add_argument("--out", default="out/replan", help="output folder (default out/replan)")
    p.set_defaults(func=_cmd_replan)

    p = sub.add_parser("render", help="render the head camera's view of a scenario at the start stance",
                       description=_cmd_render.__doc__)
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--out", default="out/render", help="output folder (default out/render)")
    p.add_argument("--width", type=int, default=0, help="image width [px] (default: config/world.yaml)")
    p.add_argument("--height", type=int, default=0, help="image height [px]")
    p.set_defaults(func=_cmd_render)

    p = sub.add_parser("textures", help="write a contact sheet of the material textures",
                       description=_cmd_textures.__doc__)
    p.add_argument("--out", default="out/materials.png", help="PNG to write (default out/materials.png)")
    p.add_argument("--seeds", type=int, default=3, help="samples per material (default 3)")
    p.add_argument("--tile", type=float, default=0.5, help="side of each sample [m] (default 0.5)")
    p.add_argument("--px-per-m", type=float, default=200.0, help="texture resolution [px/m] (default 200)")
    p.set_defaults(func=_cmd_textures)

    from friction_walk.paths import DEFAULT_MODEL, SCENARIO_DIR

    p = sub.add_parser("bag-to-clouds", help="friction clouds and quantile images from a recorded bag (no ROS needed)",
                       description=_cmd_bag_to_clouds.__doc__)
    p.add_argument("bag", help="ROS 1 bag with the Multisense colour (raw or /compressed), a depth and camera_info")
    p.add_argument("--out", default="out/bag_clouds", help="output folder (default out/bag_clouds)")
    p.add_argument("--model", default=str(DEFAULT_MODEL), help="SegNet checkpoint (default: the shipped model)")
    p.add_argument("--eta", type=float, default=0.95, help="chance-constraint level (default 0.95)")
    p.add_argument("--max-frames", type=int, default=None, help="process at most this many frames")
    p.add_argument("--depth-source", default="auto",
                   choices=["auto", "depth", "openni_depth", "disparity", "disparity_image"],
                   help="which depth to use (default auto: /multisense/depth, else openni_depth, else "
                        "disparity_image, else the mono16 disparity)")
    p.add_argument("--baseline", type=float, default=None,
                   help="[m] stereo baseline for a mono16 disparity when the bag has no right camera_info")
    p.set_defaults(func=_cmd_bag_to_clouds)

    p = sub.add_parser("suite", help="random scenes walked friction-aware and blind, on a Dask cluster",
                       description=_cmd_suite.__doc__)
    p.add_argument("--count", type=int, default=10, help="scenes (default 10)")
    p.add_argument("--seed", type=int, default=0, help="the same seed gives the same scenes (default 0)")
    p.add_argument("--out", default="out/suite", help="output folder (default out/suite)")
    p.add_argument("--wet-share", type=float, default=0.0, help="share of patches that are wet (default 0)")
    p.add_argument("--planners", default="friction,blind", help="comma-separated (default friction,blind)")
    p.add_argument("--perceptions", default="ground-truth,segnet", help="comma-separated (default both)")
    p.add_argument("--workers", type=int, default=None, help="local Dask workers (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="a Dask scheduler to run on")
    p.add_argument("--resume", action="store_true", help="keep the runs in DIR/suite.jsonl, run the rest")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_suite)

    p = sub.add_parser("experiment", help="the paper's lab experiment (section V-C) in simulation",
                       description=_cmd_experiment.__doc__)
    p.add_argument("which", choices=["lab"], help="the experiment (lab: wood, ceramic, then a cloth)")
    p.add_argument("--out", default="out/experiment", help="output folder (default out/experiment)")
    p.add_argument("--scene", default=str(SCENARIO_DIR / "lab_wood_ceramic.yaml"),
                   help="situation 1's scenario (default scenarios/lab_wood_ceramic.yaml)")
    p.add_argument("--cloth-on", default="ceramic", help="the material the cloth is laid on (default ceramic)")
    p.add_argument("--perceptions", default="ground-truth,segnet,paper-quantiles",
                   help="comma-separated (default all three; paper-quantiles: ground truth with the paper's Q "
                        "for wood and ceramic, 0.1 and 0.4)")
    p.add_argument("--model", default=str(DEFAULT_MODEL), help="SegNet checkpoint (default: the shipped model)")
    p.add_argument("--workers", type=int, default=None, help="local Dask workers (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="a Dask scheduler to run on")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_experiment)

    p = sub.add_parser("build-oracle", help="fill the oracle tables by running the whole-body pipeline",
                       description=_cmd_build_oracle.__doc__)
    p.add_argument("--out", default=None, help="tables to write (default: config/planner.yaml oracle.tables)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local Dask cluster (default: one per core; 1 = no cluster, "
                        "this process)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run the jobs on this Dask scheduler's workers instead of a local cluster")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--plot", default=None, metavar="PNG", help="also write a picture of the tables")
    p.add_argument("--plot-only", action="store_true", help="no build: picture the tables at --out (with --plot)")
    p.set_defaults(func=_cmd_build_oracle)

    from friction_walk.perception.commands import register as register_perception

    register_perception(sub)  # make-dataset, train, evaluate, segment

    p = sub.add_parser("generate-urdf", help="regenerate the robot URDF from its documented dimensions",
                       description=_cmd_generate_urdf.__doc__)
    p.add_argument("--dimensions", default=str(URDF_DIMENSIONS), help="dimensions YAML")
    p.add_argument("--out", default=None, help="URDF to write (default urdf/wabian2.urdf)")
    p.add_argument("--check", action="store_true", help="only check that the URDF is up to date")
    p.set_defaults(func=_cmd_generate_urdf)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except FrictionWalkError as exc:
        print(f"friction_walk {args.command}: error: {exc}", file=sys.stderr)
        return 2
