"""``friction_walk experiment lab``: the paper's section V-C in simulation.

Situation 1 is the wood and ceramic mock-up (``scenarios/lab_wood_ceramic.yaml``, or ``scene``).
Situation 2 lays a flat cloth on a spot of ``cloth_on`` (ceramic) where situation 1's
friction-aware, ground-truth plan put a foot, as the paper did with its first trajectory. Each
situation is walked friction-aware and friction-blind, from ground truth, from SegNet and from
ground truth with the paper's measured quantiles (``PERCEPTIONS``): twelve ``run_scenario`` runs,
as jobs on dask.distributed (``batch.engine``). The report (``experiment/report.py``) puts our
figures beside the paper's and says, from the runs' own numbers, where and why they differ.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import yaml

from friction_walk.batch.engine import JobFailure, dask_client, run_jobs
from friction_walk.errors import FrictionWalkError
from friction_walk.paths import DEFAULT_MODEL, SCENARIO_DIR

PLANNERS = ("friction", "blind")
#: ground truth, SegNet, and ground truth with the paper's measured quantiles for wood and ceramic
#: (what its CNN read on its lab floor: the planner believes them, the floor holds what it holds)
PERCEPTIONS = ("ground-truth", "segnet", "paper-quantiles")
PAPER_QUANTILES = {"wood": 0.1, "ceramic": 0.4}
DEFAULT_SCENE = SCENARIO_DIR / "lab_wood_ceramic.yaml"
#: [m] side of the cloth laid in situation 2 (the paper's T-shirt, laid flat)
CLOTH_SIZE = 0.4
#: physical μ of the cloth on the tiles (it slides: scenarios/lab_cloth.yaml)
CLOTH_FRICTION = 0.15
#: the paper's figures (section V-C)
PAPER = {"q_wood": 0.1, "q_ceramic": 0.4, "walk_s": (60.0, 63.0), "footsteps_s": (20.0, 10.0),
         "optimization_s": 40.0, "stabilization_s": 2.0, "stances": 25}


class ExperimentError(FrictionWalkError):
    """The experiment cannot be set up (unknown scene, no material to lay the cloth on)."""


def _run(job: tuple) -> dict:
    """One walk: job = (scene file, run folder, perception, planner, model)."""
    from friction_walk.materials import load_materials
    from friction_walk.planning.config import load_planner_config
    from friction_walk.run_scenario import run_scenario

    scene, out, perception, planner, model = job
    materials = None
    if perception == "paper-quantiles":
        materials = load_materials().with_quantiles(PAPER_QUANTILES, load_planner_config().eta)
        perception = "ground-truth"
    summary = run_scenario(Path(scene), Path(out), perception, planner, Path(model), materials=materials).summary
    return summary | {"perception": job[2]}


def _run_all(client, jobs: list[tuple], progress: bool, desc: str) -> list[dict]:
    results: list[dict] = [{}] * len(jobs)
    for i, value in run_jobs(client, _run, jobs, desc, progress):
        if isinstance(value, JobFailure):
            value = {"plan_found": False, "reason": f"failed: {value.reason}", "reached_goal": False, "fell": False,
                     "max_slip_m": 0.0, "safe": False}
        results[i] = value
    return results


def cloth_scene(base: dict, plan_path: Path, material: str, size: float = CLOTH_SIZE) -> tuple[dict, dict]:
    """Situation 2's scenario mapping: ``base`` with a ``size`` square of cloth centred on the
    footstep of the plan at ``plan_path`` that lies on ``material`` nearest the walk's middle (never
    a start or goal sole: the robot stands there), moved to lie on that material, 5 cm off its
    border. Returns (scenario mapping, where the cloth went and why)."""
    import numpy as np

    from friction_walk.materials import load_materials
    from friction_walk.model.dimensions import sole_size
    from friction_walk.planning.footsteps import FootstepPlan
    from friction_walk.scenario import parse_scenario, rectangles_overlap

    names = load_materials().names
    scenario = parse_scenario(base, source="experiment situation 1")
    patches = [p for p in scenario.floor if p.material == material]
    if not patches:
        raise ExperimentError(f"the scene has no {material} to lay the cloth on")
    ends = [f for st in (scenario.start, scenario.goal) for f in (st.left, st.right)]
    mid = (scenario.start.left.x + scenario.goal.left.x) / 2
    on = []
    if plan_path.exists():
        for side, f in FootstepPlan.load(plan_path).footsteps():
            at_end = any(math.hypot(f.x - e.x, f.y - e.y) < 1e-3 for e in ends)
            if not at_end and names[int(scenario.material_at(f.x, f.y))] == material:
                on.append((side, f))
    patch = patches[-1]
    if on:
        side, f = min(on, key=lambda sf: abs(sf[1].x - mid))
        cx, cy = f.x, f.y
        patch = next(p for p in patches if p.contains(np.array(cx), np.array(cy)))
        why = f"centred on the plan's {'left' if side == 'l' else 'right'} footstep at ({f.x:.2f}, {f.y:.2f}) on {material}"
    else:
        cx, cy = mid, (patch.y[0] + patch.y[1]) / 2
        why = f"situation 1's plan never stepped on {material}: the cloth lies mid-walk on it"
    half, margin = size / 2, 0.05
    for axis, lo, hi in (("x", *patch.x), ("y", *patch.y)):
        if hi - lo > size + 2 * margin:
            value = min(max(cx if axis == "x" else cy, lo + half + margin), hi - half - margin)
            cx, cy = (value, cy) if axis == "x" else (cx, value)
    square = np.array([[cx - half, cy - half], [cx + half, cy - half], [cx + half, cy + half], [cx - half, cy + half]])
    for e in ends:
        if rectangles_overlap(square, e.corners(sole_size())):
            raise ExperimentError(f"a {size:.2f} m cloth at ({cx:.2f}, {cy:.2f}) would lie under a start or goal sole "
                                  f"at ({e.x:.2f}, {e.y:.2f}): the {material} near the plan's footsteps is too small")
    cloth = {"material": "cloth", "x": [round(cx - half, 3), round(cx + half, 3)],
             "y": [round(cy - half, 3), round(cy + half, 3)]}
    data = dict(base)
    data["name"] = f"{base.get('name', 'lab')}_cloth"
    data["floor"] = list(base["floor"]) + [cloth]
    data["true_friction"] = dict(base.get("true_friction") or {}) | {"cloth": CLOTH_FRICTION}
    return data, {"patch": cloth, "why": why}


def run_lab_experiment(out: Path | str, scene: Path | str = DEFAULT_SCENE, cloth_on: str = "ceramic",
                       perceptions: tuple[str, ...] = PERCEPTIONS, model: Path | str = DEFAULT_MODEL,
                       workers: int | None = None, scheduler: str | None = None, progress: bool = True) -> dict:
    """Run both situations; writes OUT/experiment.json, experiment.md and the figures; returns the
    json's content."""
    from friction_walk.experiment.report import write_report

    unknown = sorted(set(perceptions) - set(PERCEPTIONS))
    if unknown or not perceptions:
        raise ExperimentError(f"unknown perception {unknown or perceptions}: choose from {', '.join(PERCEPTIONS)}")
    scene = Path(scene)
    try:
        base = yaml.safe_load(scene.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ExperimentError(f"cannot read the scene {scene}: {' '.join(str(exc).split())}") from None
    from friction_walk.scenario import parse_scenario
    parse_scenario(base, source=str(scene))  # a malformed scene fails here, with the scenario's message
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    s1 = out / "situation1"
    s1.mkdir(exist_ok=True)
    shutil.copyfile(scene, s1 / "scene.yaml")
    runs = [(pl, pe) for pe in perceptions for pl in PLANNERS]
    with dask_client(scheduler, workers) as client:
        first = _run_all(client, [(str(s1 / "scene.yaml"), str(s1 / f"{pl}_{pe}"), pe, pl, str(model))
                                  for pl, pe in runs], progress, "situation 1")
        reference = s1 / "friction_ground-truth" / "plan.json"
        if not reference.exists():  # situation 1 was run without ground truth: the first perception's plan
            reference = s1 / f"friction_{perceptions[0]}" / "plan.json"
        data, cloth = cloth_scene(base, reference, cloth_on)
        s2 = out / "situation2"
        s2.mkdir(exist_ok=True)
        (s2 / "scene.yaml").write_text("# situation 2: situation 1 with a cloth laid where its plan stepped\n"
                                       + yaml.safe_dump(data, sort_keys=False))
        second = _run_all(client, [(str(s2 / "scene.yaml"), str(s2 / f"{pl}_{pe}"), pe, pl, str(model))
                                   for pl, pe in runs], progress, "situation 2")
    result = {"scene": str(scene), "cloth_on": cloth_on, "cloth": cloth, "paper": PAPER,
              "situations": {"1": {f"{pl}_{pe}": r for (pl, pe), r in zip(runs, first)},
                             "2": {f"{pl}_{pe}": r for (pl, pe), r in zip(runs, second)}}}
    (out / "experiment.json").write_text(json.dumps(result, indent=1, default=float) + "\n")
    write_report(result, out)
    return result
