"""Organized friction clouds from depth, and the robot's own body filtered out of them."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from friction_walk.perception.cloud_builder import CloudBuildError, organized_cloud
from friction_walk.perception.self_filter import SelfFilter
from friction_walk.scenario import load_scenario
from friction_walk.sim.camera import CameraModel
from friction_walk.sim.world import SimWorld

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "lab_cloth.yaml"


def test_points_lie_on_the_pixel_rays_and_missing_depth_is_nan():
    cam = CameraModel.from_fov(64, 48, 80.0)
    depth = np.full((48, 64), 2.0, np.float32)
    depth[0, 0], depth[1, 1], depth[2, 2] = np.nan, 0.0, np.inf
    z = np.zeros((48, 64), np.float32)
    cloud = organized_cloud(depth, cam, np.zeros((48, 64, 3), np.uint8), z.astype(np.uint8), z, z, "cam")
    assert cloud.organized and cloud.xyz.shape == (48, 64, 3)
    assert np.isnan(cloud.xyz[[0, 1, 2], [0, 1, 2]]).all()
    uv = cam.project(cloud.xyz[10:12, 20:23].reshape(-1, 3).astype(np.float64))
    np.testing.assert_allclose(uv, [[u, v] for v in (10, 11) for u in (20, 21, 22)], atol=1e-4)
    with pytest.raises(CloudBuildError, match="camera_info says"):
        organized_cloud(depth[:, :10], cam, np.zeros((48, 10, 3), np.uint8), z[:, :10].astype(np.uint8), z[:, :10],
                        z[:, :10], "cam")


def test_self_filter_removes_the_robot_and_keeps_the_floor():
    world = SimWorld.build(load_scenario(SCENARIO))
    try:
        q = world.q_start.copy()
        q[world.robot.q_index("neck_pitch")] = 1.45  # looking down at its own feet
        world.body.reset(q)
        frame = world.render_camera("left", CameraModel.from_fov(256, 136, 80.0), q)
        labels = world.label_image(frame.segmentation)
        robot_pixels = frame.segmentation == world.body.body
    finally:
        world.close()
    assert robot_pixels.mean() > 0.1  # the body is in view
    z = np.zeros(labels.shape, np.float32)
    cloud = organized_cloud(frame.depth, frame.camera, frame.rgb, labels, z, z, "cam").transformed(frame.pose, "map")
    kept = SelfFilter(world.robot, image_margin=0.0).apply(cloud, q).valid
    assert kept[robot_pixels].mean() < 0.01  # the robot's own points are gone
    floor = np.isin(labels, [8, 9, 13])
    assert kept[floor].mean() > 0.95  # the floor stays (a few pixels right at the soles go too)

    # with the image margin, the floor within that many pixels of the body's silhouette goes too
    # (SegNet reads it partly from the body), the floor farther away stays
    margin = SelfFilter(world.robot, image_margin=0.03).apply(cloud, q).valid
    r = round(0.03 * labels.shape[1])
    dist = cv2.distanceTransform((~robot_pixels).astype(np.uint8), cv2.DIST_L2, 5)
    assert not margin[floor & (dist <= r - 1)].any()
    assert margin[floor & (dist > r + 2)].mean() > 0.97
    assert margin[robot_pixels].mean() < 0.01
    flat = cloud.flat_valid()  # an unorganized cloud has no image: only the body's own points go
    assert SelfFilter(world.robot, image_margin=0.03).apply(flat, q).valid.mean() > 0.5
