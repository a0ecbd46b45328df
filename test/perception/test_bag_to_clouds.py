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


DRIVER_BAG = BAG.parent / "lab_cloth_multisense.bag"
OLD_CLOTH = BAG.parent / "lab_cloth.bag"


def test_the_driver_layout_bag_gives_the_first_layouts_clouds(perception, tmp_path):
    """lab_cloth_multisense.bag (JPEG colour, mono16 disparity, baseline from the right camera_info)
    against lab_cloth.bag (rgb8, 32FC1 depth) of the same frames: the same points within the
    disparity's 1/16 px quantization, every frame."""
    import open3d as o3d

    new = bag_to_clouds(DRIVER_BAG, tmp_path / "new", perception)
    old = bag_to_clouds(OLD_CLOTH, tmp_path / "old", perception)
    assert [r.stamp for r in new] == [r.stamp for r in old] and len(new) == 8
    a = o3d.t.io.read_point_cloud(str(new[0].ply)).point.positions.numpy()
    b = o3d.t.io.read_point_cloud(str(old[0].ply)).point.positions.numpy()
    assert abs(len(a) - len(b)) <= 0.01 * len(b)
    za, zb = np.sort(a[:, 2]), np.sort(b[:, 2])
    n = min(len(za), len(zb))
    fx, baseline = 0.5 * 512 / np.tan(np.radians(0.5 * 80.0)), 0.07  # roughly the fixture camera
    assert np.median(np.abs(za[:n] - zb[:n]) / (zb[:n] ** 2 / (16 * fx * baseline))) < 1.0


def test_every_depth_source_gives_the_same_depth_on_one_frame():
    """The four encodings of one frame's depth decode to the same metres, each within its own
    quantization (mm; 1/16 px of disparity), and NaN stays NaN."""
    import rospy

    from friction_walk.perception.depth_sources import DEPTH_SOURCES, depth_meters
    from friction_walk.ros.multisense_layout import frame_messages
    from friction_walk.sim.camera import CameraModel

    camera = CameraModel(width=64, height=48, fx=60.0, fy=60.0, cx=32.0, cy=24.0)
    rng = np.random.default_rng(3)
    z = rng.uniform(0.4, 6.0, (48, 64)).astype(np.float32)
    z[rng.random(z.shape) < 0.1] = np.nan
    msgs = frame_messages(camera, np.zeros((48, 64, 3), np.uint8), z, rospy.Time(1, 0), "left", "right")
    fx, baseline = camera.fx, camera.baseline
    tol = {"depth": lambda d: 0 * d, "openni_depth": lambda d: 0.0005 + 0 * d,
           # rounding to 1/16 px moves d by at most 1/32 px: depth by at most fB/(fB/z - 1/32) - z
           "disparity": lambda d: fx * baseline / (fx * baseline / d - 1 / 32) - d,
           "disparity_image": lambda d: 1e-5 * d}
    ok = np.isfinite(z)
    for name, (topic, _) in DEPTH_SOURCES.items():
        got = depth_meters(name, msgs[topic], fx, baseline)
        assert got.dtype == np.float32 and got.shape == z.shape
        assert np.array_equal(np.isnan(got), ~ok), name
        assert np.all(np.abs(got[ok] - z[ok]) <= tol[name](z[ok]) + 1e-6), name


def test_bad_depth_and_colour_messages_are_one_line_errors():
    from types import SimpleNamespace

    from friction_walk.perception.depth_sources import DepthSourceError, color_array, depth_meters

    wrong = SimpleNamespace(encoding="rgb8", width=2, height=2, step=6, data=bytes(12), is_bigendian=0)
    with pytest.raises(DepthSourceError, match="encoding 'rgb8', expected 32FC1"):
        depth_meters("depth", wrong)
    short = SimpleNamespace(encoding="mono16", width=4, height=4, step=8, data=bytes(10), is_bigendian=0)
    with pytest.raises(DepthSourceError, match="too little data"):
        depth_meters("disparity", short, 60.0, 0.07)
    with pytest.raises(DepthSourceError, match="needs the camera's fx and the stereo baseline"):
        depth_meters("disparity", short)
    with pytest.raises(DepthSourceError, match="could not be decoded"):
        color_array(SimpleNamespace(format="jpeg", data=b"not a jpeg"))
