"""Benchmark of the generic ARA* (friction_walk.planning.ara_star) on an 8-connected grid.

Prints expansions per second, the time to the first solution and to the optimal one (medians over
repeated runs), and the machine, on two grids: random obstacles only (the inflated heuristic finds
a first plan almost without detours) and the same with walls whose gaps alternate sides (a maze:
the heuristic misleads, every search must explore most of the grid). The successor function is a
few lines of Python, as a stance graph's would be at its simplest; the figures include its cost.

Usage: python bench/bench_ara_star.py [--size 400] [--repeats 5] [--epsilon 3] [--step 0.5]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys

import numpy as np

from friction_walk.benchmarking import machine_info
from friction_walk.planning.ara_star import AraStarParams, ara_star

SQRT2 = math.sqrt(2.0)


def make_grid(size: int, density: float, walls: int, seed: int) -> np.ndarray:
    """Free cells (True) of a size×size grid with random obstacles and ``walls`` walls across it,
    each with one gap on alternating sides; padded by a border of obstacles so moves need no
    bounds check."""
    rng = np.random.default_rng(seed)
    free = rng.random((size, size)) >= density
    for k in range(1, walls + 1):
        col = k * size // (walls + 1)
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=400, help="grid side [cells] (default 400)")
    ap.add_argument("--density", type=float, default=0.25, help="obstacle fraction (default 0.25)")
    ap.add_argument("--repeats", type=int, default=5, help="runs per figure (default 5)")
    ap.add_argument("--epsilon", type=float, default=3.0, help="initial inflation ε0 (default 3)")
    ap.add_argument("--step", type=float, default=0.5, help="decrement Δε (default 0.5)")
    args = ap.parse_args(argv)

    print(f"ARA* benchmark: {args.size}x{args.size} 8-connected grids, {args.density:.0%} random obstacles, "
          f"corner to corner; medians of {args.repeats} runs")
    print(f"machine: {machine_info()}")
    status = 0
    for name, walls in (("open", 0), ("3 walls with gaps", 3)):
        print(f"\n{name} grid:")
        status |= bench_map(make_grid(args.size, args.density, walls, seed=2016), args)
    return status


def bench_map(free: np.ndarray, args) -> int:
    problem = grid_problem(free)
    rows = []
    for label, params in (("A* (ε = 1)", AraStarParams(initial_epsilon=1.0)),
                          (f"ARA* (ε0 = {args.epsilon:g}, Δε = {args.step:g})",
                           AraStarParams(initial_epsilon=args.epsilon, epsilon_step=args.step))):
        runs = [ara_star(*problem, params=params) for _ in range(args.repeats)]
        res = runs[-1]
        if not res.optimal:
            print(f"  {label}: no optimal plan ({res.reason})")
            return 1
        first = statistics.median(r.iterations[0].time for r in runs)
        total = statistics.median(r.time for r in runs)
        rate = statistics.median(r.expansions / r.time for r in runs)
        rows.append((label, res, first, total, rate))

    optimal_cost = rows[0][1].cost
    for label, res, first, total, rate in rows:
        it0 = res.iterations[0]
        print(f"  {label}:")
        print(f"    expansions/s      {rate:12,.0f}   ({res.expansions:,} expansions in all)")
        print(f"    first solution    {first * 1e3:9.1f} ms   cost {it0.cost:.1f} ({it0.cost / optimal_cost:.3f}× optimal, "
              f"bound {it0.bound:.3g}, {it0.expansions:,} expansions)")
        print(f"    optimal solution  {total * 1e3:9.1f} ms   cost {res.cost:.1f}, after {len(res.iterations)} solutions")
    if abs(rows[1][1].cost - optimal_cost) > 1e-9 * optimal_cost:
        print("  ARA* and A* disagree on the optimal cost")
        return 1
    budget = 0.02  # [s] how close to its time budget a search stops (it checks the clock every expansion)
    stops = [ara_star(*problem, params=AraStarParams(initial_epsilon=1.0, time_budget=budget)).time
             for _ in range(args.repeats)]
    print(f"  time budget {budget * 1e3:.0f} ms: stopped after {statistics.median(stops) * 1e3:.1f} ms (median)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
