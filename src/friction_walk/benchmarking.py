"""Helpers for the benchmark scripts in bench/: medians of repeated timings, and the machine."""

from __future__ import annotations

import os
import platform
import statistics
import time
from typing import Callable


def machine_info() -> str:
    """One line naming the machine the figures were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), cpu)
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} CPUs, Python {platform.python_version()}, {platform.system()} {platform.release()}"


def timed_runs(fn: Callable[[], object], repeats: int = 5, warmup: int = 1) -> list[float]:
    """Wall times [s] of ``repeats`` runs of ``fn()`` after ``warmup`` untimed runs."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def median_seconds(fn: Callable[[], object], repeats: int = 5, warmup: int = 1) -> float:
    """Median wall time [s] of ``fn()`` over ``repeats`` runs after ``warmup`` untimed runs."""
    return statistics.median(timed_runs(fn, repeats, warmup))
