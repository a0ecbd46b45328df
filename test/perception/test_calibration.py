"""Calibration of the shipped model's friction quantile on held-out lab scenes (wood beside ceramic,
test-split textures): at least a fraction η of floor pixels get Q ≤ the floor's true friction,
which is the chance constraint's promise. True friction = the table mean, because that is the
friction the simulated floor has (see friction_walk.perception.calibration for why not a draw
from the p.d.f.)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from friction_walk.materials import load_materials
from friction_walk.paths import DEFAULT_MODEL
from friction_walk.perception.calibration import calibrate, lab_scene, render_lab_frames
from friction_walk.perception.pipeline import FrictionPerception, PerceptionParams
from friction_walk.perception.release import CALIBRATION, ETA
from friction_walk.perception.synthetic import SEEDS_PER_SCENE, texture_block
from friction_walk.scenario import load_scenario
from friction_walk.paths import SCENARIO_DIR

MAT = load_materials()


def test_lab_scenes_copy_the_lab_floor_with_test_textures():
    lab = load_scenario(SCENARIO_DIR / "lab_wood_ceramic.yaml")
    spec = lab_scene(0, CALIBRATION["seed"])
    assert [(p.material, p.x, p.y) for p in spec.patches] == [(p.material, p.x, p.y) for p in lab.floor]
    train = {s for i in range(2000) for s in range(texture_block("train", 0, i), texture_block("train", 0, i) + SEEDS_PER_SCENE)}
    assert not set(spec.texture_seeds) & train
    assert spec.texture_seed == texture_block("test", CALIBRATION["seed"], 0)


def test_calibrate_counts_floor_pixels_against_the_table_mean():
    wood, ceramic, cloth = MAT.by_name("wood").id, MAT.by_name("ceramic").id, MAT.by_name("cloth").id
    truth = np.array([[wood, wood, ceramic, cloth]])
    pred = np.array([[wood, ceramic, ceramic, cloth]])
    q = np.array([[0.5, 0.89, 0.8, 0.0]])  # the second wood pixel is over-confident (0.89 > 0.88)
    r = calibrate([(truth, pred, q)])
    assert r.n_pixels == 3 and r.fraction_below_true == pytest.approx(2 / 3)
    assert r.per_material == {"wood": 0.5, "ceramic": 1.0} and r.accuracy == pytest.approx(2 / 3)


@pytest.fixture(scope="module")
def result():
    perception = FrictionPerception(DEFAULT_MODEL, PerceptionParams(eta=ETA))
    frames = render_lab_frames(perception, CALIBRATION["scenes"], CALIBRATION["views"], CALIBRATION["seed"])
    return calibrate(frames)


def test_quantile_is_calibrated_on_held_out_lab_scenes(result):
    assert result.n_pixels > 10_000
    assert result.fraction_below_true >= ETA, result


def test_calibration_matches_the_committed_record(result):
    record = json.loads(DEFAULT_MODEL.with_name(DEFAULT_MODEL.stem + "_eval.json").read_text())["calibration"]
    assert result.n_pixels == record["n_pixels"]
    assert result.fraction_below_true == pytest.approx(record["fraction_below_true"], abs=0.003)


def test_the_head_scan_views_show_the_lab_floor_and_the_robot_unlabelled():
    """render_head_scan: the live walk's own views, the robot's body in them without a label."""
    from friction_walk.materials import NO_LABEL
    from friction_walk.perception.calibration import render_head_scan
    from friction_walk.perception.release import HEAD_SCAN_SCENARIO
    from friction_walk.sim.world_config import load_world_config

    perception = FrictionPerception(DEFAULT_MODEL, PerceptionParams(eta=ETA))
    views = render_head_scan(perception, HEAD_SCAN_SCENARIO)
    assert [p for p, *_ in views] == list(load_world_config().head_scan)
    names = {MAT.by_name(n).id for n in ("wood", "ceramic", "cloth")}
    for pitch, truth, pred, q in views:
        assert truth.shape == pred.shape == q.shape == (272, 512)
        assert set(np.unique(truth)) - {NO_LABEL} == names  # every lab material is in both views
    feet = views[0][1]  # the steepest view: the arms and legs hide part of the floor
    assert 0.05 < (feet == NO_LABEL).mean() < 0.6
    record = json.loads(DEFAULT_MODEL.with_name(DEFAULT_MODEL.stem + "_eval.json").read_text())
    for (pitch, truth, pred, _), rec in zip(views, record["head_scan"]["views"]):
        known = truth != NO_LABEL
        assert rec["neck_pitch"] == pitch
        assert (pred[known] == truth[known]).mean() == pytest.approx(rec["pixel_accuracy"], abs=0.003)
