"""Friction-annotated organized clouds from a depth image, the camera model and per-pixel
materials and friction (DESIGN.md section 1): one point per pixel in the camera's optical frame,
NaN where the depth has no data, as the Multisense's organized clouds.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from friction_walk.cloud import FrictionCloud
from friction_walk.errors import FrictionWalkError
from friction_walk.sim.camera import CameraModel


class CloudBuildError(FrictionWalkError):
    """Images that do not fit together."""


@lru_cache(maxsize=8)
def _rays(width: int, height: int, fx: float, fy: float, cx: float, cy: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel (x/z, y/z) of the optical rays, cached per camera (float32)."""
    u = (np.arange(width, dtype=np.float32) - cx) / fx
    v = (np.arange(height, dtype=np.float32) - cy) / fy
    return np.broadcast_to(u[None, :], (height, width)), np.broadcast_to(v[:, None], (height, width))


def organized_cloud(depth: np.ndarray, camera: CameraModel, rgb: np.ndarray, material: np.ndarray,
                    friction_mean: np.ndarray, friction_quantile: np.ndarray, frame_id: str,
                    stamp: float = 0.0, probabilities: np.ndarray | None = None) -> FrictionCloud:
    """The organized cloud of ``depth`` [m] (NaN, <= 0 or inf = no data); ``probabilities``:
    (H, W, K) class probabilities per pixel, carried by the points."""
    h, w = depth.shape
    if (w, h) != (camera.width, camera.height):
        raise CloudBuildError(f"depth is {w}x{h} but camera_info says {camera.width}x{camera.height}")
    for name, a in (("rgb", rgb[..., 0]), ("material", material), ("friction_mean", friction_mean),
                    ("friction_quantile", friction_quantile)):
        if a.shape != (h, w):
            raise CloudBuildError(f"{name} is {a.shape[1]}x{a.shape[0]}, depth is {w}x{h}")
    if probabilities is not None and probabilities.shape[:2] != (h, w):
        raise CloudBuildError(f"probabilities are {probabilities.shape[1]}x{probabilities.shape[0]}, depth is {w}x{h}")
    z = depth.astype(np.float32, copy=True)
    z[~np.isfinite(z) | (z <= 0)] = np.nan
    rx, ry = _rays(w, h, float(camera.fx), float(camera.fy), float(camera.cx), float(camera.cy))
    xyz = np.empty((h, w, 3), np.float32)
    np.multiply(rx, z, out=xyz[..., 0])
    np.multiply(ry, z, out=xyz[..., 1])
    xyz[..., 2] = z
    return FrictionCloud(xyz, np.ascontiguousarray(rgb, dtype=np.uint8), material.astype(np.uint8, copy=False),
                         friction_mean.astype(np.float32, copy=False), friction_quantile.astype(np.float32, copy=False),
                         frame_id, stamp,
                         None if probabilities is None else probabilities.astype(np.float32, copy=False))
