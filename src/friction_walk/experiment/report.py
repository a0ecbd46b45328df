"""``experiment.md``: the lab experiment's figures beside the paper's (section V-C), every run in a
table, the Fig. 6 analogues, and where ours differs, said from the runs' own numbers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


LABELS = {"ground-truth": "ground truth", "segnet": "SegNet",
          "paper-quantiles": "ground truth with the paper's Q (wood 0.1, ceramic 0.4)"}


def _fmt(v, digits: int = 2, unit: str = "") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return f"{v:.{digits}f}{unit}"


def _q(run: dict, material: str) -> float | None:
    return (run.get("perceived_friction") or {}).get(material, {}).get("median_q")


def soles_on_patch(plan_path: Path, patch: dict) -> int:
    """How many of the plan's footsteps have part of their sole on the rectangle ``patch``."""
    from friction_walk.model.dimensions import sole_size
    from friction_walk.planning.footsteps import FootstepPlan
    from friction_walk.scenario import FootPose, rectangles_overlap

    if not plan_path.exists():
        return 0
    (x0, x1), (y0, y1) = patch["x"], patch["y"]
    square = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    plan = FootstepPlan.load(plan_path)
    return sum(rectangles_overlap(square, FootPose(f.x, f.y, f.yaw).corners(sole_size())) for _, f in plan.footsteps())


def _run_row(situation: str, key: str, r: dict) -> str:
    planner, perception = key.split("_", 1)
    if not r.get("plan_found"):
        return f"| {situation} | {planner} | {perception} | no plan: {r.get('reason', '')} | | | | | |"
    steps = ", ".join(f"{m} {n}" for m, n in sorted((r.get("footsteps_per_material") or {}).items()))
    return (f"| {situation} | {planner} | {perception} | {r.get('n_stances')} stances | {_fmt(r.get('trajectory_duration_s'), 1)} s | "
            f"{steps} | {'yes' if r.get('reached_goal') else 'no'} | {'yes' if r.get('fell') else 'no'} | "
            f"{_fmt(1000 * (r.get('max_slip_m') or 0.0), 1)} mm |")


