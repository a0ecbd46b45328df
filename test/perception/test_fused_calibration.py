"""Calibration of the fused friction map (DESIGN.md section 4, "Fusing views"): on held-out head
scans (the lab with a cloth on the tiles; outdoors asphalt, grass and a puddle; test-split
textures) through the shipped model, fused as the planner node fuses them, Q <= the true friction
under a ground voxel on >= η of the voxels, per material and overall, as ``evaluate
--fused-calibration`` measures it. And ``run-scenario --perception segnet`` builds that same map."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from friction_walk.paths import DEFAULT_MODEL, SCENARIO_DIR
from friction_walk.perception.calibration import (FUSED_SCENES, FUSED_SEED, KINDS, LAB_SCENARIOS, ground_calibration,
                                                  held_out_scenes)
from friction_walk.perception.commands import non_negative_int, register
from friction_walk.perception.release import CALIBRATION, ETA
from friction_walk.perception.synthetic import SEEDS_PER_SCENE, texture_block
from friction_walk.planning.config import load_planner_config
from friction_walk.planning.friction_map import FrictionMap, FrictionMapParams
from friction_walk.scenario import load_scenario

#: the materials each held-out scene shows, and those the shipped model is known to miss
EXPECTED = {"lab_cloth.yaml": ("wood", "ceramic", "cloth"), "outdoor_puddle.yaml": ("asphalt", "grass", "water")}
MODEL_MISSES = {("lab_cloth.yaml", "cloth"): "the shipped SegNet reads the cloth as metal / ceramic / carpet: Q <= "
                "its true 0.15 on ~0.16 of its voxels (issue 17 item 3: a model that sees the cloth)"}


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="friction_walk")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


@pytest.fixture(scope="module")
def metrics(tmp_path_factory):
    """``evaluate --fused-calibration`` of the shipped model (a two-image dataset for the rest)."""
    root = tmp_path_factory.mktemp("fused")
    assert _run(["make-dataset", "--out", str(root / "data"), "--count", "2", "--split", "test", "--width", "64",
                 "--height", "48", "--views-per-scene", "2", "--supersample", "1", "--seed", "7", "--quiet"]) == 0
    assert _run(["evaluate", "--model", str(DEFAULT_MODEL), "--data", str(root / "data"), "--out", str(root / "eval"),
                 "--examples", "1", "--quiet", "--device", "cpu", "--fused-calibration"]) == 0
    return json.loads((root / "eval" / "metrics.json").read_text())["fused_map_calibration"]


def test_the_scenes_are_held_out_and_show_their_materials(metrics):
    train = {s for i in range(2000) for s in range(texture_block("train", 0, i), texture_block("train", 0, i) + SEEDS_PER_SCENE)}
    assert FUSED_SEED not in (CALIBRATION["seed"], 0, 500)  # no lab calibration, test split or CI subset seed
    assert metrics["eta"] == ETA and len(metrics["scenes"]) == len(FUSED_SCENES) >= 2
    for scene, spec in zip(metrics["scenes"], FUSED_SCENES):
        seed = texture_block("test", FUSED_SEED, spec.index)
        assert scene["texture_seed"] == seed and not set(range(seed, seed + 8)) & train
        assert scene["n_views"] == 2
        fused = scene["fused"]["per_material"]
        assert set(fused) == set(EXPECTED[spec.scenario]) and min(f["n"] for f in fused.values()) > 1000
        for kind in KINDS:  # every figure counts the same ground
            assert set(scene[kind]["per_material"]) == set(fused)
        assert scene["points"]["n"] > scene["views"]["n"] > scene["fused"]["n"]  # fused: one voxel, many points


def test_the_fused_map_is_calibrated_overall(metrics):
    assert metrics["fused"]["fraction_below_true"] >= ETA, metrics["fused"]
    for scene in metrics["scenes"]:
        assert scene["fused"]["fraction_below_true"] >= ETA, (scene["name"], scene["fused"])


@pytest.mark.parametrize(("scenario", "material"), [
    pytest.param(s, m, marks=[pytest.mark.xfail(strict=True, reason=MODEL_MISSES[(s, m)])] if (s, m) in MODEL_MISSES
                 else []) for s, ms in EXPECTED.items() for m in ms])
def test_the_fused_map_is_calibrated_per_material(metrics, scenario, material):
    scene = next(s for s in metrics["scenes"] if s["scenario"] == scenario)
    got = scene["fused"]["per_material"][material]
    assert got["fraction_below_true"] >= ETA, (scenario, material, got)


def test_the_planner_reads_each_start_sole_and_plans_or_says_why(metrics):
    """``planner_readiness``: the start soles as the planner reads them on the fused map, and the
    plan or its reason. A sole's Q is 0 exactly when its mixture's zero-friction mass reaches
    1 - η (those classes are a point mass at 0: DESIGN.md section 4), and a refused start says so."""
    for scene in metrics["scenes"]:
        r = scene["planner"]
        for side in ("left", "right"):
            sole = r["start_soles"][side]
            assert 0.0 <= sole["zero_friction_mass"] <= 1.0 and 0.0 <= sole["q"] <= 2.0, (scene["name"], sole)
            assert (sole["q"] == 0.0) == (sole["zero_friction_mass"] >= 1.0 - ETA - 1e-9), (scene["name"], sole)
        assert r["plan_found"] == (r["reason"] == "") and (r["stances"] > 2) == r["plan_found"], r
        assert r["plan_found"] or not r["footsteps_on_zero_friction"]
        if any(v["q"] == 0.0 for v in r["start_soles"].values()):
            assert "no usable friction where the robot stands" in r["reason"], r


@pytest.mark.xfail(strict=True, reason="issue 17: under the shipped SegNet a sole on this held-out lab scan's wood at "
                   "the goal holds >= 5 % zero-friction mass (Q = 0), so the planner refuses it (the start soles "
                   "read 0.04 / 0.01 here, 0.08 / 0.12 on the shipped lab scene); a model that passes is what the "
                   "mission needs")
def test_the_planner_plans_the_lab_from_the_fused_head_scan_and_keeps_off_the_cloth(metrics):
    """What the mission needs of a model: a plan, and no footstep on the cloth it must see. (At a
    320x176 input the shipped model plans this scan, and puts the right sole on the cloth twice.)"""
    lab = next(s for s in metrics["scenes"] if s["scenario"] == "lab_cloth.yaml")["planner"]
    assert lab["plan_found"] and not lab["footsteps_on_zero_friction"], lab


def test_more_held_out_scans_are_lab_scenes_on_textures_of_their_own():
    """``evaluate --fused-calibration-scenes N``: the two scans plus N lab scans, lab_cloth and
    lab_wood_ceramic in turn, each on a texture block no other scan uses."""
    assert held_out_scenes() == FUSED_SCENES
    scenes = held_out_scenes(5)
    assert scenes[:len(FUSED_SCENES)] == FUSED_SCENES and len(scenes) == len(FUSED_SCENES) + 5
    assert len({s.index for s in scenes}) == len(scenes) and len({s.name for s in scenes}) == len(scenes)
    extra = scenes[len(FUSED_SCENES):]
    assert [s.scenario for s in extra] == [LAB_SCENARIOS[i % 2] for i in range(5)]
    assert all((SCENARIO_DIR / s.scenario).is_file() for s in extra)
    with pytest.raises(ValueError, match=">= 0"):
        held_out_scenes(-1)
    assert non_negative_int("3") == 3
    for bad in ("-1", "2.5", "x"):
        with pytest.raises(argparse.ArgumentTypeError, match="whole number"):
            non_negative_int(bad)


def test_ground_calibration_counts_voxels_against_the_true_friction():
    from friction_walk.cloud import FrictionCloud

    lab = load_scenario(SCENARIO_DIR / "lab_cloth.yaml")
    xyz = np.array([[0.5, 0.5, 0.0], [0.5, 0.5, 0.005], [0.5, -0.5, 0.0], [0.55, -0.25, 0.0], [0.55, -0.25, 0.0],
                    [0.5, 0.5, 0.3], [9.0, 9.0, 0.0]], np.float32)  # wood x2, ceramic, cloth x2, a box top, off the floor
    q = np.array([0.88, 0.9, 0.0, 0.1, 0.2, 0.0, 0.0], np.float32)
    cloud = FrictionCloud(xyz, np.zeros((7, 3), np.uint8), np.zeros(7, np.uint8), q, q, "map")
    counts = ground_calibration(cloud, lab)
    assert counts["wood"] == {"n": 2, "below": 1, "zero": 0, "true_friction": 0.88, "traversable": True}
    assert counts["ceramic"]["n"] == 1 and counts["ceramic"]["zero"] == 1
    assert counts["cloth"] == {"n": 2, "below": 1, "zero": 0, "true_friction": 0.15, "traversable": False}


class _ColourPerception:
    """A stand-in for FrictionPerception that reads class probabilities off the pixels' colours (a
    fixed softmax), so that no network runs here; deterministic in the image."""

    def cloud(self, rgb, depth, camera, frame_id):
        from friction_walk.perception.cloud_builder import organized_cloud
        from friction_walk.perception.friction import pixel_friction

        logits = rgb.astype(np.float32) @ np.random.default_rng(0).normal(0, 0.05, (3, 14)).astype(np.float32)
        e = np.exp(logits - logits.max(-1, keepdims=True))
        probs = (e / e.sum(-1, keepdims=True)).astype(np.float32)
        fr = pixel_friction(probs, ETA)
        return None, organized_cloud(depth, camera, rgb, probs.argmax(-1).astype(np.uint8), fr.mean, fr.quantile,
                                     frame_id, 0.0, probs)


def test_run_scenario_fuses_the_head_scan_as_the_planner_node_does():
    """perceived_cloud: the head scan's clouds (self-filtered, map frame) into a FrictionMap with the
    node's defaults, each seen from its camera: one point per voxel, with class probabilities."""
    from friction_walk.run_scenario import head_scan_clouds, head_scan_map_params, perceived_cloud
    from friction_walk.sim.world import SimWorld

    params = head_scan_map_params(ETA)
    assert params == FrictionMapParams(voxel_size=load_planner_config().cloud_spacing)  # the node's defaults
    assert params.voxel_size == 0.01 and params.policy == "fuse"
    world = SimWorld.build(load_scenario(SCENARIO_DIR / "lab_cloth.yaml"))
    try:
        camera = world.config.camera.scaled(128, 68)
        clouds = head_scan_clouds(world, _ColourPerception(), camera)
        got = perceived_cloud(world, DEFAULT_MODEL, ETA, camera=camera, perception=_ColourPerception())
    finally:
        world.close()
    assert len(clouds) == 2
    expected = FrictionMap(params)
    for cloud, origin in clouds:
        assert origin.shape == (3,) and 1.0 < origin[2] < 1.5  # the camera, in the head
        expected.add(cloud, origin)
    want = expected.cloud()
    n_points = sum(int(np.isfinite(c.xyz).all(-1).sum()) for c, _ in clouds)
    assert got.probabilities is not None and len(got.xyz) == len(want.xyz) < n_points
    np.testing.assert_array_equal(got.xyz, want.xyz)
    np.testing.assert_array_equal(got.friction_quantile, want.friction_quantile)
    np.testing.assert_array_equal(got.probabilities, want.probabilities)
