"""The lab experiment (paper section V-C): where situation 2's cloth goes, and the whole experiment
on a real 2-worker Dask cluster from ground truth and from the paper's quantiles, with its report."""

from __future__ import annotations

import json

import pytest
import yaml

from friction_walk.experiment.lab import DEFAULT_SCENE, ExperimentError, cloth_scene, run_lab_experiment
from friction_walk.planning.footsteps import FootPlacement, FootstepPlan, PlannedStance
from friction_walk.scenario import parse_scenario


def _plan(tmp_path, feet):
    """A plan whose stances put the given (side, x, y) feet down, one per stance beside the start."""
    start_l, start_r = FootPlacement(0.0, 0.1, 0.0), FootPlacement(0.0, -0.1, 0.0)
    stances = [PlannedStance(start_l, start_r, (0.3, 0.3))]
    for side, x, y in feet:
        f = FootPlacement(x, y, 0.0)
        stances.append(PlannedStance(start_l, f, (0.3, 0.3)) if side == "r" else PlannedStance(f, start_r, (0.3, 0.3)))
    path = tmp_path / "plan.json"
    FootstepPlan(True, tuple(stances), cost=1.0, epsilon=1.0).save(path)
    return path


def test_the_cloth_goes_on_the_ceramic_footstep_nearest_the_walks_middle(tmp_path):
    base = yaml.safe_load(DEFAULT_SCENE.read_text())
    plan = _plan(tmp_path, [("r", 0.2, -0.1), ("l", 0.45, 0.12), ("r", 0.55, -0.12), ("r", 0.9, -0.1)])
    data, where = cloth_scene(base, plan, "ceramic")
    cloth = data["floor"][-1]
    assert cloth["material"] == "cloth" and "(0.55, -0.12)" in where["why"]
    # centred on it in x; moved in y to stay 5 cm inside the ceramic (y < 0)
    assert sum(cloth["x"]) / 2 == pytest.approx(0.55) and cloth["y"][1] <= -0.05 + 1e-9
    scenario = parse_scenario(data)
    assert scenario.material_at(0.55, -0.2) == scenario.material_at(0.55, -0.3) != scenario.material_at(0.0, -0.1)
    assert data["true_friction"]["cloth"] == pytest.approx(0.15)


def test_without_a_ceramic_footstep_the_cloth_lies_mid_walk_and_a_scene_without_ceramic_is_refused(tmp_path):
    base = yaml.safe_load(DEFAULT_SCENE.read_text())
    data, where = cloth_scene(base, _plan(tmp_path, [("l", 0.5, 0.12)]), "ceramic")
    assert "never stepped" in where["why"] and sum(data["floor"][-1]["x"]) / 2 == pytest.approx(0.5)
    with pytest.raises(ExperimentError, match="no marble"):
        cloth_scene(base, _plan(tmp_path, []), "marble")


@pytest.mark.slow
def test_the_lab_experiment_shows_the_papers_two_behaviours(tmp_path):
    out = tmp_path / "exp"
    result = run_lab_experiment(out, perceptions=("ground-truth", "paper-quantiles"), workers=2, progress=False)
    s1, s2 = result["situations"]["1"], result["situations"]["2"]
    assert set(s1) == set(s2) == {f"{pl}_{pe}" for pl in ("friction", "blind") for pe in ("ground-truth", "paper-quantiles")}
    for runs in (s1, s2):
        for key, r in runs.items():
            if key.startswith("friction"):
                assert r["plan_found"] and r["safe"], (key, r.get("reason"), r.get("max_slip_m"))
    # the paper's Q: fewer wood steps than the blind plan
    aware = s1["friction_paper-quantiles"]["footsteps_per_material"].get("wood", 0)
    blind = s1["blind_paper-quantiles"]["footsteps_per_material"].get("wood", 0)
    assert aware < blind, (aware, blind)
    # the cloth: avoided by the aware plans, at a time cost; the blind one steps on it
    from friction_walk.experiment.report import soles_on_patch
    cloth = result["cloth"]["patch"]
    for pe in ("ground-truth", "paper-quantiles"):
        assert soles_on_patch(out / "situation2" / f"friction_{pe}" / "plan.json", cloth) == 0
        assert s2[f"friction_{pe}"]["trajectory_duration_s"] >= s1[f"friction_{pe}"]["trajectory_duration_s"]
    assert soles_on_patch(out / "situation2" / "blind_ground-truth" / "plan.json", cloth) > 0
    report = (out / "experiment.md").read_text()
    assert report.startswith("# Experiment lab") and "| Q on wood vs ceramic" in report and "0.1 vs 0.4" in report
    assert json.loads((out / "experiment.json").read_text())["cloth"] == result["cloth"]
    for figure in ("cloud.png", "plan.png", "collision_boxes.png", "zmp.png", "walk.png"):
        assert (out / "situation1" / "friction_ground-truth" / figure).stat().st_size > 1000, figure
