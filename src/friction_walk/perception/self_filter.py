"""Remove the robot's own body from its camera's cloud (what robot_self_filter does on real robots).

When the head looks down it sees its arms, torso and feet; left in the cloud they would be taken
for obstacles and for ground. Each point inside a link's visual primitive (box or cylinder from
the URDF: what the camera sees, actuator housings included; grown by ``padding``) at the robot's
configuration becomes NaN.

In an organized cloud the pixels next to the body's silhouette go too (``image_margin``, a fraction
of the image width): SegNet labels a pixel from a neighbourhood, so floor seen beside the robot's
legs is read partly from their grey (as snow or metal) — the "shadow" of robot_self_filter. Around
the start stance the planner assumes the ground it can no longer see (planning/start_region.py).
"""

from __future__ import annotations

import dataclasses

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import cv2
import numpy as np

from friction_walk.cloud import FrictionCloud
from friction_walk.model.robot import RobotModel


@dataclass(frozen=True)
class _Primitive:
    link: str
    origin: np.ndarray  # 4x4 in the link frame
    kind: str  # box | cylinder
    dims: tuple[float, ...]  # box: sx, sy, sz; cylinder: radius, length


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def visual_primitives(urdf_xml: str) -> list[_Primitive]:
    out = []
    for link in ET.fromstring(urdf_xml).iter("link"):
        for col in link.iter("visual"):
            o = col.find("origin")
            t = np.eye(4)
            if o is not None:
                t[:3, 3] = [float(v) for v in o.get("xyz", "0 0 0").split()]
                t[:3, :3] = _rpy(*[float(v) for v in o.get("rpy", "0 0 0").split()])
            g = col.find("geometry")
            box, cyl = g.find("box"), g.find("cylinder")
            if box is not None:
                out.append(_Primitive(link.get("name"), t, "box", tuple(float(v) for v in box.get("size").split())))
            elif cyl is not None:
                out.append(_Primitive(link.get("name"), t, "cylinder", (float(cyl.get("radius")), float(cyl.get("length")))))
    return out


PADDING = 0.03  # [m] the visual primitives grown by this
IMAGE_MARGIN = 0.03  # fraction of the image width around the body's silhouette


class SelfFilter:
    def __init__(self, robot: RobotModel, padding: float = PADDING, image_margin: float = IMAGE_MARGIN) -> None:
        self.robot, self.padding, self.image_margin = robot, padding, image_margin
        self.primitives = visual_primitives(robot.urdf_path.read_text()) if robot.urdf_path.exists() else []

    def mask(self, points_world: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Boolean mask of the (N, 3) world points that lie on the robot at ``q``."""
        poses = self.robot.link_poses(q)
        hit = np.zeros(len(points_world), bool)
        pad = self.padding
        for prim in self.primitives:
            t = poses[prim.link] @ prim.origin
            local = (points_world - t[:3, 3]) @ t[:3, :3]
            if prim.kind == "box":
                half = np.array(prim.dims) / 2.0 + pad
                hit |= np.all(np.abs(local) <= half, axis=1)
            else:
                r, length = prim.dims
                hit |= (np.hypot(local[:, 0], local[:, 1]) <= r + pad) & (np.abs(local[:, 2]) <= length / 2.0 + pad)
        return hit

    def apply(self, cloud_world: FrictionCloud, q: np.ndarray) -> FrictionCloud:
        """The cloud (world frame) with the robot's own points set to NaN (organized: and those
        within ``image_margin`` of the body's silhouette)."""
        xyz = cloud_world.xyz.reshape(-1, 3)
        valid = np.isfinite(xyz).all(axis=1)
        drop = np.zeros(len(xyz), bool)
        drop[valid] = self.mask(xyz[valid].astype(np.float64), q)
        if cloud_world.organized and self.image_margin > 0 and drop.any():
            h, w = cloud_world.xyz.shape[:2]
            r = int(round(self.image_margin * w))
            if r > 0:
                disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
                drop = cv2.dilate(drop.reshape(h, w).astype(np.uint8), disk).ravel().astype(bool)
        out = xyz.copy()
        out[drop] = np.nan
        return dataclasses.replace(cloud_world, xyz=out.reshape(cloud_world.xyz.shape))
