"""The friction-annotated point cloud: what perception produces and the planners consume.

Organized clouds keep the image layout (H, W); unorganized ones are (N,). Points with no data are
NaN in ``xyz`` (as Multisense's organized clouds), never dropped, so pixel and point indices agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from friction_walk.errors import FrictionWalkError


class CloudError(FrictionWalkError):
    """A cloud's arrays do not fit together."""


@dataclass(frozen=True)
class FrictionCloud:
    xyz: np.ndarray  # (..., 3) float32 [m], NaN = no data
    rgb: np.ndarray  # (..., 3) uint8
    material: np.ndarray  # (...,) uint8 class id (materials.NO_LABEL = none)
    friction_mean: np.ndarray  # (...,) float32, mean of the pixel's friction mixture
    friction_quantile: np.ndarray  # (...,) float32, its (1-η)-quantile Q
    frame_id: str = "map"
    stamp: float = 0.0  # [s]

    def __post_init__(self) -> None:
        shape = self.xyz.shape[:-1]
        if self.xyz.shape[-1:] != (3,):
            raise CloudError(f"xyz must end in 3 coordinates, got shape {self.xyz.shape}")
        for name in ("material", "friction_mean", "friction_quantile"):
            if getattr(self, name).shape != shape:
                raise CloudError(f"{name} has shape {getattr(self, name).shape}, expected {shape}")
        if self.rgb.shape != (*shape, 3):
            raise CloudError(f"rgb has shape {self.rgb.shape}, expected {(*shape, 3)}")

    @property
    def organized(self) -> bool:
        return self.xyz.ndim == 3

    @property
    def valid(self) -> np.ndarray:
        """Mask of points with data (finite xyz)."""
        return np.isfinite(self.xyz).all(axis=-1)

    def flat_valid(self) -> "FrictionCloud":
        """The points with data, as an unorganized (N,) cloud."""
        m = self.valid
        return FrictionCloud(self.xyz[m], self.rgb[m], self.material[m], self.friction_mean[m],
                             self.friction_quantile[m], self.frame_id, self.stamp)

    def transformed(self, pose: np.ndarray, frame_id: str) -> "FrictionCloud":
        """The cloud with points mapped by the 4x4 ``pose`` into ``frame_id``."""
        xyz = (self.xyz.astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]).astype(np.float32)
        return FrictionCloud(xyz, self.rgb, self.material, self.friction_mean, self.friction_quantile, frame_id,
                             self.stamp)


def concatenate(clouds: list[FrictionCloud], frame_id: str | None = None) -> FrictionCloud:
    """The points with data of several clouds (same frame) as one unorganized cloud."""
    if not clouds:
        raise CloudError("nothing to concatenate")
    frame = frame_id or clouds[0].frame_id
    if any(c.frame_id != frame for c in clouds):
        raise CloudError(f"clouds are in different frames: {sorted({c.frame_id for c in clouds})}")
    flat = [c.flat_valid() for c in clouds]
    return FrictionCloud(*(np.concatenate([getattr(f, k) for f in flat]) for k in
                           ("xyz", "rgb", "material", "friction_mean", "friction_quantile")),
                         frame_id=frame, stamp=max(c.stamp for c in clouds))
