"""The whole chain on the paper's lab scenarios, executed in PyBullet (issue 6 acceptance)."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from friction_walk.contact_records import AT_LIMIT
from friction_walk.model.dimensions import sole_size
from friction_walk.scenario import FootPose, load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lab_wood_ceramic", "lab_cloth"])
def test_run_scenario_walks_to_the_goal(name, tmp_path):
    res = subprocess.run([str(ROOT / "launch_scripts" / "friction_walk"), "run-scenario",
                          str(ROOT / "scenarios" / f"{name}.yaml"), "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["plan_found"] and result["reached_goal"] and not result["fell"], result
    assert result["max_slip_m"] < 0.01
    # 1 m in steps of at most 0.2 m: at least 5 steps (11 stances), each at least 4 × 0.25 s
    assert result["n_stances"] >= 11 and result["trajectory_duration_s"] > 5.0
    assert result["safe"] and not result["slipped"]
    assert result["min_friction_margin"] > 0.0
    # the executed friction demand is measured and reported (not yet asserted below the limit:
    # touch-down bounces reach it for a sample or two; issue 17's note)
    assert 0.0 < result["max_rcof_over_true_friction"] <= 1.0 + 1e-9 and result["contact_samples"] > 1000
    assert result["contact_samples_near_friction_limit"] <= 0.01 * result["contact_samples"], result["worst_contact"]
    for key in ("perception", "footstep_planning", "wholebody_optimization", "wholebody_stabilization", "execution"):
        assert key in result["timings_s"]
    for picture in ("plan.png", "zmp.png", "walk_0.png", "walk_3.png"):
        assert (tmp_path / picture).stat().st_size > 5000
    plan = json.loads((tmp_path / "plan.json").read_text())
    scenario = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    on_cloth = 0
    for s in plan["stances"]:
        for foot in (s["left"], s["right"]):
            if foot is not None:
                corners = FootPose(*foot).corners(sole_size())
                on_cloth += int(np.any(scenario.material_at(corners[:, 0], corners[:, 1]) == 9))
    assert on_cloth == 0
    if name == "lab_cloth":
        assert result["stances_per_material"].get("cloth", 0) == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["outdoor_puddle", "low_friction_corridor"])
def test_the_other_shipped_scenarios_walk_safely_on_the_fast_gait(name, tmp_path):
    """Issue 19's acceptance for the scenes beyond the lab: from ground truth, the goal, no fall, slip
    under 1 cm, and every contact's quantile above its stance's whole-body f_RCOF."""
    result = _run(name, tmp_path)
    assert result["reached_goal"] and not result["fell"] and result["max_slip_m"] < 0.01 and result["safe"], result
    assert result["min_friction_margin"] > 0.0


@pytest.mark.slow
def test_run_scenario_from_segnet_refuses_a_goal_on_water(tmp_path):
    """The whole chain on SegNet (the robot's head scan through the shipped model, fused as the planner
    node fuses it): the start on asphalt is read as ground to push off from, the goal in the
    puddle as water, so the run refuses for that reason and executes nothing. A broken perception
    could not name the water at the goal and pass the start."""
    res = subprocess.run([str(ROOT / "launch_scripts" / "friction_walk"), "run-scenario",
                          str(ROOT / "test" / "scenarios" / "goal_on_water.yaml"), "--perception", "segnet",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert res.returncode == 1 and "no plan: goal" in res.stdout, res.stdout + res.stderr  # one line, no traceback
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["perception"] == "segnet" and not result["plan_found"] and not result["reached_goal"]
    assert result["reason"].startswith("goal") and "on water" in result["reason"], result["reason"]
    assert "perception" in result["timings_s"] and (tmp_path / "plan.png").stat().st_size > 5000


def _run(name: str, out: Path, *args: str) -> dict:
    """run-scenario's result; its exit status says whether the robot reached the goal (1: not)."""
    res = subprocess.run([str(ROOT / "launch_scripts" / "friction_walk"), "run-scenario",
                          str(ROOT / "scenarios" / f"{name}.yaml"), "--out", str(out), *args],
                         capture_output=True, text=True, timeout=600)
    result = json.loads((out / "result.json").read_text())
    assert res.returncode == (0 if result["reached_goal"] else 1) and "Traceback" not in res.stderr, res.stderr
    return result


