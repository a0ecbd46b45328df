"""Operator corrections: "this region is cloth" (issue 21). A person who sees the model call a rug
"water", or miss a towel, draws a polygon in the map frame and names its material; until the
correction is cleared, every map point inside it has that material for sure (class probability 1,
its table friction), whatever perception said. The planner then reads it like any other ground.

A corrections file (``--corrections FILE`` on ``plan`` and ``run-scenario``) is YAML::

    frame: map                     # optional; the only frame the map has
    regions:
      - material: cloth            # a config/materials.yaml name
        polygon: [[0.4, -0.3], [0.8, -0.3], [0.8, 0.0], [0.4, 0.0]]   # [m], x y, 3 or more vertices

A correction that cannot be meant (an unknown material, fewer than 3 distinct vertices, a polygon
with no area or whose edges cross, another frame) is refused with one line, and nothing changes.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import yaml

from friction_walk.cloud import FrictionCloud
from friction_walk.errors import FrictionWalkError
from friction_walk.materials import MaterialTable, load_materials

#: the frame corrections and the map are in
MAP_FRAME = "map"


class CorrectionError(FrictionWalkError):
    """A correction that is refused (the message says why, in one line)."""


@dataclass(frozen=True)
class RegionCorrection:
    material: str
    polygon: np.ndarray  # (V, 2) [m] vertices in the map frame, in order

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """(N,) whether each (N, 2) point lies inside (even-odd rule; vectorized over the points)."""
        return polygon_contains(self.polygon, xy)


def polygon_contains(polygon: np.ndarray, xy: np.ndarray) -> np.ndarray:
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    x, y = xy[:, 0], xy[:, 1]
    inside = np.zeros(len(xy), bool)
    p = np.asarray(polygon, np.float64)
    for (x0, y0), (x1, y1) in zip(p, np.roll(p, -1, axis=0)):
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            at = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < at)
    return inside


def _segments_cross(a, b, c, d) -> bool:
    """Whether segments ab and cd share a point (touching counts)."""
    def orient(p, q, r):
        v = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
        return 0 if abs(v) < 1e-12 else (1 if v > 0 else -1)

    def on(p, q, r):  # r on segment pq, given collinear
        return min(p[0], q[0]) - 1e-12 <= r[0] <= max(p[0], q[0]) + 1e-12 and \
            min(p[1], q[1]) - 1e-12 <= r[1] <= max(p[1], q[1]) + 1e-12

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    if o1 != o2 and o3 != o4 and 0 not in (o1, o2, o3, o4):
        return True
    return (o1 == 0 and on(a, b, c)) or (o2 == 0 and on(a, b, d)) or (o3 == 0 and on(c, d, a)) or \
        (o4 == 0 and on(c, d, b))


def make_correction(material: str, polygon, frame: str = MAP_FRAME,
                    materials: MaterialTable | None = None) -> RegionCorrection:
    """A checked correction (CorrectionError with one line otherwise)."""
    materials = materials or load_materials()
    if frame != MAP_FRAME:
        raise CorrectionError(f"the correction is in frame {frame!r}; corrections are in {MAP_FRAME!r}, the map's frame")
    if material not in materials.names:
        raise CorrectionError(f"unknown material {material!r}; choose one of {', '.join(materials.names)}")
    return RegionCorrection(material, checked_polygon(polygon))


def checked_polygon(polygon) -> np.ndarray:
    """(V, 2) vertices of a polygon that can be meant: 3 or more distinct finite vertices in order
    around it, edges that do not cross, an area (CorrectionError with one line otherwise); a
    closing vertex equal to the first is dropped."""
    try:
        p = np.asarray(polygon, dtype=np.float64)
    except (TypeError, ValueError):
        raise CorrectionError(f"the polygon must be a list of [x, y] vertices, got {polygon!r}") from None
    if p.ndim != 2 or p.shape[1] != 2 or not np.isfinite(p).all():
        raise CorrectionError(f"the polygon must be a list of finite [x, y] vertices, got shape {p.shape}")
    if len(p) > 1 and np.allclose(p[0], p[-1]):
        p = p[:-1]  # closed explicitly
    if len(np.unique(np.round(p, 9), axis=0)) < 3:
        raise CorrectionError(f"the polygon needs 3 or more distinct vertices, got {len(p)}")
    n = len(p)
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # neighbouring edges share a vertex
            if _segments_cross(p[i], p[(i + 1) % n], p[j], p[(j + 1) % n]):
                raise CorrectionError(f"the polygon intersects itself (edge {i} crosses edge {j}); give its vertices "
                                      f"in order around it")
    area = 0.5 * abs(float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])))
    if area < 1e-6:
        raise CorrectionError(f"the polygon has no area ({area:.2g} m²)")
    return p


def overlaps(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether polygons ``a`` and ``b`` share a point (a vertex inside the other, or edges crossing)."""
    if polygon_contains(a, b).any() or polygon_contains(b, a).any():
        return True
    return any(_segments_cross(a[i], a[(i + 1) % len(a)], b[j], b[(j + 1) % len(b)])
               for i in range(len(a)) for j in range(len(b)))


