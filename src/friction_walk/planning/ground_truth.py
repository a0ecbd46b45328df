"""The friction cloud a perfect perception would give: the scenario's floor and obstacles sampled
as points, each floor point labelled with its true material (probability 1: one-hot class
probabilities) and the friction mean and quantile of that material's p.d.f.
(``--perception ground-truth``).

Obstacle surfaces carry no material (friction 0, all-zero probabilities: unknown): they are never
stood on, only avoided.
"""

from __future__ import annotations

import numpy as np

from friction_walk.cloud import FrictionCloud
from friction_walk.materials import NO_LABEL, MaterialTable, load_materials
from friction_walk.perception.friction import DEFAULT_ETA, FrictionMixture, pixel_friction
from friction_walk.scenario import Obstacle, Scenario


def _box_surface_points(ob: Obstacle, spacing: float) -> np.ndarray:
    """Points on the top and the four sides of an obstacle box, in the world."""
    sx, sy, sz = ob.size
    pts = []
    gx = np.arange(-sx / 2, sx / 2 + 1e-9, spacing)
    gy = np.arange(-sy / 2, sy / 2 + 1e-9, spacing)
    gz = np.arange(-sz / 2, sz / 2 + 1e-9, spacing)
    xx, yy = np.meshgrid(gx, gy)
    pts.append(np.stack([xx.ravel(), yy.ravel(), np.full(xx.size, sz / 2)], axis=1))
    for x in (-sx / 2, sx / 2):
        yy, zz = np.meshgrid(gy, gz)
        pts.append(np.stack([np.full(yy.size, x), yy.ravel(), zz.ravel()], axis=1))
    for y in (-sy / 2, sy / 2):
        xx, zz = np.meshgrid(gx, gz)
        pts.append(np.stack([xx.ravel(), np.full(xx.size, y), zz.ravel()], axis=1))
    local = np.concatenate(pts)
    c, s = np.cos(ob.yaw), np.sin(ob.yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return local @ rot.T + np.asarray(ob.center)


def ground_truth_cloud(scenario: Scenario, spacing: float = 0.01, eta: float = DEFAULT_ETA,
                       materials: MaterialTable | None = None) -> FrictionCloud:
    """An unorganized friction cloud of the scenario in the ``map`` frame, points ``spacing`` [m] apart."""
    materials = materials or load_materials()
    xmin, xmax, ymin, ymax = scenario.bounds
    xs = np.arange(xmin + spacing / 2, xmax, spacing)
    ys = np.arange(ymin + spacing / 2, ymax, spacing)
    xx, yy = np.meshgrid(xs, ys)
    mat = scenario.material_at(xx.ravel(), yy.ravel(), materials)
    on_floor = mat >= 0
    floor = np.stack([xx.ravel()[on_floor], yy.ravel()[on_floor], np.zeros(on_floor.sum())], axis=1)
    ids = mat[on_floor]
    probs = np.zeros((len(ids), len(materials)), np.float64)
    probs[np.arange(len(ids)), ids] = 1.0
    fr = pixel_friction(probs, eta, FrictionMixture.from_materials(materials))
    parts = [(floor, ids, fr.mean, fr.quantile, probs)]
    for ob in scenario.obstacles:
        p = _box_surface_points(ob, spacing)
        p = p[p[:, 2] > 0.0]
        parts.append((p, np.full(len(p), NO_LABEL), np.zeros(len(p)), np.zeros(len(p)),
                      np.zeros((len(p), len(materials)))))
    xyz = np.concatenate([p[0] for p in parts]).astype(np.float32)
    material = np.concatenate([p[1] for p in parts]).astype(np.uint8)
    colors = materials.colors
    rgb = np.where(material[:, None] == NO_LABEL, 128, colors[np.minimum(material, len(materials) - 1)]).astype(np.uint8)
    return FrictionCloud(xyz, rgb, material, np.concatenate([p[2] for p in parts]).astype(np.float32),
                         np.concatenate([p[3] for p in parts]).astype(np.float32), frame_id="map",
                         probabilities=np.concatenate([p[4] for p in parts]).astype(np.float32))


def label_friction_tables(eta: float = DEFAULT_ETA,
                          materials: MaterialTable | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(mean, quantile): float32 look-up tables over the 256 label ids of a perfect segmentation
    (probability 1 on the true class); ``NO_LABEL`` and other non-material ids get 0. Computed once
    per η by callers that convert many label images (the ground-truth perception node)."""
    materials = materials or load_materials()
    n = len(materials)
    fr = pixel_friction(np.eye(n, dtype=np.float64), eta, FrictionMixture.from_materials(materials))
    mean = np.zeros(256, np.float32)
    quantile = np.zeros(256, np.float32)
    mean[:n], quantile[:n] = fr.mean, fr.quantile
    return mean, quantile


def label_friction(labels: np.ndarray, eta: float = DEFAULT_ETA,
                   materials: MaterialTable | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Friction mean and quantile (float32, ``labels``' shape) of a ground-truth material-id image
    (a perfect segmentation: probability 1 on the true class). ``NO_LABEL`` (the robot, the plain
    ground around the patches, an obstacle) gets friction 0, as the obstacles of
    ``ground_truth_cloud``: never stood on."""
    mean, quantile = label_friction_tables(eta, materials)
    ids = np.asarray(labels, dtype=np.uint8)
    return mean[ids], quantile[ids]