@pytest.mark.slow
def test_grass_crossing_is_safe_friction_aware_and_slips_blind(tmp_path):
    """Issue 19: grass whose true μ (0.38) is near its quantile (0.365). The friction-aware robot
    slows down on it and crosses safely; the blind one keeps its fast steps there and slips."""
    aware = _run("grass_crossing", tmp_path / "aware")
    blind = _run("grass_crossing", tmp_path / "blind", "--planner", "blind")
    assert aware["planner"] == "friction" and blind["planner"] == "blind"
    assert aware["reached_goal"] and not aware["fell"] and aware["max_slip_m"] < 0.01 and aware["safe"], aware
    assert aware["min_friction_margin"] >= 0.0
    assert blind["fell"] or blind["max_slip_m"] >= 0.01, blind
    assert not blind["safe"] and (blind["slipped"] or blind["fell"])
    # it slid on the grass because the grass could not hold its step: a sole wholly on the grass
    # (true μ 0.38) at the friction cone's edge slipped (contact_records: > 5 mm while loaded). Not
    # the 1 cm of SLIP_LIMIT there: one CPU's round-off gave that slide 9.1 mm, others >= 10 mm
    on_grass = [c for c in blind["contacts"] if c["material"] == "grass" and c["true_friction"] == pytest.approx(0.38)]
    assert blind["fell"] or any(c["slipped"] and c["measured_rcof"] >= AT_LIMIT * c["true_friction"]
                                for c in on_grass), on_grass
    assert not any(c["slipped"] for c in aware["contacts"])
    assert aware["trajectory_duration_s"] > blind["trajectory_duration_s"]  # safety took time


@pytest.mark.slow
def test_a_run_on_wet_tiles_teaches_the_friction_memory_where_it_slipped(tmp_path):
    """wet_ceramic with a fresh memory: the right foot slips on the wet tiles (they look dry), and
    the memory file then holds that place at a low quantile while dry ceramic keeps its table's.
    Run 2 with that memory keeps off the learned wet place: no slip, no fall (issue 21)."""
    from friction_walk.knowledge.friction_memory import FrictionMemory
    from friction_walk.materials import load_materials
    from friction_walk.run_scenario import run_scenario

    memory_file = tmp_path / "memory.npz"
    s = run_scenario(ROOT / "scenarios" / "wet_ceramic.yaml", tmp_path / "run", friction_memory=memory_file).summary
    assert s["reached_goal"] and s["friction_memory"]["observations_before"] == 0 and s["friction_memory"]["added"] >= 6
    wet = [c for c in s["contacts"] if c["slipped"]]
    assert wet and all(c["true_friction"] == pytest.approx(0.2) for c in wet)
    memory = FrictionMemory.load(memory_file)
    ceramic = np.eye(len(load_materials()))[load_materials().by_name("ceramic").id]
    c = wet[0]
    assert memory.quantile(ceramic, 0.95, memory.places_under(c["x"], c["y"], c["yaw"], sole_size())) < 0.2
    assert memory.quantile(ceramic, 0.95) > 0.85  # the dry tiles elsewhere
    far = np.array([[1.4, -0.6], [-0.4, -0.6]])  # dry ceramic beyond the wet tiles and behind the start
    assert np.all(np.isinf(memory.friction_caps(far, np.stack([ceramic, ceramic]), 0.95)))

    again = run_scenario(ROOT / "scenarios" / "wet_ceramic.yaml", tmp_path / "run2", friction_memory=memory_file).summary
    assert again["friction_memory"]["observations_before"] == s["friction_memory"]["added"]
    assert again["plan_found"] and again["reached_goal"] and not again["fell"] and not again["slipped"]
    assert again["max_slip_m"] < 0.005
    learned = memory.friction_caps(np.array([[c["x"], c["y"]]]), ceramic[None, :], 0.95)[0]
    assert learned < 0.2
    assert (tmp_path / "run" / "memory.png").stat().st_size > 10_000
    for step in again["contacts"]:  # none of run 2's soles stands where run 1 slipped
        assert math.hypot(step["x"] - c["x"], step["y"] - c["y"]) > 0.1


@pytest.mark.slow
def test_a_towel_dropped_after_the_plan_is_stepped_on_without_replanning(tmp_path):
    """towel_dropped: the cloth appears 2 s into the walk on the tiles the one-shot plan uses; the
    robot steps on it (the failure issue 22's replanning is for) and result.json says so."""
    from friction_walk.run_scenario import run_scenario

    s = run_scenario(ROOT / "scenarios" / "towel_dropped.yaml", tmp_path).summary
    assert s["plan_found"] and "cloth" not in s["footsteps_per_material"]  # planned before the towel fell
    assert s["stepped_on_untraversable"] == ["cloth"] and not s["safe"]
    on_towel = [c for c in s["contacts"] if c["material"] == "cloth"]
    assert on_towel and max(c["measured_rcof"] for c in on_towel) == pytest.approx(0.15, abs=0.01)  # slid at its μ


