"""Friction from one camera frame: SegNet's material probabilities, the per-pixel friction mixture
and its (1-η)-quantile, and with depth the organized friction cloud (DESIGN.md section 1).

The network runs at ``input_size`` (the image is resized to it, then results are brought back to
the image's size with nearest-neighbour sampling, so a quantile is never blended across a material
boundary into a value no pixel has). The class probabilities come back the same way and travel
with the cloud: the planner's friction under a sole is computed from them (DESIGN.md section 4).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from friction_walk.cloud import FrictionCloud
from friction_walk.errors import FrictionWalkError
from friction_walk.materials import MaterialTable, load_materials
from friction_walk.paths import DEFAULT_MODEL
from friction_walk.perception.cloud_builder import organized_cloud
from friction_walk.perception.friction import DEFAULT_ETA, pixel_friction
from friction_walk.perception.segnet import inference_net, load_checkpoint, predict_probabilities
from friction_walk.sim.camera import CameraModel


class PerceptionError(FrictionWalkError):
    """An image the perception cannot use."""


@dataclass(frozen=True)
class PerceptionParams:
    eta: float = DEFAULT_ETA  # chance-constraint level; Q = the (1-η)-quantile
    input_size: tuple[int, int] = (0, 0)  # (width, height) [px] SegNet runs at; (0, 0) = the model's training size
    device: str = "cpu"
    bf16: bool = False  # bfloat16 autocast with channels_last (faster on CPUs with AMX)
    flip_average: bool = True  # average SegNet's logits with those of the mirrored image (segnet.predict_logits)


@dataclass(frozen=True)
class FrameFriction:
    """Per-pixel results at the image's resolution."""

    labels: np.ndarray  # (H, W) uint8 most likely material id
    friction_mean: np.ndarray  # (H, W) float32
    friction_quantile: np.ndarray  # (H, W) float32, Q_{1-η}
    timings: dict[str, float] = field(default_factory=dict)  # [s] per step
    probabilities: np.ndarray | None = None  # (H, W, K) float32 class probabilities

    def material_image(self, materials: MaterialTable | None = None) -> np.ndarray:
        """(H, W, 3) uint8 class colours."""
        return (materials or load_materials()).colors[self.labels]

    def quantile_image(self) -> np.ndarray:
        """(H, W) uint8 picture of Q as the paper draws it: white μ = 0, black μ = 1."""
        return (255.0 * (1.0 - np.clip(self.friction_quantile, 0.0, 1.0)) + 0.5).astype(np.uint8)


@lru_cache(maxsize=8)
def _nearest_indices(size: tuple[int, int], source: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of the ``source`` (width, height) pixel whose centre is nearest to each pixel
    of an image of ``size``: nearest-neighbour upsampling by indexing (any number of channels)."""
    (w, h), (sw, sh) = size, source
    rows = np.minimum(((np.arange(h) + 0.5) * sh / h).astype(np.int64), sh - 1)
    cols = np.minimum(((np.arange(w) + 0.5) * sw / w).astype(np.int64), sw - 1)
    return rows, cols


class FrictionPerception:
    """A loaded SegNet and the material table, turning frames into friction."""

    def __init__(self, model_path: Path | str = DEFAULT_MODEL, params: PerceptionParams = PerceptionParams(),
                 materials: MaterialTable | None = None) -> None:
        self.materials = materials or load_materials()
        self.params = params
        self.model, self.meta = load_checkpoint(model_path, params.device, expected_classes=self.materials.names)
        self.net = inference_net(self.model)  # batch norms folded: what segment() runs (segnet.inference_net)
        w, h = params.input_size
        if (w, h) == (0, 0):
            h, w = self.meta.input_size
        if w < 32 or h < 32:
            raise PerceptionError(f"input size {w}x{h} is too small for SegNet (>= 32x32)")
        self.input_size = (int(w), int(h))

    def warm_up(self) -> float:
        """Run one frame of noise through every step; returns its seconds. The first frame pays for
        numba's compilation (seconds on a cold cache) and torch's lazy set-up; a node that warms up
        before subscribing does not drop the first frames of a live stream for it."""
        t0 = time.perf_counter()
        w, h = self.input_size
        rgb = np.random.default_rng(0).integers(0, 256, (h, w, 3), dtype=np.uint8)
        camera = CameraModel(w, h, fx=w, fy=w, cx=w / 2.0, cy=h / 2.0)
        self.cloud(rgb, np.ones((h, w), np.float32), camera, "warm_up")
        return time.perf_counter() - t0

    def segment(self, rgb: np.ndarray) -> FrameFriction:
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise PerceptionError(f"expected an (H, W, 3) uint8 RGB image, got {rgb.dtype} {rgb.shape}")
        t0 = time.perf_counter()
        h, w = rgb.shape[:2]
        small = rgb if (w, h) == self.input_size else cv2.resize(rgb, self.input_size, interpolation=cv2.INTER_AREA)
        probs = predict_probabilities(self.net, small, self.params.device, self.params.bf16,
                                      self.params.flip_average)
        t1 = time.perf_counter()
        fr = pixel_friction(probs, self.params.eta)
        labels = probs.argmax(axis=-1).astype(np.uint8)
        t2 = time.perf_counter()
        mean, q, probs = fr.mean.astype(np.float32), fr.quantile.astype(np.float32), probs.astype(np.float32)
        if (w, h) != self.input_size:
            rows, cols = _nearest_indices((w, h), self.input_size)
            labels, mean, q, probs = (a.take(rows, 0).take(cols, 1) for a in (labels, mean, q, probs))  # 3x fancy indexing's speed
        return FrameFriction(labels, mean, q, {"segnet": t1 - t0, "quantile": t2 - t1,
                                               "resize": time.perf_counter() - t2}, probs)

    def cloud(self, rgb: np.ndarray, depth: np.ndarray, camera: CameraModel, frame_id: str, stamp: float = 0.0,
              friction: FrameFriction | None = None) -> tuple[FrameFriction, FrictionCloud]:
        """Per-pixel friction and the organized friction cloud in the camera's optical frame."""
        if depth.shape != rgb.shape[:2]:
            raise PerceptionError(f"depth is {depth.shape[1]}x{depth.shape[0]}, image {rgb.shape[1]}x{rgb.shape[0]}")
        friction = friction or self.segment(rgb)
        t0 = time.perf_counter()
        cloud = organized_cloud(depth, camera, rgb, friction.labels, friction.friction_mean,
                                friction.friction_quantile, frame_id, stamp, friction.probabilities)
        friction.timings["cloud"] = time.perf_counter() - t0
        return friction, cloud
