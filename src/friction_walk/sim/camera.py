"""A pinhole stereo camera like the Multisense SL's, rendered by PyBullet's software renderer.

Images are rectified (no distortion), in the optical frame convention (z forward, x right, y
down). Depth is the optical-axis distance [m], NaN where the ray hits nothing (REP 118).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from friction_walk.errors import FrictionWalkError
from friction_walk.sim.bullet import pb

#: Optical frame (z forward, y down) -> OpenGL camera frame (-z forward, y up).
_OPTICAL_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


class CameraError(FrictionWalkError):
    """Bad camera parameters."""


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics of a rectified pinhole camera [px] and its clipping range [m]."""

    width: int = 1024
    height: int = 544
    fx: float = 610.2  # 1024 px over an 80° horizontal field of view, as the Multisense SL's mode
    fy: float = 610.2
    cx: float = 511.5
    cy: float = 271.5
    near: float = 0.05
    far: float = 20.0
    baseline: float = 0.07  # [m] left-right distance of the stereo pair

    def __post_init__(self) -> None:
        if self.width < 8 or self.height < 8 or self.fx <= 0 or self.fy <= 0 or not 0 < self.near < self.far:
            raise CameraError(f"bad camera model: {self}")

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float = 80.0, **kw) -> "CameraModel":
        """Square pixels, principal point at the image centre, the given horizontal field of view."""
        if not 10.0 <= hfov_deg <= 170.0:
            raise CameraError(f"horizontal field of view {hfov_deg}° must be in [10, 170]")
        f = (width / 2.0) / np.tan(np.radians(hfov_deg) / 2.0)
        return cls(width=width, height=height, fx=f, fy=f, cx=(width - 1) / 2.0, cy=(height - 1) / 2.0, **kw)

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def projection_matrix(self) -> list[float]:
        """OpenGL projection (column-major, as PyBullet takes it) matching these intrinsics.

        Pixel centres: u = fx X/Z + cx with u = 0 at the centre of the first column.
        """
        w, h, n, f = self.width, self.height, self.near, self.far
        p = np.zeros((4, 4))
        p[0, 0] = 2.0 * self.fx / w
        p[1, 1] = 2.0 * self.fy / h
        p[0, 2] = 1.0 - 2.0 * (self.cx + 0.5) / w
        p[1, 2] = 2.0 * (self.cy + 0.5) / h - 1.0
        p[2, 2] = -(f + n) / (f - n)
        p[2, 3] = -2.0 * f * n / (f - n)
        p[3, 2] = -1.0
        return p.T.reshape(-1).tolist()

    def project(self, points_optical: np.ndarray) -> np.ndarray:
        """(N, 2) pixel coordinates (u, v) of (N, 3) points in the optical frame."""
        z = points_optical[:, 2:3]
        return (points_optical[:, :2] / z) * np.array([self.fx, self.fy]) + np.array([self.cx, self.cy])

    def rays(self) -> np.ndarray:
        """(H, W, 3) ray directions in the optical frame with z = 1 (depth times ray = point)."""
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        return np.stack([(u - self.cx) / self.fx, (v - self.cy) / self.fy, np.ones_like(u, dtype=float)], axis=-1)

    def camera_info(self, frame_id: str, right: bool = False) -> dict:
        """The ROS CameraInfo content (camera_calibration_parsers' YAML layout), rectified images.

        The right camera's projection carries Tx = -fx * baseline, as ROS stereo expects.
        """
        fx, fy, cx, cy = float(self.fx), float(self.fy), float(self.cx), float(self.cy)
        tx = -fx * float(self.baseline) if right else 0.0
        return {
            "image_width": int(self.width), "image_height": int(self.height), "camera_name": frame_id,
            "frame_id": frame_id,
            "camera_matrix": {"rows": 3, "cols": 3, "data": [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]},
            "distortion_model": "plumb_bob",
            "distortion_coefficients": {"rows": 1, "cols": 5, "data": [0.0] * 5},
            "rectification_matrix": {"rows": 3, "cols": 3, "data": np.eye(3).reshape(-1).tolist()},
            "projection_matrix": {"rows": 3, "cols": 4, "data": [fx, 0.0, cx, tx, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]},
        }

    def scaled(self, width: int, height: int) -> "CameraModel":
        """The same field of view at another resolution."""
        sx, sy = width / self.width, height / self.height
        return CameraModel(width, height, self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5,
                           (self.cy + 0.5) * sy - 0.5, self.near, self.far, self.baseline)


@dataclass(frozen=True)
class CameraFrame:
    """One rendered view."""

    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32 [m], NaN = nothing
    segmentation: np.ndarray  # (H, W) int32 PyBullet body id, -1 = nothing
    pose: np.ndarray  # 4x4 world pose of the optical frame
    camera: CameraModel


def render(client: int, camera: CameraModel, optical_pose: np.ndarray, light_direction=(0.6, 0.4, 1.0),
           shadow: bool = True) -> CameraFrame:
    """Render RGB, depth and the body-id mask seen from ``optical_pose`` (4x4 world pose)."""
    view = np.linalg.inv(optical_pose @ _OPTICAL_TO_GL)
    w, h = camera.width, camera.height
    _, _, rgba, zbuf, seg = pb.getCameraImage(
        w, h, viewMatrix=view.T.reshape(-1).tolist(), projectionMatrix=camera.projection_matrix(),
        renderer=pb.ER_TINY_RENDERER, lightDirection=list(light_direction), shadow=int(shadow),
        physicsClientId=client)
    rgb = np.reshape(np.asarray(rgba, dtype=np.uint8), (h, w, 4))[:, :, :3].copy()
    zbuf = np.reshape(np.asarray(zbuf, dtype=np.float64), (h, w))
    seg = np.reshape(np.asarray(seg, dtype=np.int32), (h, w))
    n, f = camera.near, camera.far
    depth = (f * n / (f - (f - n) * zbuf)).astype(np.float32)
    depth[(seg < 0) | (zbuf >= 1.0)] = np.nan
    return CameraFrame(rgb, depth, seg, optical_pose, camera)
