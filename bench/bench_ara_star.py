"""Benchmark of the generic ARA* (friction_walk.planning.ara_star) on an 8-connected grid.

Prints expansions per second, the time to the first solution and to the optimal one (medians over
repeated runs), and the machine. The grid has random obstacles and a few long walls with gaps, so
the inflated first search and the optimal one differ. The successor function is a few lines of
Python, as a stance graph's would be at its simplest; the figures therefore include its cost.

Usage: python bench/bench_ara_star.py [--size 400] [--repeats 5] [--epsilon 3] [--step 0.5]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import time

import numpy as np

from friction_walk.planning.ara_star import AraStarParams, ara_star

SQRT2 = math.sqrt(2.0)


def make_grid(size: int, density: float, seed: int) -> np.ndarray:
    """Free cells (True) of a size×size grid padded by a wall of width 1, so moves need no bounds check."""
    rng = np.random.default_rng(seed)
    free = rng.random((size, size)) >= density
    for k in range(1, 4):  # walls across the grid, each with one gap, alternating sides
        col = k * size // 4
        free[:, col] = False
        gap = size // 10 if k % 2 else size - size // 10
        free[gap - 2:gap + 2, col] = True
    free[:3, :3] = True
    free[-3:, -3:] = True
    padded = np.zeros((size + 2, size + 2), bool)
    padded[1:-1, 1:-1] = free
    return padded


def grid_problem(free: np.ndarray):
    """States are flat indices into the padded grid; costs 1 and √2; octile-distance heuristic."""
    width = free.shape[1]
    flat = free.ravel().tolist()
    moves = [(-1, 1.0), (1, 1.0), (-width, 1.0), (width, 1.0),
             (-width - 1, SQRT2), (-width + 1, SQRT2), (width - 1, SQRT2), (width + 1, SQRT2)]
    start = 1 * width + 1
    goal = (free.shape[0] - 2) * width + (width - 2)
    gy, gx = divmod(goal, width)
    diag = SQRT2 - 2.0

    def successors(s: int):
        return [(s + d, c) for d, c in moves if flat[s + d]]

    def heuristic(s: int) -> float:
        y, x = divmod(s, width)
        dx, dy = abs(x - gx), abs(y - gy)
        return dx + dy + diag * min(dx, dy)

    return start, successors, heuristic, goal.__eq__


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()} ({platform.system()})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=400, help="grid side [cells] (default 400)")
    ap.add_argument("--density", type=float, default=0.25, help="obstacle fraction (default 0.25)")
    ap.add_argument("--repeats", type=int, default=5, help="runs per figure (default 5)")
    ap.add_argument("--epsilon", type=float, default=3.0, help="initial inflation ε0 (default 3)")
    ap.add_argument("--step", type=float, default=0.5, help="decrement Δε (default 0.5)")
    args = ap.parse_args(argv)

    free = make_grid(args.size, args.density, seed=2016)
    problem = grid_problem(free)
    print(f"ARA* benchmark: {args.size}x{args.size} 8-connected grid, {1 - free[1:-1, 1:-1].mean():.0%} "
          f"blocked, corner to corner; {args.repeats} runs each, medians")
    print(f"machine: {machine()}")

    rows = []
    for label, params in (("A* (ε = 1)", AraStarParams(initial_epsilon=1.0)),
                          (f"ARA* (ε0 = {args.epsilon:g}, Δε = {args.step:g})",
                           AraStarParams(initial_epsilon=args.epsilon, epsilon_step=args.step))):
        runs = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            res = ara_star(*problem, params=params)
            runs.append((time.perf_counter() - t, res))
        res = runs[-1][1]
        if not res.optimal:
            print(f"{label}: no optimal plan ({res.reason})")
            return 1
        total = statistics.median(t for t, _ in runs)
        first = statistics.median(r.iterations[0].time for _, r in runs)
        rate = statistics.median(r.expansions / r.time for _, r in runs)
        rows.append((label, res, first, total, rate))

    optimal_cost = rows[0][1].cost
    for label, res, first, total, rate in rows:
        it0 = res.iterations[0]
        print(f"{label}:")
        print(f"  expansions/s        {rate:12,.0f}   ({res.expansions:,} expansions in all)")
        print(f"  first solution      {first * 1e3:9.1f} ms   cost {it0.cost:.2f} "
              f"({it0.cost / optimal_cost:.3f}× optimal, bound {it0.bound:.3g}, {it0.expansions:,} expansions)")
        print(f"  optimal solution    {total * 1e3:9.1f} ms   cost {res.cost:.2f}, {len(res.iterations)} solutions")
    if abs(rows[1][1].cost - optimal_cost) > 1e-6 * optimal_cost:
        print("ARA* and A* disagree on the optimal cost")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
