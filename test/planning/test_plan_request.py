"""A failed plan request written to a file and planned again offline (planning/plan_request.py,
``friction_walk replan``): the file keeps the map and the request exactly, the replay plans as the
planner did, and a file that is not one is refused in one line."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.plan_request import (PlanRequest, PlanRequestError, configured, load_plan_request,
                                                 save_plan_request)
from friction_walk.planning.scenario_planning import plan_on_cloud
from friction_walk.scenario import FootPose, Stance, load_scenario

ROOT = Path(__file__).resolve().parents[2]
CMD = str(ROOT / "launch_scripts" / "friction_walk")


def test_a_request_file_keeps_the_map_and_the_request_exactly(tmp_path):
    scenario = load_scenario(ROOT / "scenarios" / "lab_cloth.yaml")
    cloud = ground_truth_cloud(scenario)
    assert cloud.probabilities is not None
    request = PlanRequest(cloud, scenario.start, scenario.goal, "r", (0.41, math.nan),
                          {"zero_veto": 0.5, "zero_border": 0.03, "time_budget": 7.0}, "no plan: because")
    back = load_plan_request(save_plan_request(tmp_path / "req.npz", request))
    flat = cloud.flat_valid()
    for name in ("xyz", "rgb", "material", "friction_mean", "friction_quantile", "probabilities"):
        np.testing.assert_array_equal(getattr(back.cloud, name), getattr(flat, name))
    assert (back.start, back.goal, back.lift_first, back.settings, back.reason) == (
        scenario.start, scenario.goal, "r", request.settings, request.reason)
    assert back.stood_friction[0] == 0.41 and math.isnan(back.stood_friction[1])
    config = configured(back.settings)
    assert (config.terrain.zero_veto, config.terrain.zero_border, config.search.time_budget) == (0.5, 0.03, 7.0)
    with pytest.raises(PlanRequestError, match="unknown planner settings"):
        configured({"zero_vetoo": 0.5})


def _replan(path, out):
    return subprocess.run([CMD, "replan", str(path), "--out", str(out)], capture_output=True, text=True, timeout=300)


def test_replan_plans_a_saved_request_as_the_planner_does_and_a_refusal_again(tmp_path):
    scenario = load_scenario(ROOT / "scenarios" / "lab_wood_ceramic.yaml")
    cloud = ground_truth_cloud(scenario)
    live = plan_on_cloud(cloud, scenario).plan
    assert live.plan_found
    path = save_plan_request(tmp_path / "ok.npz", PlanRequest(cloud, scenario.start, scenario.goal))
    res = _replan(path, tmp_path / "ok")
    assert res.returncode == 0, res.stderr
    assert f"replanned: {len(live.stances)} stances, cost {live.cost:.0f}" in res.stdout
    assert (tmp_path / "ok" / "plan.png").stat().st_size > 10000

    cloth = load_scenario(ROOT / "scenarios" / "lab_cloth.yaml")
    patch = next(p for p in cloth.floor if p.material == "cloth")
    on_cloth = Stance(FootPose(np.mean(patch.x), np.mean(patch.y) + 0.1, 0.0),
                      FootPose(np.mean(patch.x), np.mean(patch.y) - 0.1, 0.0))
    path = save_plan_request(tmp_path / "bad.npz", PlanRequest(ground_truth_cloud(cloth), cloth.start, on_cloth,
                                                                reason="the live reason"))
    res = _replan(path, tmp_path / "bad")
    assert res.returncode == 1, res.stderr
    assert "live: the live reason" in res.stdout and "replanned: no plan: goal left foot" in res.stdout
    assert "cloth" in res.stdout


def test_a_file_that_is_not_a_request_is_refused_in_one_line(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    res = _replan(junk, tmp_path / "out")
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "is not a plan request file" in res.stderr
    np.savez(tmp_path / "other.npz", header=np.array('{"version": 99}'))
    with pytest.raises(PlanRequestError, match="version 99"):
        load_plan_request(tmp_path / "other.npz")
