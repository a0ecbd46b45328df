"""The ground around the start stance that the robot's own body hides from its camera.

A head camera cannot see under the feet nor the strip just in front of the toes (the chest is in
the way). A walking robot has seen that ground before it stopped there; this module states that
memory as an explicit assumption: where the cloud has no point within ``margin`` of the start
soles, the ground is the soles' plane and carries the material and friction of the nearest point
the camera did see. Nothing is added where the cloud already has data.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial import cKDTree

from friction_walk.cloud import FrictionCloud, concatenate
from friction_walk.scenario import Stance


def fill_start_region(cloud: FrictionCloud, start: Stance, sole: tuple[float, float], margin: float,
                      spacing: float = 0.01, z: float = 0.0) -> tuple[FrictionCloud, int]:
    """The cloud plus assumed ground points around the start soles; returns (cloud, points added)."""
    flat = cloud.flat_valid() if cloud.organized else cloud
    if margin <= 0 or len(flat.xyz) == 0:
        return flat, 0
    length, width = sole
    pts = []
    for foot in (start.left, start.right):
        gx = np.arange(-length / 2 - margin, length / 2 + margin + 1e-9, spacing)
        gy = np.arange(-width / 2 - margin, width / 2 + margin + 1e-9, spacing)
        xx, yy = np.meshgrid(gx, gy)
        c, s = np.cos(foot.yaw), np.sin(foot.yaw)
        pts.append(np.stack([foot.x + c * xx.ravel() - s * yy.ravel(), foot.y + s * xx.ravel() + c * yy.ravel()], 1))
    cand = np.unique(np.round(np.concatenate(pts) / spacing).astype(np.int64), axis=0) * spacing
    floor = np.abs(flat.xyz[:, 2] - z) < 0.03
    if not floor.any():
        return flat, 0
    tree = cKDTree(flat.xyz[floor, :2])
    dist, idx = tree.query(cand, k=1)
    blind = dist > 1.5 * spacing
    if not blind.any():
        return flat, 0
    src = np.flatnonzero(floor)[idx[blind]]
    new_xyz = np.column_stack([cand[blind], np.full(blind.sum(), z)]).astype(np.float32)
    assumed = dataclasses.replace(flat.select(src), xyz=new_xyz)
    return concatenate([flat, assumed], flat.frame_id), int(blind.sum())
