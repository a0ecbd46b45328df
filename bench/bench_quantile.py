"""Benchmark of the friction image: mean + exact (1-η)-quantile of a 640x480x14 probability image
(validation included), as perception computes it per frame. Target: <= 50 ms (DESIGN.md section 7).

Three inputs: 'network-like' (softmax of random logits: many pixels decided by the point masses at
zero), 'all normals' (the worst case: every pixel needs the root search), and 'confident floor'
(one class at ~0.97 per pixel, as on a lab floor). Medians of repeated runs.

Usage: python bench/bench_quantile.py [--repeats 21] [--width 640] [--height 480] [--threads N]
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

from friction_walk.benchmarking import machine_info, median_seconds
from friction_walk.perception.friction import DEFAULT_ETA, FrictionMixture, _as_rows, _quantile_rows, pixel_friction


def _softmax(logits: np.ndarray) -> np.ndarray:
    e = np.exp(logits - logits.max(-1, keepdims=True))
    return (e / e.sum(-1, keepdims=True)).astype(np.float32)


def inputs(h: int, w: int, mix: FrictionMixture, rng: np.random.Generator) -> dict[str, np.ndarray]:
    k = mix.n_classes
    atoms = mix.stds == 0
    network = rng.normal(size=(h, w, k)) * 3.0
    normals = network.copy()
    normals[..., atoms] -= 6.0  # point masses far below 1-η: the search runs everywhere
    floor = rng.normal(size=(h, w, k))
    floor[np.arange(h)[:, None], np.arange(w)[None, :], rng.choice(np.flatnonzero(~atoms), (h, w))] += 7.0
    return {"network-like": _softmax(network), "all normals": _softmax(normals), "confident floor": _softmax(floor)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=21)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--threads", type=int, default=numba.config.NUMBA_NUM_THREADS)
    args = parser.parse_args()
    numba.set_num_threads(args.threads)
    mix = FrictionMixture.from_materials()
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    pixel_friction(np.full((2, mix.n_classes), 1.0 / mix.n_classes, np.float32))
    first = time.perf_counter() - t0
    print(f"machine: {machine_info()}")
    print(f"numba threads: {numba.get_num_threads()} (layer {numba.threading_layer()}), "
          f"load average {os.getloadavg()[0]:.2f}, first call (compile or cache load) {first:.2f} s")
    print(f"quantile image {args.width}x{args.height}x{mix.n_classes}, eta = {DEFAULT_ETA}, float32, "
          f"median of {args.repeats}; target <= 50 ms")
    print(f"{'input':16s} {'total ms':>9s} {'validate ms':>12s} {'Q = 0':>7s} {'polished':>9s}")
    for name, probs in inputs(args.height, args.width, mix, rng).items():
        total = median_seconds(lambda: pixel_friction(probs), args.repeats)
        check = median_seconds(lambda: _as_rows(probs, mix.n_classes, 1e-3), args.repeats)
        q, _, polished = _quantile_rows(probs.reshape(-1, mix.n_classes), DEFAULT_ETA, mix)
        print(f"{name:16s} {total * 1e3:9.1f} {check * 1e3:12.1f} {np.mean(q == 0):7.1%} {np.mean(polished):9.2%}")


if __name__ == "__main__":
    main()