@pytest.mark.slow
def test_a_towel_dropped_while_walking_is_walked_around_with_replanning(tmp_path):
    """towel_dropped with --replan: each step the robot plans again on the world as it is then; the
    replans after the towel fell take it in, and the robot reaches the goal around it, safe."""
    s = _run("towel_dropped", tmp_path, "--replan")
    assert s["reached_goal"] and not s["fell"] and s["max_slip_m"] < 0.01 and s["safe"], s
    assert s["stepped_on_untraversable"] == [] and "cloth" not in s["footsteps_per_material"]
    taken = [r for r in s["replanning"]["replans"] if r["spliced"]]
    assert any(r["time_s"] >= 2.0 for r in taken)  # planned again after the towel fell (at 2 s)
    assert all(r["found"] for r in s["replanning"]["replans"])
    assert (tmp_path / "replans.png").stat().st_size > 5000


@pytest.mark.slow
def test_replanning_walks_lab_cloth_within_ten_percent_of_the_one_shot_time(tmp_path):
    """The plans made while walking take over at double supports without stopping: the walk with a
    replan every step lasts at most 10 % longer than the one planned once."""
    once = _run("lab_cloth", tmp_path / "once")
    again = _run("lab_cloth", tmp_path / "again", "--replan")
    assert again["reached_goal"] and again["safe"] and again["stances_per_material"].get("cloth", 0) == 0
    assert again["replanning"]["spliced"] >= 3
    assert again["trajectory_duration_s"] <= 1.1 * once["trajectory_duration_s"], (again["trajectory_duration_s"],
                                                                                  once["trajectory_duration_s"])


@pytest.mark.slow
def test_the_monitor_replans_from_the_next_double_support_after_a_slip(tmp_path):
    """wet_ceramic with --replan: the right sole slides on the wet tiles (they look dry). The monitor
    sees it while the step goes on, the footsteps so far go to the friction memory at once, and a
    replan is made from the next double support (the first one after the slip) instead of the one
    planned before. From there no route avoids the wet tiles (they span the right foot's way), so
    that replan reports it and the running plan steps off; the walk stays safe."""
    from friction_walk.knowledge.friction_memory import FrictionMemory

    memory_file = tmp_path / "memory.npz"
    s = _run("wet_ceramic", tmp_path / "run", "--replan", "--friction-memory", str(memory_file))
    assert s["reached_goal"] and not s["fell"] and s["safe"], s
    slid = [c for c in s["contacts"] if c["slip_m"] > 0.005]
    assert slid and all(c["true_friction"] == pytest.approx(0.2) for c in slid)
    on_slip = [r for r in s["replanning"]["replans"] if r["trigger"] == "slip"]
    assert len(on_slip) == 1  # once per slipping contact
    r = on_slip[0]
    seams = [q["seam_s"] for q in s["replanning"]["replans"] if q["trigger"] == "seam"]
    assert r["seam_s"] > r["time_s"] and r["seam_s"] <= min(t for t in seams if t > r["time_s"]) + 1e-9
    assert not r["found"] and "more friction" in r["reason"]
    memory = FrictionMemory.load(memory_file)
    assert any(o.slipped for o in memory.observations)
    assert s["friction_memory"]["added"] >= 6