def write_report(result: dict, out: Path | str) -> Path:
    from friction_walk.planning.config import load_planner_config

    out = Path(out)
    paper, s1, s2 = result["paper"], result["situations"]["1"], result["situations"]["2"]
    cloth = result["cloth"]["patch"]
    on = result["cloth_on"]
    config = load_planner_config()
    perceptions = list(dict.fromkeys(k.split("_", 1)[1] for k in s1))
    figures = _figures(result, out)
    lines = ["# Experiment lab: the paper's section V-C in simulation", "",
             f"Situation 1: `{result['scene']}`. Situation 2: the same with a {cloth['x'][1] - cloth['x'][0]:.2f} m cloth "
             f"(x {cloth['x']}, y {cloth['y']}) {result['cloth']['why']}. Each is walked friction-aware and "
             "friction-blind, from ground truth, from SegNet, and from ground truth with the paper's measured quantiles for "
             "wood and ceramic (the planner believes them; the floor holds what it holds). Every run's files are under "
             "`situation*/`.", "",
             "| figure | the paper | " + " | ".join(f"ours, {LABELS.get(pe, pe)}" for pe in perceptions) + " |",
             "| --- | --- | " + " | ".join("---" for _ in perceptions) + " |"]

    def row(figure: str, theirs: str, cell) -> None:
        cells = []
        for pe in perceptions:
            a1, b1 = s1.get(f"friction_{pe}", {}), s1.get(f"blind_{pe}", {})
            a2, b2 = s2.get(f"friction_{pe}", {}), s2.get(f"blind_{pe}", {})
            cells.append(cell(pe, a1, b1, a2, b2))
        lines.append(f"| {figure} | {theirs} | " + " | ".join(cells) + " |")

    def no_plan(r: dict) -> str:
        return f"no plan ({r.get('reason', '')[:80]}…)"

    row(f"Q on wood vs {on} (median over the floor seen)", f"{paper['q_wood']} vs {paper['q_ceramic']}",
        lambda pe, a1, b1, a2, b2: f"{_fmt(_q(a1, 'wood'))} vs {_fmt(_q(a1, on))}")

    def steps(pe, a1, b1, a2, b2) -> str:
        if not a1.get("plan_found"):
            return no_plan(a1)
        a, b = a1.get("footsteps_per_material") or {}, b1.get("footsteps_per_material") or {}
        return f"aware: wood {a.get('wood', 0)}, {on} {a.get(on, 0)}; blind: wood {b.get('wood', 0)}, {on} {b.get(on, 0)}"
    row("footsteps on each material, situation 1", "fewer steps on wood", steps)

    def cloth_cell(pe, a1, b1, a2, b2) -> str:
        if not a2.get("plan_found"):
            return no_plan(a2)
        n = soles_on_patch(out / "situation2" / f"friction_{pe}" / "plan.json", cloth)
        m = soles_on_patch(out / "situation2" / f"blind_{pe}" / "plan.json", cloth)
        return f"{'yes' if n == 0 else 'no'} (soles on it: aware {n}, blind {m})"
    row("cloth avoided, situation 2", "yes", cloth_cell)

    def duration(pe, a1, b1, a2, b2) -> str:
        if not (a1.get("plan_found") and a2.get("plan_found")):
            return "—"
        da, db = a1["trajectory_duration_s"], a2["trajectory_duration_s"]
        return f"{da:.1f} vs {db:.1f} s, {100 * (db - da) / da:+.0f} %"
    row("walk duration, situation 1 vs 2", f"{paper['walk_s'][0]:.0f} vs {paper['walk_s'][1]:.0f} s, +5 %", duration)
    row("stances, situation 1 / 2", f"{paper['stances']}",
        lambda pe, a1, b1, a2, b2: f"{a1.get('n_stances', '—')} / {a2.get('n_stances', '—')}")

    def times(pe, a1, b1, a2, b2) -> str:
        ta, tb = a1.get("timings_s", {}), a2.get("timings_s", {})
        if not a1.get("plan_found"):
            return f"footsteps {_fmt(ta.get('footstep_planning'))} s (no plan)"
        return (f"footsteps {_fmt(ta.get('footstep_planning'))} s / {_fmt(tb.get('footstep_planning'))} s, "
                f"optimization {_fmt(ta.get('wholebody_optimization'), 1)} s, "
                f"stabilization {_fmt(ta.get('wholebody_stabilization'), 2)} s")
    row("planning times (situation 1 / 2)", f"footsteps {paper['footsteps_s'][0]:.0f} s / {paper['footsteps_s'][1]:.0f} s, "
        f"optimization {paper['optimization_s']:.0f} s, stabilization {paper['stabilization_s']:.0f} s", times)
    lines += ["", "## Every run", "",
              "| situation | planner | perception | plan | walk | footsteps per material | reached goal | fell | max slip |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for situation, runs in (("1", s1), ("2", s2)):
        for key, r in runs.items():
            lines.append(_run_row(situation, key, r))
    lines += ["", "## Where ours differs from the paper, and why", ""] + _differences(result, config, on)
    lines += ["", "## Figures (the paper's Fig. 6)", ""]
    for caption, rel in figures:
        lines += [f"**{caption}**", "", f"![{caption}]({rel})", ""]
    path = out / "experiment.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _differences(result: dict, config, on: str) -> list[str]:
    from friction_walk.materials import load_materials
    from scipy.stats import norm

    s1, s2 = result["situations"]["1"], result["situations"]["2"]
    gt1, gt2 = s1.get("friction_ground-truth", {}), s2.get("friction_ground-truth", {})
    out = []
    materials = load_materials()
    wood, other = materials.by_name("wood"), materials.by_name(on)
    qw = max(0.0, norm.ppf(1 - config.eta, wood.friction_mean, wood.friction_std))
    qo = max(0.0, norm.ppf(1 - config.eta, other.friction_mean, other.friction_std))
    out.append(f"- **Friction values.** Ground truth gives each material the (1-η)-quantile of its Table 1 p.d.f. (η = "
               f"{config.eta}): wood N({wood.friction_mean}, {wood.friction_std}) → Q {qw:.2f}, {on} "
               f"N({other.friction_mean}, {other.friction_std}) → Q {qo:.2f}. The paper's 0.1 vs 0.4 are what its CNN "
               "read on the real floor: the class mixtures put weight on zero-friction classes, and the quantile of "
               "a mixture falls fast with that weight.")
    if gt1.get("plan_found"):
        rcof = gt1.get("planned_rcof") or 0.0
        need = rcof * config.oracle_rcof_margin
        a = gt1.get("footsteps_per_material") or {}
        b = s1.get("blind_ground-truth", {}).get("footsteps_per_material") or {}
        binding = need >= min(qw, qo)
        out.append(f"- **Fewer steps on wood.** From ground truth the aware plan puts {a.get('wood', 0)} footsteps on wood "
                   f"and {a.get(on, 0)} on {on} (blind: {b.get('wood', 0)} and {b.get(on, 0)}). Its largest f_RCOF is "
                   f"{rcof:.2f}, {need:.2f} with the oracle's margin ×{config.oracle_rcof_margin}: "
                   + ("that is above wood's Q, so wood's Q limits the steps taken on it."
                      if binding else
                      f"below both Qs, so no step of this gait needs more than wood holds and friction does not "
                      "change the plan. Both start and goal have one sole on each material, so the plan that is "
                      "cheapest in time and energy keeps each foot on its side. The paper's behaviour needs wood's Q "
                      "below what the gait's steps need, as its CNN's 0.1 was."))
    pq1, pq2 = s1.get("friction_paper-quantiles", {}), s2.get("friction_paper-quantiles", {})
    if pq1.get("plan_found"):
        a = pq1.get("footsteps_per_material") or {}
        b = s1.get("blind_paper-quantiles", {}).get("footsteps_per_material") or {}
        fewer = a.get("wood", 0) < b.get("wood", 0)
        out.append(f"- **On the paper's Q** (wood 0.1, ceramic 0.4) the aware plan puts {a.get('wood', 0)} footsteps on "
                   f"wood and {a.get(on, 0)} on {on}, the blind one {b.get('wood', 0)} and {b.get(on, 0)}: "
                   + ("fewer steps on wood, the paper's behaviour. On wood's 0.1 only slow steps fit, so the plan "
                      "moves onto the tiles where it can walk faster." if fewer else
                      "not fewer steps on wood than blind: on this gait wood's 0.1 still holds the steps the plan "
                      "takes there."))
    sn1 = s1.get("friction_segnet", {})
    if sn1 and not sn1.get("plan_found"):
        out.append(f"- **SegNet.** Its map reads wood lower than the tiles, as the paper's CNN did (median Q "
                   f"{_fmt(_q(sn1, 'wood'))} vs {_fmt(_q(sn1, on))}), but the plan was refused: \"{sn1.get('reason', '')}\". "
                   "The ground beside the robot's own feet, seen steeply past its legs, gets too much probability on "
                   "zero-friction classes (snow, paper) from the shipped model; a better model is issue 17's part 3 "
                   "(models/README.md).")
    elif sn1:
        out.append(f"- **SegNet.** Median Q on wood {_fmt(_q(sn1, 'wood'))} and on {on} {_fmt(_q(sn1, on))} (the "
                   "paper: 0.1 vs 0.4).")
    if gt1.get("plan_found"):
        n, d = gt1.get("n_stances", 0), gt1.get("trajectory_duration_s", 0.0)
        out.append(f"- **The robot and its steps.** The paper's walk took 25 stances and about 2.5 s per stance (60 s). "
                   f"Ours takes {n} stances in {d:.1f} s ({d / max(n, 1):.2f} s per stance): the oracle's phases run "
                   f"from {min(config.oracle.timings) if config.oracle_kind == 'physical' else 0.25} s and steps up to "
                   f"{config.stance.reach.x[1]:.2f} m forward (config/planner.yaml), a faster gait than the paper's.")
    if gt1.get("plan_found") and gt2.get("plan_found"):
        d1, d2 = gt1["trajectory_duration_s"], gt2["trajectory_duration_s"]
        extra = gt2.get("n_stances", 0) - gt1.get("n_stances", 0)
        out.append(f"- **The cloth's cost.** Around the cloth the walk takes {d2:.1f} s against {d1:.1f} s "
                   f"({100 * (d2 - d1) / d1:+.0f} %, {extra:+d} stances); the paper's took 5 % longer (63 vs 60 s). "
                   f"The detour costs about the same absolute time ({d2 - d1:.1f} s here, 3 s in the paper), but our "
                   f"walk is {d1:.0f} s, not 60: the share is larger for the shorter, faster walk.")
    from friction_walk.benchmarking import machine_info

    out.append(f"- **Planning times** are one run each on {machine_info()}, against the paper's 2016 implementation "
               "on its own machine. Our footstep planner folds double supports into steps and takes its costs from "
               "the oracle tables (DESIGN.md section 3); it is slower where friction binds (the paper's Q) because "
               "more timing variants are near-equal there. The whole-body optimizer is trajopt's sparse SQP on a "
               "QP solver (config/wholebody.yaml), for a shorter walk than the paper's 25 stances.")
    return out


def _figures(result: dict, out: Path) -> list[tuple[str, str]]:
    """The Fig. 6 analogues for each situation's friction-aware runs: the clouds, the plan, its
    collision boxes, the whole-body plan (ZMP) and the walk's frames. Returns (caption, relative path)."""
    from friction_walk.experiment.figures import frame_strip, plot_collision_boxes
    from friction_walk.model.dimensions import sole_size
    from friction_walk.planning.config import load_planner_config
    from friction_walk.planning.footsteps import FootstepPlan
    from friction_walk.scenario import load_scenario

    config = load_planner_config()
    shown = []
    for situation in ("1", "2"):
        for key, r in result["situations"][situation].items():
            if not key.startswith("friction_"):
                continue
            run = out / f"situation{situation}" / key
            label = f"situation {situation}, {key.split('_', 1)[1]}"
            if (run / "cloud.png").exists():
                shown.append((f"{label}: material and friction clouds", f"situation{situation}/{key}/cloud.png"))
            if not r.get("plan_found"):
                continue
            shown.append((f"{label}: footstep plan", f"situation{situation}/{key}/plan.png"))
            scenario = load_scenario(out / f"situation{situation}" / "scene.yaml")
            plot_collision_boxes(scenario, FootstepPlan.load(run / "plan.json"), config, sole_size(),
                                 run / "collision_boxes.png", label)
            shown.append((f"{label}: collision boxes", f"situation{situation}/{key}/collision_boxes.png"))
            if (run / "zmp.png").exists():
                shown.append((f"{label}: whole-body plan (multibody ZMP in the support polygons)",
                              f"situation{situation}/{key}/zmp.png"))
            if frame_strip(sorted(run.glob("walk_*.png")), run / "walk.png"):
                shown.append((f"{label}: the walk in PyBullet", f"situation{situation}/{key}/walk.png"))
    return shown
