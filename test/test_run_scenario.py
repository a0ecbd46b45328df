"""The whole chain on the paper's lab scenarios, executed in PyBullet (issue 6 acceptance)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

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
    assert result["n_stances"] >= 13 and result["trajectory_duration_s"] > 5.0
    assert result["min_friction_margin"] > 0.0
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
