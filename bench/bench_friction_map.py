"""Benchmark of the friction map (planning/friction_map.py): the time to fuse a standing head scan,
and what fusion does to the ground the planner may use.

1. **Fusion time.** ``--clouds`` clouds (default 20: a standing head scan and more) of ``--size``
   (default 512x272, bringup.launch's camera) with 14 class probabilities per pixel: the robot's
   own head scan of lab_cloth (config/world.yaml ``head_scan``: at the feet, then ahead), the two
   views alternating with a little jitter, as the node receives them while the robot stands: the time
   of the ``add`` calls and of ``cloud()``, policy ``fuse`` (with and without the change rule, ``change_views`` 2) against the old ``nearest``. Medians of
   ``--repeats`` runs.
2. **The planner's ground** (skip with ``--no-scenes``): the shipped model on held-out head scans
   (perception/calibration.py ``fused_map_calibration``): the share of traversable ground with
   Q = 0 (the planner may not step there) and the share with Q <= the true friction (calibration,
   ≥ η wanted), before fusion (every view's points; every view's voxels), with the nearest view
   winning a voxel, and fused; also on the voxels both views saw.

Usage: python bench/bench_friction_map.py [--clouds 20] [--size 512x272] [--repeats 7] [--no-scenes]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from friction_walk.benchmarking import machine_info
from friction_walk.cloud import FrictionCloud
from friction_walk.materials import load_materials
from friction_walk.perception.commands import parse_size
from friction_walk.planning.friction_map import FrictionMap, FrictionMapParams


def _rotation(rng: np.random.Generator, sigma: float) -> np.ndarray:
    """A small random rotation (Rodrigues, axis-angle ~ N(0, sigma²) per axis)."""
    v = rng.normal(0.0, sigma, 3)
    a = np.linalg.norm(v)
    kx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]) / max(a, 1e-12)
    return np.eye(3) + np.sin(a) * kx + (1 - np.cos(a)) * kx @ kx


def head_scan_clouds(n: int, size: tuple[int, int], rng: np.random.Generator
                     ) -> list[tuple[FrictionCloud, np.ndarray]]:
    """``n`` map-frame clouds of the lab_cloth head scan at ``size`` (the robot's own views, its body
    filtered out), the views alternating, each camera pose jittered by ~0.3° (a standing robot's
    sway) and each pixel given softmax class probabilities of the true material plus noise, as a
    network's."""
    from friction_walk.paths import SCENARIO_DIR
    from friction_walk.perception.cloud_builder import organized_cloud
    from friction_walk.perception.self_filter import SelfFilter
    from friction_walk.scenario import load_scenario
    from friction_walk.sim.world import SimWorld

    k = len(load_materials())
    world = SimWorld.build(load_scenario(SCENARIO_DIR / "lab_cloth.yaml"))
    try:
        views = world.head_scan(world.config.camera.scaled(*size))
        labels = [np.where(world.label_image(f.segmentation) == 255, 13, world.label_image(f.segmentation))
                  for _, _, f in views]
        self_filter = SelfFilter(world.robot)
        out = []
        for i in range(n):
            _, q, frame = views[i % len(views)]
            lab = labels[i % len(views)]
            logits = rng.normal(0.0, 1.5, (*lab.shape, k)).astype(np.float32)
            np.put_along_axis(logits, lab[..., None].astype(np.int64), 5.0, axis=-1)
            e = np.exp(logits - logits.max(-1, keepdims=True))
            p = (e / e.sum(-1, keepdims=True)).astype(np.float32)
            zero = np.zeros(lab.shape, np.float32)
            cam = organized_cloud(frame.depth, frame.camera, frame.rgb, lab, zero, zero, "camera", 0.5 * i, p)
            pose = frame.pose.copy()
            pose[:3, :3] = _rotation(rng, np.radians(0.3)) @ pose[:3, :3]
            out.append((self_filter.apply(cam.transformed(pose, "map"), q), pose[:3, 3].copy()))
        return out
    finally:
        world.close()


def bench_fusion(args) -> None:
    rng = np.random.default_rng(0)
    clouds = head_scan_clouds(args.clouds, args.size, rng)
    print(f"fusion: {args.clouds} clouds of {args.size[0]}x{args.size[1]} (lab_cloth head scan) with "
          f"{clouds[0][0].probabilities.shape[-1]} class probabilities per point, 1 cm voxels, median of {args.repeats}")
    print(f"{'policy':8s} {'add x N ms':>11s} {'cloud() ms':>11s} {'total ms':>9s} {'voxels':>8s} {'per cloud':>10s}")
    for name, policy, change_views in (("fuse", "fuse", 0), ("fuse+chg", "fuse", 2), ("nearest", "nearest", 0)):
        adds, fuses, n = [], [], 0
        for r in range(args.repeats + 1):
            m = FrictionMap(FrictionMapParams(voxel_size=0.01, policy=policy, change_views=change_views))
            t0 = time.perf_counter()
            for c, o in clouds:
                m.add(c, o)
            t1 = time.perf_counter()
            n = len(m.cloud().xyz)
            t2 = time.perf_counter()
            if r:  # the first run compiles numba's quantile kernel (or loads its cache)
                adds.append(t1 - t0)
                fuses.append(t2 - t1)
        a, f = statistics.median(adds), statistics.median(fuses)
        print(f"{name:8s} {1e3 * a:11.0f} {1e3 * f:11.0f} {1e3 * (a + f):9.0f} {n:8d} "
              f"{int(np.mean(m.cells_per_cloud)):10d}")


def bench_scenes(args) -> None:
    from friction_walk.perception.calibration import fused_calibration_table, fused_map_calibration
    from friction_walk.perception.pipeline import FrictionPerception, PerceptionParams
    from friction_walk.paths import DEFAULT_MODEL

    perception = FrictionPerception(DEFAULT_MODEL, PerceptionParams(input_size=args.input_size or (0, 0)))
    t0 = time.perf_counter()
    result = fused_map_calibration(camera_size=args.scene_size, perception=perception)
    print(f"\nheld-out head scans through the shipped model ({time.perf_counter() - t0:.0f} s)")
    print(fused_calibration_table(result))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--clouds", type=int, default=20)
    parser.add_argument("--size", type=parse_size, default=(512, 272))
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--scene-size", type=parse_size, default=(512, 272),
                        help="head camera size of the scene scans (default 512x272)")
    parser.add_argument("--input-size", type=parse_size, default=None,
                        help="SegNet input size of the scene scans (default: the model's)")
    parser.add_argument("--no-scenes", action="store_true", help="only the fusion time")
    args = parser.parse_args()
    print(f"machine: {machine_info()}, load average {os.getloadavg()[0]:.2f}")
    bench_fusion(args)
    if not args.no_scenes:
        bench_scenes(args)


if __name__ == "__main__":
    main()
