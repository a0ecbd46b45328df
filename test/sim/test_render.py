"""The head camera sees what the scenario holds, where the camera model says it should."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from friction_walk.materials import NO_LABEL
from friction_walk.scenario import load_scenario
from friction_walk.sim.world import SimWorld

ROOT = Path(__file__).resolve().parents[2]


def _floor_hits(frame):
    """World points where each pixel's ray meets z = 0, and the optical depth there."""
    rays = frame.camera.rays().reshape(-1, 3)  # optical frame, z = 1
    r, p = frame.pose[:3, :3], frame.pose[:3, 3]
    dirs = rays @ r.T
    lam = -p[2] / dirs[:, 2]  # optical depth: rays have z = 1 in the optical frame
    pts = p + lam[:, None] * dirs
    return pts.reshape(frame.camera.height, frame.camera.width, 3), lam.reshape(frame.camera.height, frame.camera.width)


@pytest.mark.parametrize("name", ["lab_wood_ceramic", "lab_cloth"])
def test_labels_and_depth_match_the_camera_model(name):
    scenario = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    world = SimWorld.build(scenario)
    try:
        frame = world.render_camera("left", world.config.camera.scaled(512, 272))
        labels = world.label_image(frame.segmentation)
    finally:
        world.close()
    # 1. patch corners, projected with the camera model, land on pixels of that patch's material
    checked = 0
    world_to_optical = np.linalg.inv(frame.pose)
    for patch in scenario.floor:
        inset = 0.04
        for cx in (patch.x[0] + inset, patch.x[1] - inset):
            for cy in (patch.y[0] + inset, patch.y[1] - inset):
                p = world_to_optical[:3, :3] @ np.array([cx, cy, 0.0]) + world_to_optical[:3, 3]
                if p[2] <= 0:
                    continue
                u, v = np.round(frame.camera.project(p[None])[0]).astype(int)
                if 0 <= u < frame.camera.width and 0 <= v < frame.camera.height:
                    expected = scenario.material_at(cx, cy)
                    if labels[v, u] != NO_LABEL:  # not hidden behind the robot's own body
                        assert labels[v, u] == expected, (patch.material, cx, cy)
                        checked += 1
    assert checked >= 4
    # 2. every floor pixel: its label is the material where its ray meets the floor, its depth the ray's
    pts, lam = _floor_hits(frame)
    floor = np.isin(labels, list(world.floor_bodies.values()))
    assert floor.mean() > 0.3
    truth = scenario.material_at(pts[..., 0], pts[..., 1])
    agree = (truth == labels)[floor]
    assert agree.mean() > 0.99  # disagreements only on the one-pixel borders between patches
    err = np.abs(frame.depth - lam)[floor]
    assert np.nanmax(err) < 0.01
    assert set(np.unique(labels[floor])) >= {8, 13}


def test_render_command_writes_the_design_files(tmp_path):
    res = subprocess.run([str(ROOT / "launch_scripts" / "friction_walk"), "render", str(ROOT / "scenarios" / "lab_cloth.yaml"),
                          "--out", str(tmp_path), "--width", "320", "--height", "170"], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    import cv2

    rgb = cv2.imread(str(tmp_path / "rgb.png"))
    labels = cv2.imread(str(tmp_path / "labels.png"), cv2.IMREAD_UNCHANGED)
    depth = np.load(tmp_path / "depth.npy", allow_pickle=False)
    info = yaml.safe_load((tmp_path / "camera_info.yaml").read_text())
    assert rgb.shape == (170, 320, 3) and labels.shape == (170, 320) and depth.shape == (170, 320)
    assert depth.dtype == np.float32 and labels.dtype == np.uint8
    assert {8, 9, 13} <= set(np.unique(labels))
    assert info["image_width"] == 320 and len(info["camera_matrix"]["data"]) == 9