@pytest.mark.slow
def test_a_force_ratio_near_the_planned_quantile_halts_the_robot_which_plans_on_standing(tmp_path):
    """lab_wood_ceramic with --replan and the force alarm set to 22 % of Q (wood's Q is 0.68: a
    limit of 0.15; the default 0.95 raises no alarm on the lab walks). The first step's held demand
    on the wood is 0.172 whatever the trajectory's last digits; later touch-downs range over
    0.14-0.37 from run to run when the waypoints change by 1e-12 (contact transients are chaotic),
    so a limit among those (40 % of Q, this test's first setting) passes or fails by chance. The
    first force alarm halts the robot in the next double support it can stop in, the footsteps so
    far go to the friction memory, the robot plans on from there standing ('stop') and reaches the
    goal: no fall, no slip."""
    import friction_walk.receding_horizon as rh
    from friction_walk.run_scenario import run_scenario

    s = run_scenario(ROOT / "scenarios" / "lab_wood_ceramic.yaml", tmp_path, friction_memory=tmp_path / "memory.npz",
                     replan=rh.RecedingHorizonParams(force_ratio_share=0.22)).summary
    r = s["replanning"]
    force = [a for a in r["alarms"] if a["kind"] == "force"]
    assert force and all(a["value"] >= a["limit"] for a in force), r["alarms"]
    first = force[0]
    # 0.22 Q of a sole of that foot the plan counted on
    assert any(first["limit"] == pytest.approx(0.22 * c["quantile"]) for c in s["contacts"] if c["foot"] == first["foot"])
    halt = r["halts"][0]
    assert halt["reason"] == "" and halt["time_s"] == pytest.approx(first["time_s"])
    assert halt["stops_at_s"] > first["time_s"]
    stop = [p for p in r["replans"] if p["trigger"] == "stop"]
    assert stop and stop[0]["spliced"] and stop[0]["time_s"] == pytest.approx(halt["stops_at_s"], abs=0.05)
    assert s["friction_memory"]["added"] >= 1
    assert s["reached_goal"] and not s["fell"] and s["max_slip_m"] < 0.005, s


@pytest.mark.slow
def test_when_replans_keep_failing_the_robot_halts_in_the_double_support_it_is_in(tmp_path, monkeypatch):
    """Fault injection: after the first replan every replan fails. At the first failure the robot
    halts in the double support it stands in (it does not take the next step of a plan whose
    continuation no longer exists), tries once more from there standing ('stop'), and stands: it
    does not fall, and it does not walk on into a plan made long ago."""
    import friction_walk.receding_horizon as rh
    from friction_walk.run_scenario import run_scenario

    walk, made = rh.walk, []

    def failing_after_one(executor, plan, wholebody, replan, *args, **kwargs):
        def replan_once(stance, q, now):
            made.append(now)
            return replan(stance, q, now) if len(made) == 1 else "injected: the planner is down"
        return walk(executor, plan, wholebody, replan_once, *args, **kwargs)

    monkeypatch.setattr(rh, "walk", failing_after_one)
    s = run_scenario(ROOT / "scenarios" / "lab_cloth.yaml", tmp_path, replan=rh.RecedingHorizonParams()).summary
    replans = s["replanning"]["replans"]
    assert replans[0]["spliced"] and not any(r["spliced"] for r in replans[1:])
    assert [r["trigger"] for r in replans] == ["seam", "seam", "stop"]
    assert replans[-1]["reason"].startswith("injected")
    first_halt = s["replanning"]["halts"][0]
    assert first_halt["reason"] == "" and first_halt["time_s"] == pytest.approx(replans[1]["time_s"])
    assert first_halt["stops_at_s"] < replans[1]["seam_s"]  # before the step the failed replan was to start from
    assert not s["fell"] and not s["reached_goal"] and s["max_slip_m"] < 0.01


@pytest.mark.slow
def test_a_replan_that_fails_once_halts_the_robot_which_plans_on_standing_and_reaches_the_goal(tmp_path,
                                                                                              monkeypatch):
    """Fault injection: the first replan fails (the ground at its start might have become
    unusable). The robot halts in the double support it stands in, before the step the failed
    replan was to start from, plans again from there standing ('stop'), joins that plan on once it
    stands still, and walks to the goal: no fall, no slip."""
    import friction_walk.receding_horizon as rh
    from friction_walk.run_scenario import run_scenario

    walk, made = rh.walk, []

    def failing_once(executor, plan, wholebody, replan, *args, **kwargs):
        def replan_but_the_first(stance, q, now):
            made.append(now)
            return "injected: once" if len(made) == 1 else replan(stance, q, now)
        return walk(executor, plan, wholebody, replan_but_the_first, *args, **kwargs)

    monkeypatch.setattr(rh, "walk", failing_once)
    s = run_scenario(ROOT / "test" / "scenarios" / "towel_dropped_ahead.yaml", tmp_path,
                     replan=rh.RecedingHorizonParams()).summary
    replans = s["replanning"]["replans"]
    assert [r["trigger"] for r in replans[:2]] == ["seam", "stop"] and replans[1]["spliced"]
    halt = s["replanning"]["halts"][0]
    assert halt["reason"] == "" and halt["stops_at_s"] < replans[0]["seam_s"]
    assert s["reached_goal"] and not s["fell"] and s["max_slip_m"] < 0.005, s
    assert s["safe"]
