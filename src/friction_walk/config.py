"""Typed access to the YAML files in ``config/`` (safe loading only)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from friction_walk.paths import CONFIG_DIR
from friction_walk.errors import FrictionWalkError


class ConfigError(FrictionWalkError):
    """A configuration file is missing, malformed, or holds a bad value."""


def load_yaml(path: Path) -> dict:
    """A YAML mapping from ``path``; ``ConfigError`` with the file name on any problem."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        msg = f"cannot read {path}: {exc.strerror}"
        raise ConfigError(msg) from exc
    except yaml.YAMLError as exc:
        msg = f"{path} is not valid YAML: {str(exc).splitlines()[0]}"
        raise ConfigError(msg) from exc
    if not isinstance(data, dict):
        msg = f"{path}: expected a mapping at the top level"
        raise ConfigError(msg)
    return data


@dataclass(frozen=True)
class StandingConfig:
    pelvis_height: float = 0.76  # [m]
    feet_y: float = 0.10  # [m]
    joints: dict[str, float] = field(default_factory=dict)  # [rad]


@dataclass(frozen=True)
class SimulationConfig:
    time_step: float = 0.001  # [s]
    solver_iterations: int = 50
    position_gain: float = 0.3
    velocity_gain: float = 1.0
    floor_friction: float = 0.8


@dataclass(frozen=True)
class RobotConfig:
    standing: StandingConfig
    simulation: SimulationConfig


def _section(cls, data: dict, name: str, path: Path):
    raw = data.get(name, {})
    try:
        obj = cls(**raw)
    except TypeError as exc:
        msg = f"{path}: bad keys in '{name}': {exc}"
        raise ConfigError(msg) from exc
    for key in cls.__dataclass_fields__:
        value = getattr(obj, key)
        if isinstance(value, (int, float)) and value <= 0:
            msg = f"{path}: {name}.{key} must be positive, got {value}"
            raise ConfigError(msg)
    return obj


def load_robot_config(path: Path = CONFIG_DIR / "robot.yaml") -> RobotConfig:
    data = load_yaml(path)
    return RobotConfig(
        standing=_section(StandingConfig, data, "standing", path),
        simulation=_section(SimulationConfig, data, "simulation", path),
    )
