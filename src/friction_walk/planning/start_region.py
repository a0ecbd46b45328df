"""The ground around the start stance that the robot's own body hides from its camera.

A head camera cannot see under the feet nor the strip just in front of the toes (the chest is in
the way). A walking robot has seen that ground before it stopped there; this module states that
memory as an explicit assumption: where the cloud has no point within ``margin`` of the start
soles, the ground is the soles' plane. What it is made of:

- with class probabilities in the cloud (the sole-mixture rule, DESIGN.md section 4): the mixture
  of the seen floor *nearest* to each hidden point, i.e. the mean class probabilities of the floor
  points within ``radius`` of the seen floor point nearest to it (with their mean friction and the
  quantile of that mean). Materials continue where the camera stops seeing them, as under the
  minimum rule, and one pixel's noise is averaged over its neighbourhood instead of copied; a sole
  over the hidden ground then averages those rows again (its own mixture). A disc around the
  whole sole would not do: a towel 4 cm beyond a toe put 12 % cloth into every hidden point of a
  25 cm disc, and the robot read Q = 0 under its own sole, standing on wood;
- without probabilities (the minimum rule): the material and friction of the nearest point the
  camera did see.

Nothing is added where the cloud already has data.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial import cKDTree

from friction_walk.cloud import FrictionCloud, concatenate
from friction_walk.materials import NO_LABEL, MaterialTable
from friction_walk.perception.friction import DEFAULT_ETA, FrictionMixture, pixel_friction
from friction_walk.scenario import Stance

_FLOOR_BAND = 0.03  # [m] seen points this close to the soles' plane are floor


def fill_start_region(cloud: FrictionCloud, start: Stance, sole: tuple[float, float], margin: float,
                      spacing: float = 0.01, z: float = 0.0, radius: float = 0.10,
                      eta: float = DEFAULT_ETA, materials: MaterialTable | None = None) -> tuple[FrictionCloud, int]:
    """The cloud plus assumed ground points around the start soles; returns (cloud, points added).
    ``radius`` [m]: the neighbourhood of the nearest seen floor whose mixture a hidden point takes
    (clouds with probabilities; ``materials``: their classes' p.d.f.s, default config/materials.yaml)."""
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
    floor = np.abs(flat.xyz[:, 2] - z) < _FLOOR_BAND
    if not floor.any():
        return flat, 0
    floor_idx = np.flatnonzero(floor)
    tree = cKDTree(flat.xyz[floor, :2])
    dist, idx = tree.query(cand, k=1)
    blind = dist > 1.5 * spacing
    if not blind.any():
        return flat, 0
    src = floor_idx[idx[blind]]
    new_xyz = np.column_stack([cand[blind], np.full(blind.sum(), z)]).astype(np.float32)
    assumed = dataclasses.replace(flat.select(src), xyz=new_xyz)
    if flat.probabilities is not None:
        assumed = _nearest_mixture(assumed, flat, floor_idx, tree, idx[blind], radius, eta, materials)
    return concatenate([flat, assumed], flat.frame_id), int(blind.sum())


def _nearest_mixture(assumed: FrictionCloud, seen: FrictionCloud, floor_idx: np.ndarray, tree: cKDTree,
                     nearest: np.ndarray, radius: float, eta: float,
                     materials: MaterialTable | None = None) -> FrictionCloud:
    """``assumed``'s points given the mean class probabilities of the seen floor within ``radius``
    of the seen floor point nearest to each (``nearest``: its index in the floor tree)."""
    k = seen.probabilities.shape[-1]
    rows = seen.probabilities[floor_idx].astype(np.float64)
    rows = rows / np.maximum(rows.sum(axis=1, keepdims=True), 1e-300)  # 0 rows (unknown) stay 0
    edge, which = np.unique(nearest, return_inverse=True)  # the seen points next to the hidden ground
    means = np.zeros((len(edge), k))
    for e, hits in enumerate(tree.query_ball_point(tree.data[edge], radius)):
        means[e] = rows[np.asarray(hits, dtype=np.intp)].mean(axis=0)
    probs = means[which.reshape(-1)]
    known = probs.sum(axis=1) > 0
    mean, quantile = np.zeros(len(probs), np.float32), np.zeros(len(probs), np.float32)
    if known.any():
        p = probs[known]
        fr = pixel_friction(p / p.sum(axis=1, keepdims=True), eta, FrictionMixture.from_materials(materials))
        mean[known], quantile[known] = fr.mean, fr.quantile
    material = np.where(known, probs.argmax(axis=1), NO_LABEL).astype(np.uint8)
    return dataclasses.replace(assumed, material=material, friction_mean=mean, friction_quantile=quantile,
                               probabilities=probs.astype(np.float32))
