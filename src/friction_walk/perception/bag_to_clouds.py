"""Friction clouds from a recorded ROS 1 bag without ROS: the bag is read with the pure-Python
``rosbags`` library (no roscore, no Debian ROS), each camera frame goes through the same
perception as the node, and the results are written as files people can open anywhere.

The bag may hold the colour raw or ``/compressed`` and any of the Multisense driver's depth
sources (perception/depth_sources.py; ``depth_source`` ``auto`` picks as the node does, from the
bag's topics); frames pair by stamp within ``max_stamp_difference``. Written:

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
from friction_walk.perception.depth_sources import (COLOR_TOPIC, COMPRESSED_TOPIC, DEPTH_SOURCES, DepthSourceError,
                                                    baseline_from_right_info, color_array, depth_meters,
                                                    pick_depth_source)
from friction_walk.perception.pipeline import FrictionPerception
from friction_walk.sim.camera import CameraModel

INFO_TOPICS = ("/multisense/left/camera_info", COLOR_TOPIC + "/camera_info")
RIGHT_INFO_TOPIC = "/multisense/right/camera_info"


class BagError(FrictionWalkError):
    """A bag that cannot be read or holds no usable camera frames."""


@dataclass(frozen=True)
class BagFrameResult:
    stamp: float
    ply: Path
    points: int


def _stamp(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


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
                  max_stamp_difference: float = 0.02, depth_source: str = "auto",
                  baseline: float | None = None) -> list[BagFrameResult]:
    """Process every camera frame of ``bag`` (colour + depth with the same stamp + camera_info).
    ``baseline`` [m]: for a mono16 disparity when the bag has no right camera_info."""
    from rosbags.rosbag1 import Reader, ReaderError
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    out.mkdir(parents=True, exist_ok=True)
    images, depths, info, right = {}, {}, None, None
    try:
        with Reader(bag) as reader:
            topics = {c.topic for c in reader.connections}
            color = COLOR_TOPIC if COLOR_TOPIC in topics else COMPRESSED_TOPIC
            if color not in topics:
                raise BagError(f"{bag} has no {COLOR_TOPIC} (raw or /compressed); topics: {sorted(topics)}")
            try:
                source = pick_depth_source(topics) if depth_source == "auto" else depth_source
            except DepthSourceError as exc:
                raise BagError(f"{bag}: {exc}; topics: {sorted(topics)}") from None
            if source not in DEPTH_SOURCES:
                raise BagError(f"unknown depth source {source!r}; choose auto or one of {', '.join(DEPTH_SOURCES)}")
            depth_topic = DEPTH_SOURCES[source][0]
            wanted = {color, depth_topic, *INFO_TOPICS, RIGHT_INFO_TOPIC}
            conns = [c for c in reader.connections if c.topic in wanted]
            for conn, _, raw in reader.messages(connections=conns):
                msg = store.deserialize_ros1(raw, conn.msgtype)
                if conn.topic in INFO_TOPICS:
                    info = info or msg
                elif conn.topic == RIGHT_INFO_TOPIC:
                    right = right or msg
                elif conn.topic == color:
                    images[_stamp(msg.header)] = msg
                else:
                    depths[_stamp(msg.header)] = msg
    except (ReaderError, OSError) as exc:
        raise BagError(f"cannot read bag {bag}: {exc}") from None
    if info is None:
        raise BagError(f"{bag} has no {' or '.join(INFO_TOPICS)}: the camera intrinsics are needed for the cloud")
    k = info.K if hasattr(info, "K") else info.k
    camera = CameraModel(width=info.width, height=info.height, fx=k[0], fy=k[4], cx=k[2], cy=k[5])
    if source == "disparity" and baseline is None:
        if right is None:
            raise BagError(f"{bag}: a mono16 disparity needs the stereo baseline: the bag has no {RIGHT_INFO_TOPIC}; "
                           f"give --baseline")
        baseline = baseline_from_right_info(right)
    results = []
    for t in sorted(images)[:max_frames]:
        near = [s for s in depths if abs(s - t) <= max_stamp_difference]
        if not near:
            continue
        msg = images[t]
        try:
            rgb = color_array(msg)
            depth = depth_meters(source, depths[min(near, key=lambda s: abs(s - t))], camera.fx, baseline)
        except DepthSourceError as exc:
            raise BagError(f"{bag}: frame {t:.3f}: {exc}") from None
        if depth.shape != rgb.shape[:2] or (camera.width, camera.height) != (rgb.shape[1], rgb.shape[0]):
            raise BagError(f"{bag}: frame {t:.3f}: sizes disagree: colour {rgb.shape[1]}x{rgb.shape[0]}, depth "
                           f"{depth.shape[1]}x{depth.shape[0]}, camera_info {camera.width}x{camera.height}")
        friction, cloud = perception.cloud(rgb, depth, camera, msg.header.frame_id, t)
        tag = f"{t:.3f}"
        ply = out / f"cloud_{tag}.ply"
        n = write_ply(cloud, ply)
        cv2.imwrite(str(out / f"quantile_{tag}.png"), friction.quantile_image())
        np.save(out / f"quantile_{tag}.npy", friction.friction_quantile.astype(np.float32), allow_pickle=False)
        cv2.imwrite(str(out / f"material_{tag}.png"), friction.material_image(perception.materials)[:, :, ::-1])
        results.append(BagFrameResult(t, ply, n))
    if not results:
        raise BagError(f"{bag}: no image had a {source} depth with the same stamp (within {max_stamp_difference} s)")
    return results
