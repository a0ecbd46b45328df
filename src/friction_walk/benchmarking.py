"""Helpers for the benchmark scripts in bench/: medians of repeated timings, and the machine."""

from __future__ import annotations

import os
import platform
import statistics
import time
from typing import Callable


#: the vector extensions that decide how fast numpy, numba and torch run here (x86 flag names)
VECTOR_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512_bf16", "amx_bf16", "amx_tile")


def machine_info() -> str:
    """One line naming the machine the figures were measured on: CPU model, its vector extensions
    (machines of this kind differ 3-4x in speed, AVX2-only ones the slowest), cores, Python, OS."""
    cpu = platform.processor() or platform.machine()
    flags: set[str] = set()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name") and cpu == (platform.processor() or platform.machine()):
                    cpu = line.split(":", 1)[1].strip()
                elif line.startswith(("flags", "Features")) and not flags:
                    flags = set(line.split(":", 1)[1].split())
    except OSError:
        pass
    vector = " ".join(f for f in VECTOR_FLAGS if f in flags) or "unknown"
    return (f"{cpu} [{vector}], {os.cpu_count()} CPUs, Python {platform.python_version()}, "
            f"{platform.system()} {platform.release()}")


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
