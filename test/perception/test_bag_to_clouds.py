"""bag-to-clouds reads a recorded bag without ROS and writes friction clouds (with the class
probabilities) and quantile images."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from friction_walk.materials import load_materials
from friction_walk.perception.bag_to_clouds import BagError, bag_to_clouds
from friction_walk.perception.pipeline import FrictionPerception, PerceptionParams
from friction_walk.perception.segnet import build_segnet, save_checkpoint

BAG = Path(__file__).resolve().parents[2] / "rosbag_fixtures" / "lab_wood_ceramic.bag"


@pytest.fixture(scope="module")
def perception(tmp_path_factory):
    """An untrained (seeded) network: this test is about reading bags and writing files."""
    path = tmp_path_factory.mktemp("model") / "tiny.pt"
    save_checkpoint(path, build_segnet(14, 0.25, seed=0), load_materials().names, (96, 160))
    return FrictionPerception(path, PerceptionParams())


def test_every_frame_becomes_a_cloud_with_friction_attributes(perception, tmp_path):
    import open3d as o3d
    from rosbags.rosbag1 import Reader

    with Reader(BAG) as reader:
        frames = sum(c.msgcount for c in reader.connections if c.topic == "/multisense/left/image_rect_color")
    results = bag_to_clouds(BAG, tmp_path, perception)
    assert len(results) == frames
    pc = o3d.t.io.read_point_cloud(str(results[0].ply))
    names = set(pc.point)
    assert {"positions", "colors", "friction_quantile", "friction_mean", "material"} <= names
    q = pc.point.friction_quantile.numpy()
    assert len(q) == results[0].points > 0 and np.all((q >= 0) & (q <= 1.5))
    z = pc.point.positions.numpy()[:, 2]
    assert np.all(z > 0.1) and np.all(z < 25.0)  # optical frame: in front of the camera
    names = load_materials().names
    assert {f"p_{n}" for n in names} <= set(pc.point)
    p = np.hstack([pc.point[f"p_{n}"].numpy() for n in names])
    assert p.shape == (len(q), 14) and p.dtype == np.float32
    np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-4)  # softmax rows (every point has data)
    material = pc.point.material.numpy()[:, 0]
    assert np.mean(np.argmax(p, axis=1) == material) > 0.99  # the label is the most probable class
    qimg = np.load(tmp_path / f"quantile_{results[0].stamp:.3f}.npy", allow_pickle=False)
    assert qimg.dtype == np.float32 and qimg.shape == (272, 512)


def test_a_bag_without_camera_topics_is_refused(perception, tmp_path):
    with pytest.raises(BagError, match="cannot read bag|has no /multisense"):
        bag_to_clouds(tmp_path / "missing.bag", tmp_path, perception)
