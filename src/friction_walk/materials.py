"""The material classes and their friction distributions (paper Table 1), from config/materials.yaml.

Ids are indices in the file's order; every image, cloud and dataset uses them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from friction_walk.config import ConfigError, load_yaml
from friction_walk.paths import CONFIG_DIR

MATERIALS_FILE = CONFIG_DIR / "materials.yaml"
#: Label value meaning "no material" in label images (DESIGN.md section 6).
NO_LABEL = 255


@dataclass(frozen=True)
class Material:
    id: int
    name: str
    friction_mean: float  # μ_i, dimensionless
    friction_std: float  # σ_i; 0 = point mass at μ_i
    physics_friction: float  # lateral friction of a simulated patch when a scenario names none
    merges: tuple[str, ...]  # raw dataset labels folded into this class
    color: tuple[int, int, int]  # display colour, RGB 0-255

    @property
    def traversable(self) -> bool:
        """False for the point masses at zero friction (the planner's infinite cost)."""
        return self.friction_mean > 0.0


@dataclass(frozen=True)
class MaterialTable:
    materials: tuple[Material, ...]

    def __len__(self) -> int:
        return len(self.materials)

    def __iter__(self):
        return iter(self.materials)

    def __getitem__(self, key: int | str) -> Material:
        if isinstance(key, str):
            return self.by_name(key)
        return self.materials[key]

    @property
    def names(self) -> list[str]:
        return [m.name for m in self.materials]

    def by_name(self, name: str) -> Material:
        for m in self.materials:
            if m.name == name:
                return m
        msg = f"unknown material {name!r}; known materials: {', '.join(self.names)}"
        raise ConfigError(msg)

    def id_of_raw_label(self, raw: str) -> int:
        """The class id a raw dataset label (e.g. 'tile', 'rug') is merged into."""
        for m in self.materials:
            if raw in m.merges:
                return m.id
        msg = f"raw label {raw!r} maps to no material class"
        raise ConfigError(msg)

    @property
    def means(self) -> np.ndarray:
        return np.array([m.friction_mean for m in self.materials])

    @property
    def stds(self) -> np.ndarray:
        return np.array([m.friction_std for m in self.materials])

    @property
    def colors(self) -> np.ndarray:
        """(n, 3) uint8 display colours, indexable by id."""
        return np.array([m.color for m in self.materials], dtype=np.uint8)


    def with_quantiles(self, quantiles: dict[str, float], eta: float) -> "MaterialTable":
        """This table with each named material's mean moved so that the (1-η)-quantile of its p.d.f.
        is the given value (its spread kept): "what if perception read Q here" (the experiment's
        run on the paper's measured quantiles). A point mass moves to the value itself."""
        from scipy.stats import norm

        unknown = sorted(set(quantiles) - set(self.names))
        if unknown:
            raise ConfigError(f"unknown material {unknown}; known materials: {', '.join(self.names)}")
        z = float(norm.ppf(eta))
        return MaterialTable(tuple(replace(m, friction_mean=float(quantiles[m.name]) + z * m.friction_std)
                                   if m.name in quantiles else m for m in self.materials))


def _parse(path: Path) -> MaterialTable:
    data = load_yaml(path)
    rows = data.get("materials")
    if not isinstance(rows, list) or not rows:
        msg = f"{path}: expected a non-empty list 'materials'"
        raise ConfigError(msg)
    out = []
    for i, row in enumerate(rows):
        try:
            mean, std = float(row["friction"]["mean"]), float(row["friction"]["std"])
            color = tuple(int(c) for c in row["color"])
            mat = Material(id=i, name=str(row["name"]), friction_mean=mean, friction_std=std,
                           physics_friction=float(row.get("physics_friction", mean)),
                           merges=tuple(str(r) for r in row.get("merges", [row["name"]])), color=color)
        except (KeyError, TypeError, ValueError) as exc:
            msg = f"{path}: material #{i} is malformed ({exc!r})"
            raise ConfigError(msg) from exc
        if mean < 0 or std < 0 or mat.physics_friction <= 0 or len(color) != 3:
            msg = f"{path}: material {mat.name}: friction mean/std must be >= 0, physics_friction > 0, color RGB"
            raise ConfigError(msg)
        out.append(mat)
    names = [m.name for m in out]
    if len(set(names)) != len(names):
        msg = f"{path}: duplicate material names"
        raise ConfigError(msg)
    return MaterialTable(tuple(out))


@lru_cache(maxsize=8)
def load_materials(path: Path = MATERIALS_FILE) -> MaterialTable:
    """The material table (cached: the file is read once per path)."""
    return _parse(Path(path))
