"""``friction_walk suite``: seeded random scenes, each walked friction-aware and friction-blind,
from ground truth and from SegNet, as jobs on dask.distributed (``batch.engine``).

Every run is ``run_scenario`` on a scene file written under ``OUT/scenes/``, its own files under
``OUT/runs/``. Results are appended to ``OUT/suite.jsonl`` as they come, so an interrupted suite
loses nothing and ``resume=True`` runs only what is missing (the kept runs' scene fields, the
feasibility verdict among them, are those of this version's judge); at the end ``OUT/suite.json`` holds
``{"seed": S, "runs": [...]}`` in a fixed order and ``OUT/report.md`` the figures
(``suite/report.py``). A run that raises, or whose worker dies, is a run with ``plan_found`` false
and the reason: the others go on.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import yaml

from friction_walk.batch.engine import JobFailure, dask_client, run_jobs
from friction_walk.errors import FrictionWalkError
from friction_walk.suite.scenes import SuiteScene, random_scene

PLANNERS = ("friction", "blind")
PERCEPTIONS = ("ground-truth", "segnet")
#: the fields every run has (named as result.json names them where it has them)
RUN_FIELDS = ("scene", "index", "feasible", "feasibility_reason", "wet", "distance_m", "planner", "perception",
              "plan_found", "reason", "reached_goal", "fell", "max_slip_m", "slipped", "safe", "min_friction_margin",
              "max_rcof_over_true_friction", "planning_time_s", "walk_time_s", "contact_calibration", "contacts")


def _key(run: dict) -> tuple:
    return int(run["index"]), str(run["planner"]), str(run["perception"])


def _scene_fields(scene: SuiteScene) -> dict:
    """What a run records of its scene."""
    goal, start = scene.data["goal"]["left"], scene.data["start"]["left"]
    return {"scene": scene.data["name"], "index": scene.index, "feasible": scene.feasible,
            "feasibility_reason": scene.reason, "wet": list(scene.wet),
            "distance_m": round(math.hypot(goal[0] - start[0], goal[1] - start[1]), 3)}


def _write_scene(scene: SuiteScene, out: Path) -> Path:
    """The scene's file under OUT/scenes/, written whole or not at all: the jobs of one scene run
    at once on several workers (which may not share the client's disk), and none may read a file
    another is still writing."""
    path = out / "scenes" / f"{scene.data['name']}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(yaml.safe_dump(scene.data, sort_keys=False))
    os.replace(tmp, path)
    return path


def run_job(job: tuple) -> dict:
    """One walk: job = (out dir, seed, scene index, wet share, slow step, planner, perception)."""
    out, seed, index, wet_share, slow_step, planner, perception = job
    scene = random_scene(seed, index, wet_share, slow_step=slow_step)
    name = scene.data["name"]
    path = _write_scene(scene, Path(out))
    run = _scene_fields(scene) | {"planner": planner, "perception": perception}
    try:
        from friction_walk.run_scenario import run_scenario
        s = run_scenario(path, Path(out) / "runs" / f"{name}_{planner}_{perception}", perception, planner).summary
    except FrictionWalkError as exc:
        return run | _empty(f"raised: {' '.join(str(exc).split())}")
    run.update({k: s.get(k) for k in ("plan_found", "reason", "reached_goal", "fell", "max_slip_m", "slipped", "safe",
                                      "min_friction_margin", "max_rcof_over_true_friction")})
    run["reason"] = run["reason"] or ""
    run["contact_calibration"] = s.get("contact_calibration")
    # per executed contact [Q, measured RCOF, true μ, slipped]: the report's calibration plot
    run["contacts"] = [[c["quantile"], c["measured_rcof"], c["true_friction"], c["slipped"]]
                       for c in s.get("contacts", [])]
    run["planning_time_s"] = s.get("timings_s", {}).get("footstep_planning")
    run["walk_time_s"] = s.get("trajectory_duration_s")
    return run


def _empty(reason: str) -> dict:
    return {"plan_found": False, "reason": reason, "reached_goal": False, "fell": False, "max_slip_m": 0.0,
            "slipped": False, "safe": False, "min_friction_margin": None, "max_rcof_over_true_friction": None,
            "planning_time_s": None, "walk_time_s": None, "contact_calibration": None, "contacts": []}


def run_suite(count: int, seed: int, out: Path | str, planners: tuple[str, ...] = PLANNERS,
              perceptions: tuple[str, ...] = PERCEPTIONS, wet_share: float = 0.0, workers: int | None = None,
              scheduler: str | None = None, resume: bool = False, progress: bool = True) -> dict:
    """Run the suite; returns suite.json's content (and writes it, with report.md)."""
    from friction_walk.planning.scenario_planning import default_oracle
    from friction_walk.suite.report import write_report
    from friction_walk.suite.scenes import slow_step_friction

    for name, values, known in (("planner", planners, PLANNERS), ("perception", perceptions, PERCEPTIONS)):
        unknown = sorted(set(values) - set(known))
        if unknown or not values:
            raise FrictionWalkError(f"unknown {name} {unknown or values}: choose from {', '.join(known)}")
    if count < 1 or not 0.0 <= wet_share <= 1.0:
        raise FrictionWalkError(f"--count must be >= 1 and --wet-share in [0, 1], got {count} and {wet_share}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    log = out / "suite.jsonl"
    done: dict[tuple, dict] = {}
    if resume and log.exists():
        for line in log.read_text().splitlines():
            try:
                run = json.loads(line)
                done[_key(run)] = run
            except (ValueError, KeyError, TypeError):
                continue  # a line cut off by the interruption
    elif log.exists():
        log.unlink()
    slow_step = slow_step_friction(default_oracle())
    scenes: dict[int, SuiteScene] = {}
    for key, run in done.items():  # the scene's fields as this version's generator and judge see them
        scene = scenes.setdefault(key[0], random_scene(seed, key[0], wet_share, slow_step=slow_step))
        run.update(_scene_fields(scene))
    jobs = [(str(out), int(seed), i, float(wet_share), slow_step, pl, pe)
            for i in range(count) for pl in planners for pe in perceptions if (i, pl, pe) not in done]
    if jobs:
        with dask_client(scheduler, workers) as client, log.open("a") as f:
            for i, run in run_jobs(client, run_job, jobs, "suite", progress):
                if isinstance(run, JobFailure):
                    _, _, index, _, _, pl, pe = jobs[i]
                    scene = random_scene(seed, index, wet_share, slow_step=slow_step)
                    run = _scene_fields(scene) | {"planner": pl, "perception": pe} | _empty(f"lost: {run.reason}")
                done[_key(run)] = run
                f.write(json.dumps(run) + "\n")
                f.flush()
    runs = [done[k] for k in sorted(done) if k[0] < count and k[1] in planners and k[2] in perceptions]
    suite = {"seed": int(seed), "wet_share": float(wet_share), "slow_step_friction": slow_step, "runs": runs}
    (out / "suite.json").write_text(json.dumps(suite, indent=1) + "\n")
    write_report(suite, out)
    return suite
