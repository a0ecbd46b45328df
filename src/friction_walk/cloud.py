"""The friction-annotated point cloud: what perception produces and the planners consume.

Organized clouds keep the image layout (H, W); unorganized ones are (N,). Points with no data are
NaN in ``xyz`` (as Multisense's organized clouds), never dropped, so pixel and point indices agree.

Each point may carry its class probabilities (``probabilities``, (..., K) float32 rows in
config/materials.yaml order). The planner needs them for the friction under a sole, which is the
quantile of the class probabilities *averaged* over the sole's points (DESIGN.md section 4), not a
function of the points' own quantiles. A cloud without them (an old bag, a cloud from elsewhere)
still plans, on the stricter minimum of the per-point quantiles (planning/terrain.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from friction_walk.errors import FrictionWalkError


class CloudError(FrictionWalkError):
    """A cloud's arrays do not fit together."""


#: the per-point fields, in the order FrictionCloud takes them (probabilities last: optional)
POINT_FIELDS = ("xyz", "rgb", "material", "friction_mean", "friction_quantile")


@dataclass(frozen=True)
class FrictionCloud:
    xyz: np.ndarray  # (..., 3) float32 [m], NaN = no data
    rgb: np.ndarray  # (..., 3) uint8
    material: np.ndarray  # (...,) uint8 class id (materials.NO_LABEL = none)
    friction_mean: np.ndarray  # (...,) float32, mean of the pixel's friction mixture
    friction_quantile: np.ndarray  # (...,) float32, its (1-η)-quantile Q
    frame_id: str = "map"
    stamp: float = 0.0  # [s]
    probabilities: np.ndarray | None = None  # (..., K) float32 class probabilities; rows of 0 = unknown

    def __post_init__(self) -> None:
        shape = self.xyz.shape[:-1]
        if self.xyz.shape[-1:] != (3,):
            raise CloudError(f"xyz must end in 3 coordinates, got shape {self.xyz.shape}")
        for name in ("material", "friction_mean", "friction_quantile"):
            if getattr(self, name).shape != shape:
                raise CloudError(f"{name} has shape {getattr(self, name).shape}, expected {shape}")
        if self.rgb.shape != (*shape, 3):
            raise CloudError(f"rgb has shape {self.rgb.shape}, expected {(*shape, 3)}")
        p = self.probabilities
        if p is not None and (p.ndim != len(shape) + 1 or p.shape[:-1] != shape or p.shape[-1] < 1):
            raise CloudError(f"probabilities have shape {p.shape}, expected {(*shape, 'K')}")

    @property
    def organized(self) -> bool:
        return self.xyz.ndim == 3

    @property
    def valid(self) -> np.ndarray:
        """Mask of points with data (finite xyz)."""
        return np.isfinite(self.xyz).all(axis=-1)

    def select(self, index) -> "FrictionCloud":
        """The points at ``index`` (a mask or indices over the point dimensions), every field kept."""
        p = None if self.probabilities is None else self.probabilities[index]
        return FrictionCloud(*(getattr(self, k)[index] for k in POINT_FIELDS), self.frame_id, self.stamp, p)

    def flat_valid(self) -> "FrictionCloud":
        """The points with data, as an unorganized (N,) cloud."""
        return self.select(self.valid)

    def transformed(self, pose: np.ndarray, frame_id: str) -> "FrictionCloud":
        """The cloud with points mapped by the 4x4 ``pose`` into ``frame_id``."""
        xyz = (self.xyz.astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]).astype(np.float32)
        return FrictionCloud(xyz, self.rgb, self.material, self.friction_mean, self.friction_quantile, frame_id,
                             self.stamp, self.probabilities)


def concatenate(clouds: list[FrictionCloud], frame_id: str | None = None) -> FrictionCloud:
    """The points with data of several clouds (same frame) as one unorganized cloud; it carries
    class probabilities only when every cloud does (with the same classes)."""
    if not clouds:
        raise CloudError("nothing to concatenate")
    frame = frame_id or clouds[0].frame_id
    if any(c.frame_id != frame for c in clouds):
        raise CloudError(f"clouds are in different frames: {sorted({c.frame_id for c in clouds})}")
    flat = [c.flat_valid() for c in clouds]
    probs = None
    if all(f.probabilities is not None for f in flat):
        if len({f.probabilities.shape[-1] for f in flat}) != 1:
            raise CloudError("clouds carry probabilities over different numbers of classes")
        probs = np.concatenate([f.probabilities.astype(np.float32, copy=False) for f in flat])
    return FrictionCloud(*(np.concatenate([getattr(f, k) for f in flat]) for k in POINT_FIELDS),
                         frame_id=frame, stamp=max(c.stamp for c in clouds), probabilities=probs)
