"""The synthetic dataset generator: splits never share a texture seed, scenes are pure functions of
their seeds, every material can appear, rendering is deterministic and labels are body masks."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from friction_walk.materials import NO_LABEL, load_materials
from friction_walk.perception.dataset import load_dataset
from friction_walk.perception.synthetic import (SEEDS_PER_SCENE, SPLITS, GeneratorConfig, GeneratorError, View,
                                                draw_scene, make_dataset, optical_pose, read_manifest, render_scene,
                                                texture_block)

MAT = load_materials()
#: Small floors and coarse textures: a scene renders in well under a second.
SMALL = GeneratorConfig(width=64, height=48, views_per_scene=2, supersample=1, floor_half_extent=(1.5, 2.0),
                        patches=(2, 4), px_per_m=(48.0, 64.0))


def test_texture_seeds_of_splits_are_disjoint():
    seen = {}
    for split in SPLITS:
        seeds = set()
        for seed in (0, 1, 2, 77):
            for index in range(300):
                b = texture_block(split, seed, index)
                seeds.update(range(b, b + SEEDS_PER_SCENE))
        seen[split] = seeds
    assert not seen["train"] & seen["test"] and not seen["train"] & seen["val"] and not seen["val"] & seen["test"]
    # seeds 0..63 are config/world.yaml's default textures (scenario renders, bags): no split has them
    assert not set(range(SEEDS_PER_SCENE)) & (seen["train"] | seen["val"] | seen["test"])


def test_scene_texture_seeds_stay_in_their_block():
    for split in SPLITS:
        for index in range(20):
            spec = draw_scene(split, 3, index)
            block = texture_block(split, 3, index)
            assert all(block <= s < block + SEEDS_PER_SCENE for s in spec.texture_seeds)
            assert len(set(spec.texture_seeds)) == len(spec.texture_seeds)


def test_scenes_are_functions_of_split_seed_and_index():
    assert draw_scene("train", 0, 5) == draw_scene("train", 0, 5)
    assert draw_scene("train", 0, 5) != draw_scene("test", 0, 5)
    assert draw_scene("train", 0, 5) != draw_scene("train", 1, 5)
    assert draw_scene("train", 0, 5).views != draw_scene("train", 0, 6).views


def test_every_material_appears_and_cameras_follow_the_ranges():
    c = GeneratorConfig()
    used, heights, pitches, shadows = set(), [], [], []
    for index in range(60):
        spec = draw_scene("train", 0, index, c)
        used |= {p.material for p in spec.patches} | {b.material for b in spec.boxes}
        for v in spec.views:
            heights.append(v.position[2])
            pitches.append(np.degrees(v.pitch))
            shadows.append(v.shadow)
    assert used | {"sky"} == set(MAT.names) and "sky" in used  # sky is also drawn as a floor patch now and then
    assert c.camera_height[0] <= min(heights) and max(heights) <= c.camera_height[1]
    assert min(pitches) < 10 and max(pitches) > 60  # both sky-showing and floor-only views
    assert 0.3 < np.mean(shadows) < 0.7


def test_bad_arguments():
    with pytest.raises(GeneratorError, match="split"):
        texture_block("training", 0, 0)
    with pytest.raises(GeneratorError, match="seed"):
        texture_block("train", -1, 0)
    with pytest.raises(GeneratorError, match="too small"):
        GeneratorConfig(width=16, height=16)


def test_optical_pose_looks_along_yaw_and_down_by_pitch():
    pose = optical_pose((1.0, 2.0, 1.5), yaw=np.pi / 2, pitch=np.radians(30))
    z = pose[:3, 2]
    assert np.allclose(z, [0.0, np.cos(np.radians(30)), -0.5])
    assert np.allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3)) and np.isclose(np.linalg.det(pose[:3, :3]), 1.0)
    assert pose[2, 0] == pytest.approx(0.0)  # no roll: image x stays horizontal


def test_rendered_labels_come_from_the_body_mask():
    spec = draw_scene("val", 0, 2, SMALL)
    up = View((0.0, 0.0, 1.5), 0.0, np.radians(-5.0), 0.0, 80.0, False, (0.3, 0.2, 1.0), False, 12.0)
    down = replace(up, pitch=np.radians(85.0))  # sees only the floor (half extent >= 1.5 m)
    spec = replace(spec, views=(up, down))
    looking_up, looking_down = render_scene(spec, SMALL)
    sky = MAT.by_name("sky").id
    assert looking_up.rgb.shape == (48, 64, 3) and looking_up.labels.shape == (48, 64)
    assert (looking_up.labels[:10] == sky).mean() > 0.9  # the backdrop fills the upper image
    assert (looking_down.labels != NO_LABEL).all() and sky not in looking_down.labels
    floor = {MAT.by_name(p.material).id for p in spec.patches} | {MAT.by_name(b.material).id for b in spec.boxes}
    assert set(np.unique(looking_down.labels)) <= floor


def test_robot_views_see_the_robot_unlabelled_and_leave_other_datasets_unchanged():
    """A robot view is the standing robot's head camera: its body (unlabelled) at the bottom of a
    steep view of the floor; drawing robot views changes nothing but the views chosen."""
    config = replace(SMALL, robot_view_fraction=1.0, robot_neck_pitch=(1.45, 1.45))
    spec = draw_scene("val", 0, 2, config)
    plain = draw_scene("val", 0, 2, SMALL)
    assert all(v.robot is not None and v.neck_pitch == 1.45 and v.wide for v in spec.views)
    n = len(plain.patches)
    assert replace(spec, views=(), patches=spec.patches[:n]) == replace(plain, views=())
    scenes = [(draw_scene("val", 0, i, config), len(draw_scene("val", 0, i, SMALL).patches)) for i in range(6)]
    assert sum(len(scene.patches) - base for scene, base in scenes) >= 3
    for scene, base in scenes:  # every piece lies in front of one of its scene's robots
        for m in scene.patches[base:]:
            centre = np.array([np.mean(m.x), np.mean(m.y)])
            ahead_side = [np.array([[np.cos(v.robot[2]), np.sin(v.robot[2])], [-np.sin(v.robot[2]), np.cos(v.robot[2])]])
                          @ (centre - v.robot[:2]) for v in scene.views]
            assert any(config.mock_up_ahead[0] - 1e-9 <= a <= config.mock_up_ahead[1] + 1e-9 and abs(b) <= 0.5 + 1e-9
                       for a, b in ahead_side)
            assert config.mock_up_side[0] - 1e-9 <= m.x[1] - m.x[0] <= config.mock_up_side[1] + 1e-9
    assert [v.robot[:2] for v in spec.views] == [v.position[:2] for v in plain.views]  # stands where the camera was
    with_robot = render_scene(replace(spec, views=spec.views[:1]), SMALL)[0]
    without = render_scene(replace(plain, views=(replace(spec.views[0], robot=None, position=(0.0, 0.0, 1.2),
                                                         pitch=np.radians(83.0)),)), SMALL)[0]
    body = with_robot.labels == NO_LABEL
    assert 0.02 < body.mean() < 0.5, "the robot's body should fill part of the view at the feet pitch"
    assert body[-8:].mean() > body[:8].mean()  # at the bottom of the image, where the feet are
    assert (without.labels != NO_LABEL).all()  # the same camera without a robot sees only floor
    with pytest.raises(GeneratorError, match="robot_view_fraction"):
        GeneratorConfig(robot_view_fraction=1.5)


def test_make_dataset_is_deterministic_and_records_its_seeds(tmp_path):
    a = make_dataset(tmp_path / "a", 3, "train", 4, SMALL, progress=False)
    b = make_dataset(tmp_path / "b", 3, "train", 4, SMALL, progress=False)
    t = make_dataset(tmp_path / "t", 3, "test", 4, SMALL, progress=False)
    assert a.names == ["s00000_v00", "s00000_v01", "s00001_v00"]
    da, db, dt = (load_dataset(p) for p in (a.root, b.root, t.root))
    assert np.array_equal(da.images, db.images) and np.array_equal(da.labels, db.labels)
    assert not np.array_equal(da.images, dt.images)
    assert set(np.unique(da.labels)) <= set(range(14)) | {NO_LABEL}
    ma, mt = read_manifest(a.root), read_manifest(t.root)
    assert ma["split"] == "train" and ma["count"] == 3 and len(ma["scenes"]) == 2
    seeds_a = {s for sc in ma["scenes"] for s in sc["texture_seeds"]}
    seeds_t = {s for sc in mt["scenes"] for s in sc["texture_seeds"]}
    assert seeds_a and not seeds_a & seeds_t
    assert sum(ma["pixels_per_class"].values()) == int((da.labels != NO_LABEL).sum())
    with pytest.raises(GeneratorError, match="not empty"):
        make_dataset(a.root, 1, "train", 4, SMALL, progress=False)
