"""Benchmark of SegNet inference per frame (predict_probabilities: normalization, forward, float32
softmax) at 320x240 and 480x360 (the paper's 360x480 CamVid size) for widths 1.0 / 0.5 / 0.25, in
float32 and in bfloat16 autocast with channels_last, one forward pass (the perception's default
mirror average runs two: bench_pipeline.py measures that). Random weights (speed does not depend on
them). Medians (and the fastest) of repeated runs after warm-up.

Targets (DESIGN.md section 7, with the quantile and cloud on top): >= 10 Hz at 320x240 with the
shipped model, >= 2 Hz at 480x360 with width 1.0 (the paper's rate).

Usage: python bench/bench_segnet.py [--repeats 7] [--widths 1.0 0.5 0.25]
"""

from __future__ import annotations

import argparse
import os

import numpy as np
import torch

from friction_walk.benchmarking import machine_info, timed_runs
from friction_walk.perception.segnet import build_segnet, count_parameters, padded_size, predict_probabilities


def timings(fn, repeats: int, warmup: int = 2) -> tuple[float, float]:
    """(median, min) wall time [s]; the min shows what contention from other processes costs."""
    ts = timed_runs(fn, repeats, warmup)
    return float(np.median(ts)), min(ts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--widths", type=float, nargs="+", default=[1.0, 0.5, 0.25])
    args = parser.parse_args()
    print(f"machine: {machine_info()}")
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, CPU capability "
          f"{torch.backends.cpu.get_cpu_capability()}, load average {os.getloadavg()[0]:.2f}")
    print(f"ms per frame: median of {args.repeats} runs (frames per second) / fastest run")
    print(f"{'width':>5s} {'params':>8s} {'W x H':>8s} {'padded':>8s} {'fp32 ms':>20s} {'bf16 ms':>20s} "
          f"{'bf16 gain':>9s}")
    rng = np.random.default_rng(0)
    for width in args.widths:
        for w, h in ((320, 240), (480, 360)):
            rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
            cells = []
            for bf16 in (False, True):
                model = build_segnet(14, width, seed=0)  # fresh per mode: bf16 converts to channels_last
                one_pass = lambda: predict_probabilities(model, rgb, bf16=bf16, flip_average=False)  # noqa: E731
                cells.append(timings(one_pass, args.repeats))
            ph, pw = padded_size(h, w)
            (fp32, fp32_min), (bf16, bf16_min) = cells
            print(f"{width:5.2f} {count_parameters(model) / 1e6:7.2f}M {w:>4d}x{h:<3d} {pw:>4d}x{ph:<3d} "
                  f"{fp32 * 1e3:6.0f} ({1 / fp32:5.1f}) /{fp32_min * 1e3:5.0f} "
                  f"{bf16 * 1e3:6.0f} ({1 / bf16:5.1f}) /{bf16_min * 1e3:5.0f} {fp32 / bf16:8.1f}x")


if __name__ == "__main__":
    main()
