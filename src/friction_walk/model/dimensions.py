"""Robot dimensions other stages need without loading the whole model (from the dimensions YAML)."""

from __future__ import annotations

from functools import lru_cache

from friction_walk.config import load_yaml
from friction_walk.paths import URDF_DIMENSIONS


@lru_cache(maxsize=1)
def sole_size() -> tuple[float, float]:
    """Length (x) and width (y) [m] of the robot's rectangular sole."""
    length, width, _ = load_yaml(URDF_DIMENSIONS)["leg"]["sole"]
    return float(length), float(width)