def clear_corrections(corrections: list[RegionCorrection], polygon: np.ndarray | None) -> list[RegionCorrection]:
    """The corrections left after clearing those overlapping ``polygon`` (all of them with None)."""
    if polygon is None:
        return []
    return [c for c in corrections if not overlaps(c.polygon, np.asarray(polygon, np.float64))]


def parse_corrections(data, materials: MaterialTable | None = None, source: str = "corrections") -> list[RegionCorrection]:
    """The regions of a corrections document (the module docstring)."""
    if not isinstance(data, dict) or not isinstance(data.get("regions"), list):
        raise CorrectionError(f"{source}: expected a mapping with a list 'regions' of {{material, polygon}}")
    frame = data.get("frame", MAP_FRAME)
    out = []
    for i, region in enumerate(data["regions"]):
        if not isinstance(region, dict) or set(region) != {"material", "polygon"}:
            raise CorrectionError(f"{source}: region {i} must have exactly 'material' and 'polygon'")
        try:
            out.append(make_correction(str(region["material"]), region["polygon"], str(frame), materials))
        except CorrectionError as exc:
            raise CorrectionError(f"{source}: region {i}: {exc}") from None
    return out


def load_corrections(path: Path | str, materials: MaterialTable | None = None) -> list[RegionCorrection]:
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise CorrectionError(f"cannot read corrections {path}: {' '.join(str(exc).split())}") from None
    return parse_corrections(data, materials, str(path))


def apply_corrections(cloud: FrictionCloud, corrections: list[RegionCorrection], eta: float,
                      materials: MaterialTable | None = None) -> FrictionCloud:
    """``cloud`` with every point inside a correction's polygon of that material for sure (later
    corrections win where they overlap): its class probabilities one-hot, its label, and the
    material's friction mean and (1-η)-quantile."""
    from friction_walk.perception.friction import FrictionMixture, pixel_friction

    if not corrections:
        return cloud
    materials = materials or load_materials()
    xy = cloud.xyz[..., :2].reshape(-1, 2).astype(np.float64)
    material = cloud.material.reshape(-1).copy()
    mean = cloud.friction_mean.reshape(-1).copy()
    quantile = cloud.friction_quantile.reshape(-1).copy()
    probs = None if cloud.probabilities is None else cloud.probabilities.reshape(len(xy), -1).copy()
    eye = np.eye(len(materials))
    fr = pixel_friction(eye, eta, FrictionMixture.from_materials(materials))
    finite = np.isfinite(xy).all(axis=1)
    for c in corrections:
        k = materials.names.index(c.material)
        inside = finite & c.contains(np.where(finite[:, None], xy, 0.0))
        material[inside] = k
        mean[inside], quantile[inside] = fr.mean[k], fr.quantile[k]
        if probs is not None:
            probs[inside] = eye[k].astype(probs.dtype)
    shape = cloud.material.shape
    return replace(cloud, material=material.reshape(shape), friction_mean=mean.reshape(shape),
                   friction_quantile=quantile.reshape(shape),
                   probabilities=None if probs is None else probs.reshape(cloud.probabilities.shape))
