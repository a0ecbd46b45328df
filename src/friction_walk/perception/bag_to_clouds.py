"""Friction clouds from a recorded ROS 1 bag without ROS: the bag is read with the pure-Python
``rosbags`` library (no roscore, no Debian ROS), each camera frame goes through the same
perception as the node, and the results are written as files people can open anywhere:

- ``cloud_<stamp>.ply``: the friction cloud (points with data only) with the attributes
  ``friction_quantile``, ``friction_mean``, ``material``, colours and, when the cloud carries them
  (perception's clouds do), the class probabilities as one float32 attribute per material,
  ``p_<material>`` in config/materials.yaml order (``p_asphalt`` ... ``p_wood``, as the
  ``/friction/cloud`` fields are named; a row of zeros = unknown) (open3d tensor point cloud);
- ``quantile_<stamp>.png`` (white μ = 0, black μ = 1) and ``quantile_<stamp>.npy`` (float32);
- ``material_<stamp>.png`` (class colours).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from friction_walk.cloud import FrictionCloud
from friction_walk.errors import FrictionWalkError
from friction_walk.materials import load_materials
from friction_walk.perception.pipeline import FrictionPerception
from friction_walk.sim.camera import CameraModel

IMAGE_TOPIC = "/multisense/left/image_rect_color"
DEPTH_TOPIC = "/multisense/depth"
INFO_TOPIC = "/multisense/left/camera_info"


class BagError(FrictionWalkError):
    """A bag that cannot be read or holds no usable camera frames."""


@dataclass(frozen=True)
class BagFrameResult:
    stamp: float
    ply: Path
    points: int


def _stamp(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def _image(msg) -> np.ndarray:
    dtypes = {"rgb8": (np.uint8, 3), "bgr8": (np.uint8, 3), "32FC1": (np.float32, 1), "16UC1": (np.uint16, 1),
              "mono16": (np.uint16, 1)}
    if msg.encoding not in dtypes:
        raise BagError(f"image encoding {msg.encoding!r} not supported (rgb8, bgr8, 32FC1, 16UC1)")
    dtype, ch = dtypes[msg.encoding]
    row = msg.width * ch * np.dtype(dtype).itemsize
    buf = np.asarray(msg.data, dtype=np.uint8)
    if msg.step < row or buf.size < msg.step * msg.height:
        raise BagError(f"{msg.width}x{msg.height} {msg.encoding} image with too little data")
    a = buf[: msg.step * msg.height].reshape(msg.height, msg.step)[:, :row].copy().view(dtype)
    a = a.reshape(msg.height, msg.width, ch)
    if msg.encoding == "bgr8":
        a = a[:, :, ::-1]
    if ch == 1:
        a = a[:, :, 0]
        if a.dtype == np.uint16:
            z = a.astype(np.float32) / 1000.0
            z[a == 0] = np.nan
            return z
    return np.ascontiguousarray(a)


def write_ply(cloud: FrictionCloud, path: Path) -> int:
    """The cloud's points with data, with friction attributes, as PLY. Returns the point count."""
    import open3d as o3d

    flat = cloud.flat_valid()
    pc = o3d.t.geometry.PointCloud(o3d.core.Tensor(flat.xyz.astype(np.float32)))
    pc.point.colors = o3d.core.Tensor(flat.rgb.astype(np.float32) / 255.0)
    pc.point.friction_quantile = o3d.core.Tensor(flat.friction_quantile.reshape(-1, 1).astype(np.float32))
    pc.point.friction_mean = o3d.core.Tensor(flat.friction_mean.reshape(-1, 1).astype(np.float32))
    pc.point.material = o3d.core.Tensor(flat.material.reshape(-1, 1).astype(np.int32))
    if flat.probabilities is not None:
        names = load_materials().names
        if flat.probabilities.shape[-1] != len(names):
            raise BagError(f"the cloud's probabilities are over {flat.probabilities.shape[-1]} classes, "
                           f"config/materials.yaml has {len(names)}")
        p = np.ascontiguousarray(flat.probabilities.astype(np.float32, copy=False).T)
        for name, column in zip(names, p):
            pc.point[f"p_{name}"] = o3d.core.Tensor(column.reshape(-1, 1))
    if not o3d.t.io.write_point_cloud(str(path), pc):
        raise BagError(f"could not write {path}")
    return len(flat.xyz)


def bag_to_clouds(bag: Path, out: Path, perception: FrictionPerception, max_frames: int | None = None,
                  max_stamp_difference: float = 0.02) -> list[BagFrameResult]:
    """Process every camera frame of ``bag`` (image + depth with the same stamp + camera_info)."""
    from rosbags.rosbag1 import Reader, ReaderError
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    out.mkdir(parents=True, exist_ok=True)
    images, depths, info = {}, {}, None
    try:
        with Reader(bag) as reader:
            conns = [c for c in reader.connections if c.topic in (IMAGE_TOPIC, DEPTH_TOPIC, INFO_TOPIC)]
            if not any(c.topic == IMAGE_TOPIC for c in conns):
                raise BagError(f"{bag} has no {IMAGE_TOPIC}; topics: {sorted({c.topic for c in reader.connections})}")
            for conn, _, raw in reader.messages(connections=conns):
                msg = store.deserialize_ros1(raw, conn.msgtype)
                if conn.topic == INFO_TOPIC:
                    info = info or msg
                elif conn.topic == IMAGE_TOPIC:
                    images[_stamp(msg.header)] = msg
                else:
                    depths[_stamp(msg.header)] = msg
    except (ReaderError, OSError) as exc:
        raise BagError(f"cannot read bag {bag}: {exc}") from None
    if info is None:
        raise BagError(f"{bag} has no {INFO_TOPIC}: the camera intrinsics are needed for the cloud")
    k = info.K if hasattr(info, "K") else info.k
    camera = CameraModel(width=info.width, height=info.height, fx=k[0], fy=k[4], cx=k[2], cy=k[5])
    results = []
    for t in sorted(images)[:max_frames]:
        near = [s for s in depths if abs(s - t) <= max_stamp_difference]
        if not near:
            continue
        msg = images[t]
        rgb, depth = _image(msg), _image(depths[min(near, key=lambda s: abs(s - t))])
        friction, cloud = perception.cloud(rgb, depth, camera, msg.header.frame_id, t)
        tag = f"{t:.3f}"
        ply = out / f"cloud_{tag}.ply"
        n = write_ply(cloud, ply)
        cv2.imwrite(str(out / f"quantile_{tag}.png"), friction.quantile_image())
        np.save(out / f"quantile_{tag}.npy", friction.friction_quantile.astype(np.float32), allow_pickle=False)
        cv2.imwrite(str(out / f"material_{tag}.png"), friction.material_image(perception.materials)[:, :, ::-1])
        results.append(BagFrameResult(t, ply, n))
    if not results:
        raise BagError(f"{bag}: no image had a depth image with the same stamp (within {max_stamp_difference} s)")
    return results
