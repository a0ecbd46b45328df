"""Robot dimensions other stages need without loading the whole model (from the dimensions YAML)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from friction_walk.config import load_yaml
from friction_walk.paths import URDF_DIMENSIONS


@lru_cache(maxsize=1)
def sole_size() -> tuple[float, float]:
    """Length (x) and width (y) [m] of the robot's rectangular sole."""
    length, width, _ = load_yaml(URDF_DIMENSIONS)["leg"]["sole"]
    return float(length), float(width)


def rectangle_torsion_lever(length: float, width: float) -> float:
    """Mean distance [m] of a rectangle's points from its centre.

    A flat sole pressed evenly on the ground resists spinning about its normal with at most
    μ · f_n · this lever (uniform pressure, Coulomb friction at every point): the torsional axis of
    the sole's ellipsoidal limit surface. Midpoint rule on a 400 × 400 grid (error < 1e-5 relative)."""
    n = 400
    x = (np.arange(n) + 0.5) / n - 0.5
    gx, gy = np.meshgrid(x * length, x * width)
    return float(np.hypot(gx, gy).mean())


#: how a sole presses on the ground, for the moment it can hold against spinning (its torsional lever)
SOLE_PRESSURES = ("corners", "uniform")


@lru_cache(maxsize=2)
def sole_torsion_lever(pressure: str = "corners") -> float:
    """The torsional lever [m] of the robot's sole: ``corners``, its four corners carry the weight (the
    half diagonal: a rigid box on rigid ground, as PyBullet holds the simulated foot, four contact
    points); ``uniform``, an even pressure over the sole (``rectangle_torsion_lever``: a compliant
    sole on firm ground, about half the corners' lever)."""
    length, width = sole_size()
    if pressure == "corners":
        return float(np.hypot(length, width) / 2)
    if pressure == "uniform":
        return rectangle_torsion_lever(length, width)
    raise ValueError(f"unknown sole pressure {pressure!r}; choose one of {', '.join(SOLE_PRESSURES)}")
