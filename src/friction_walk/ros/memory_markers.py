"""rviz markers of a friction memory over the planner's map (issue 21): the map cells where
experience lowered friction, coloured by the capped quantile (red 0 → green ≥ 1), and the place
cells soles touched outlined flat on the floor (green: every step there held, red: one slipped)."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Vector3
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from friction_walk.cloud import FrictionCloud
from friction_walk.knowledge.friction_memory import FrictionMemory


def memory_markers(memory: FrictionMemory, cloud: FrictionCloud, eta: float, frame_id: str, stamp) -> MarkerArray:
    size = memory.place_size
    capped = Marker(ns="friction_memory_caps", id=0, type=Marker.CUBE_LIST, action=Marker.ADD)
    touched = Marker(ns="friction_memory_steps", id=1, type=Marker.CUBE_LIST, action=Marker.ADD)
    for m, height in ((capped, 0.004), (touched, 0.002)):
        m.header.frame_id, m.header.stamp = frame_id, stamp
        m.pose.orientation.w = 1.0
        m.scale = Vector3(x=size, y=size, z=height)
    if memory.observations:
        flat, caps = memory.cloud_caps(cloud, eta)
        xyz = flat.xyz.astype(np.float64)
        low = np.isfinite(caps)
        if low.any():
            cells = np.floor(xyz[low, :2] / size).astype(np.int64)
            uniq, inv = np.unique(cells, axis=0, return_inverse=True)
            inv = inv.reshape(-1)
            q = np.full(len(uniq), np.inf)
            np.minimum.at(q, inv, caps[low])
            z = np.zeros(len(uniq))
            np.maximum.at(z, inv, xyz[low, 2])
            for (i, j), qi, zi in zip(uniq, q, z):
                capped.points.append(Point(x=(i + 0.5) * size, y=(j + 0.5) * size, z=float(zi) + 0.006))
                v = float(np.clip(qi, 0.0, 1.0))
                capped.colors.append(ColorRGBA(r=1.0 - v, g=v, b=0.1, a=0.8))
    for (i, j), bad in sorted(memory.touched_places().items()):
        touched.points.append(Point(x=(i + 0.5) * size, y=(j + 0.5) * size, z=0.002))
        touched.colors.append(ColorRGBA(r=1.0 if bad else 0.1, g=0.2 if bad else 0.9, b=0.1, a=0.5))
    if not capped.points:
        capped.action = Marker.DELETE
    if not touched.points:
        touched.action = Marker.DELETE
    return MarkerArray(markers=[capped, touched])
