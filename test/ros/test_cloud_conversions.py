"""FrictionCloud <-> PointCloud2: round trips through the ROS 1 wire bytes, with and without the 14
class probabilities (UINT8 p_<material> fields, p * 255), organized shape and the older fields'
offsets kept, and clouds from elsewhere (an old bag without p_*, fields in another order) read."""

from __future__ import annotations

import io

import numpy as np
import pytest
from sensor_msgs.msg import PointCloud2, PointField

from friction_walk.cloud import FrictionCloud
from friction_walk.materials import load_materials
from friction_walk.ros.cloud_conversions import (PROBABILITY_FIELDS, cloud_array, cloud_to_msg, msg_to_cloud,
                                                  quantize_probabilities)
from friction_walk.ros.conversions import MessageError

K = len(load_materials())
OLD_OFFSETS = {"x": 0, "y": 4, "z": 8, "rgb": 12, "friction_mean": 16, "friction_quantile": 20, "material": 24}


def _wire(msg: PointCloud2) -> PointCloud2:
    """The message as a subscriber gets it (serialized and read back)."""
    buf = io.BytesIO()
    msg.serialize(buf)
    return PointCloud2().deserialize(buf.getvalue())


def _cloud(rng, shape=(6, 8), probabilities=True) -> FrictionCloud:
    xyz = rng.normal(size=(*shape, 3)).astype(np.float32)
    xyz[0, 0] = np.nan  # a pixel without data
    p = rng.dirichlet(np.full(K, 0.3), shape).astype(np.float32) if probabilities else None
    if p is not None:
        p[0, 0] = 0.0  # unknown
    material = rng.integers(0, K, shape).astype(np.uint8)
    return FrictionCloud(xyz, rng.integers(0, 256, (*shape, 3)).astype(np.uint8), material,
                         rng.random(shape).astype(np.float32), rng.random(shape).astype(np.float32),
                         "multisense/left_camera_optical_frame", 12.5, p)


def _assert_same_points(a: FrictionCloud, b: FrictionCloud) -> None:
    np.testing.assert_array_equal(a.xyz, b.xyz)
    np.testing.assert_array_equal(a.rgb, b.rgb)
    np.testing.assert_array_equal(a.material, b.material)
    np.testing.assert_array_equal(a.friction_mean, b.friction_mean)
    np.testing.assert_array_equal(a.friction_quantile, b.friction_quantile)
    assert (a.frame_id, a.stamp) == (b.frame_id, pytest.approx(b.stamp))


def test_probabilities_round_trip_within_a_255th_and_the_organized_shape_is_kept(rng):
    cloud = _cloud(rng)
    msg = _wire(cloud_to_msg(cloud))
    assert (msg.height, msg.width) == (6, 8) and not msg.is_dense
    fields = {f.name: f for f in msg.fields}
    assert [n for n in fields if n.startswith("p_")] == [f"p_{n}" for n in load_materials().names]
    assert list(PROBABILITY_FIELDS)[:2] == ["p_asphalt", "p_grass"] and PROBABILITY_FIELDS[-1] == "p_wood"
    assert all(fields[n].datatype == PointField.UINT8 and fields[n].count == 1 for n in PROBABILITY_FIELDS)
    # the older fields keep their offsets (rviz, the C++ mesh node), the p_* follow material
    assert {n: fields[n].offset for n in OLD_OFFSETS} == OLD_OFFSETS
    assert msg.point_step == 40 and msg.row_step == 40 * 8
    back = msg_to_cloud(msg)
    _assert_same_points(back, cloud)
    assert back.probabilities.shape == (6, 8, K) and back.probabilities.dtype == np.float32
    assert np.abs(back.probabilities - cloud.probabilities).max() <= 0.5 / 255 + 1e-6
    np.testing.assert_array_equal(back.probabilities[0, 0], 0.0)  # unknown stays unknown
    # the bytes are round(p * 255)
    raw = cloud_array(msg, ())
    np.testing.assert_array_equal(raw["p_wood"], np.rint(cloud.probabilities[..., -1] * 255).astype(np.uint8))


def test_an_unorganized_cloud_round_trips_too(rng):
    cloud = _cloud(rng).flat_valid()
    back = msg_to_cloud(_wire(cloud_to_msg(cloud)))
    assert back.xyz.shape == (47, 3) and back.probabilities.shape == (47, K)
    _assert_same_points(back, cloud)
    assert np.abs(back.probabilities - cloud.probabilities).max() <= 0.5 / 255 + 1e-6


def test_a_cloud_without_probabilities_keeps_the_old_layout_and_reads_back_without(rng):
    cloud = _cloud(rng, probabilities=False)
    msg = _wire(cloud_to_msg(cloud))
    assert [f.name for f in msg.fields] == list(OLD_OFFSETS) and msg.point_step == 28
    back = msg_to_cloud(msg)
    _assert_same_points(back, cloud)
    assert back.probabilities is None


def test_a_cloud_lacking_some_p_fields_has_no_probabilities(rng):
    msg = cloud_to_msg(_cloud(rng))
    msg.fields = [f for f in msg.fields if f.name != "p_cloth"]
    back = msg_to_cloud(msg)
    assert back.probabilities is None and back.xyz.shape == (6, 8, 3)


def test_p_fields_in_any_order_and_place_are_read(rng):
    """A cloud from elsewhere: p_* fields reversed, behind a float, point_step 64."""
    cloud = _cloud(rng, shape=(3, 4))
    n = 12
    dtype = np.dtype({"names": ["x", "y", "z", "friction_quantile", *reversed(PROBABILITY_FIELDS)],
                      "formats": ["<f4"] * 4 + ["u1"] * K, "offsets": [0, 4, 8, 12, *range(20, 20 + K)],
                      "itemsize": 64})
    arr = np.zeros(n, dtype)
    for k, c in enumerate("xyz"):
        arr[c] = cloud.xyz.reshape(-1, 3)[:, k]
    arr["friction_quantile"] = cloud.friction_quantile.reshape(-1)
    q = quantize_probabilities(cloud.probabilities.reshape(-1, K))
    for k, name in enumerate(PROBABILITY_FIELDS):
        arr[name] = q[:, k]
    fields = [PointField(name=name, offset=dtype.fields[name][1],
                         datatype=PointField.UINT8 if name.startswith("p_") else PointField.FLOAT32, count=1)
              for name in dtype.names]
    msg = PointCloud2(height=3, width=4, fields=fields, point_step=64, row_step=64 * 4, data=arr.tobytes(),
                      is_dense=False)
    back = msg_to_cloud(_wire(msg))
    assert back.probabilities.shape == (3, 4, K)
    assert np.abs(back.probabilities - cloud.probabilities).max() <= 0.5 / 255 + 1e-6


def test_bad_probabilities_are_named(rng):
    cloud = _cloud(rng)
    with pytest.raises(MessageError, match="over 3 classes"):
        cloud_to_msg(FrictionCloud(cloud.xyz, cloud.rgb, cloud.material, cloud.friction_mean,
                                   cloud.friction_quantile, probabilities=cloud.probabilities[..., :3]))
    msg = cloud_to_msg(cloud)
    for f in msg.fields:
        if f.name == "p_sand":
            f.datatype = PointField.INT8
    with pytest.raises(MessageError, match="p_sand"):
        msg_to_cloud(msg)
    np.testing.assert_array_equal(quantize_probabilities(np.array([np.nan, -0.5, 1.5, 0.5 / 255, 0.4 / 255],
                                                                  np.float32)), [0, 0, 255, 1, 0])
