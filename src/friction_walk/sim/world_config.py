"""Typed settings of the simulated world, from config/world.yaml."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from friction_walk.config import ConfigError, load_yaml
from friction_walk.paths import CONFIG_DIR
from friction_walk.sim.camera import CameraModel


@dataclass(frozen=True)
class ExecutionConfig:
    contact_normal_force: float = 20.0  # [N]
    fall_pelvis_height: float = 0.45  # [m]
    fall_tilt: float = 0.8  # [rad]
    sample_rate: float = 200.0  # [Hz]


@dataclass(frozen=True)
class WorldConfig:
    floor_thickness: float = 0.05  # [m]
    background_friction: float = 0.5
    px_per_m: float = 256.0
    texture_seed: int = 0
    camera: CameraModel = CameraModel()
    light_direction: tuple[float, float, float] = (0.6, 0.4, 1.0)
    shadow: bool = True
    execution: ExecutionConfig = ExecutionConfig()
    head_scan: tuple[float, ...] = (1.45, 1.0)  # [rad] neck pitches of the perception views


def load_world_config(path: Path = CONFIG_DIR / "world.yaml") -> WorldConfig:
    d = load_yaml(path)
    try:
        cam = d["camera"]
        return WorldConfig(
            floor_thickness=float(d["floor"]["thickness"]),
            background_friction=float(d["floor"]["background_friction"]),
            px_per_m=float(d["textures"]["px_per_m"]),
            texture_seed=int(d["textures"]["seed"]),
            camera=CameraModel.from_fov(int(cam["width"]), int(cam["height"]), float(cam["hfov_deg"]),
                                        near=float(cam["near"]), far=float(cam["far"])),
            light_direction=tuple(float(v) for v in d["lighting"]["direction"]),
            shadow=bool(d["lighting"]["shadow"]),
            execution=ExecutionConfig(**{k: float(v) for k, v in d["execution"].items()}),
            head_scan=tuple(float(v) for v in d.get("head_scan", (1.45, 1.0))),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{path}: bad world configuration ({exc!r})") from exc
