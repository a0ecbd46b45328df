"""The render worker process: frames arrive without blocking the caller; failures are reported."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from friction_walk.scenario import load_scenario
from friction_walk.sim.camera import CameraModel
from friction_walk.sim.render_worker import RenderWorker, RenderWorkerError
from friction_walk.sim.world import SimWorld

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "lab_cloth.yaml"


def test_frames_match_rendering_in_process():
    camera = CameraModel.from_fov(160, 85, 80.0)
    world = SimWorld.build(load_scenario(SCENARIO))
    try:
        direct = world.render_camera("left", camera)
        with RenderWorker(SCENARIO, camera) as worker:
            assert worker.poll() is None  # nothing requested yet
            assert worker.request(2.5, world.q_start)
            assert not worker.request(2.6, world.q_start)  # one frame at a time
            t0 = time.perf_counter()
            frame = None
            while frame is None and time.perf_counter() - t0 < 60:
                frame = worker.poll(0.05)
    finally:
        world.close()
    assert frame is not None and frame.stamp == 2.5
    np.testing.assert_array_equal(frame.left_rgb, direct.rgb)
    np.testing.assert_allclose(frame.depth, direct.depth, equal_nan=True)
    assert frame.right_rgb.shape == frame.left_rgb.shape
    np.testing.assert_allclose(np.linalg.norm(frame.left_pose[:3, 3] - frame.right_pose[:3, 3]), 0.07, atol=1e-9)


def test_a_bad_scenario_is_reported_not_hung(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("floor: [")
    with pytest.raises(RenderWorkerError, match="malformed YAML"):
        RenderWorker(bad, CameraModel.from_fov(64, 48, 80.0))
