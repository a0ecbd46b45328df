"""Typed footstep-planner settings, from config/planner.yaml."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from friction_walk.config import ConfigError, load_yaml
from friction_walk.paths import CONFIG_DIR, PACKAGE_ROOT
from friction_walk.planning.ara_star import AraStarParams
from friction_walk.planning.oracle import PhysicalModelParams, ReachRegion
from friction_walk.planning.oracle_tables import OracleGrid
from friction_walk.planning.terrain import TerrainError, TerrainParams


@dataclass(frozen=True)
class StanceParams:
    yaw_count: int = 16
    reach: ReachRegion = ReachRegion((-0.12, 0.20), (0.18, 0.30), (-0.40, 0.40))
    foot_clearance: float = 0.02  # [m]
    swing_height: float = 0.06  # [m]
    trunk_box: tuple[float, float, float, float] = (0.30, 0.45, 1.20, 0.25)  # length, width, height, bottom [m]
    obstacle_height: float = 0.03  # [m]
    friction_margin: float = 0.015  # [m] friction under a sole is read over the sole grown by this


@dataclass(frozen=True)
class PlannerConfig:
    eta: float = 0.95
    cloud_spacing: float = 0.01  # [m]
    terrain: TerrainParams = TerrainParams()
    stance: StanceParams = StanceParams()
    goal_position_tolerance: float = 0.05  # [m]
    goal_yaw_tolerance: float = 0.18  # [rad]
    search: AraStarParams = AraStarParams(initial_epsilon=2.0, epsilon_step=0.5, time_budget=10.0)
    blind_friction: float = 1.0
    start_radius: float = 0.10  # [m] the seen neighbourhood whose mixture hidden start ground takes
    start_margin: float = 0.2  # [m] unseen ground this close to the start soles is assumed (start_region.py)
    oracle: PhysicalModelParams = PhysicalModelParams()
    oracle_kind: str = "tables"  # ORACLE_KINDS
    oracle_tables: Path = PACKAGE_ROOT / "models" / "oracle_tables.npz"
    oracle_grid: OracleGrid = OracleGrid.from_ranges((-0.20, 0.20, 9), (-0.30, -0.18, 3), (-0.25, 0.25, 3),
                                                     (0.25, 0.3, 0.4, 0.55, 0.8, 1.2, 1.6))  # as config/planner.yaml
    oracle_rcof_margin: float = 1.2  # the tables' f_RCOF is multiplied by this before it is held to Q

    def __post_init__(self) -> None:
        if self.oracle_kind not in ORACLE_KINDS:
            raise ConfigError(f"unknown oracle kind {self.oracle_kind!r}; choose one of {', '.join(ORACLE_KINDS)}")
        if not self.oracle_rcof_margin >= 1.0:
            raise ConfigError(f"oracle.rcof_margin must be >= 1 (a safety factor), got {self.oracle_rcof_margin}")


#: physical: planning/oracle.py's explicit model; tables: planning/oracle_tables.py
ORACLE_KINDS = ("physical", "tables")


def for_segmentation(config: PlannerConfig) -> PlannerConfig:
    """``config`` as planning on a segmentation's map uses it: the zero-friction regions' border
    on (``SEGMENTATION_ZERO_BORDER``, planning/zero_border.py) unless the config sets its own. A
    segmentation blurs a cloth's border; ground truth's labels are sharp, so the file's default is off."""
    from dataclasses import replace

    from friction_walk.planning.zero_border import SEGMENTATION_ZERO_BORDER

    if config.terrain.zero_border > 0.0:
        return config
    return replace(config, terrain=replace(config.terrain, zero_border=SEGMENTATION_ZERO_BORDER))


def package_path(value: str) -> Path:
    """``value`` as a path, relative ones taken from the package root (as config/ files name them)."""
    path = Path(value)
    return path if path.is_absolute() else PACKAGE_ROOT / path


def load_planner_config(path: Path = CONFIG_DIR / "planner.yaml") -> PlannerConfig:
    d = load_yaml(path)
    try:
        t, s, g, a, o = d["terrain"], d["stance"], d["goal"], d["search"], d["oracle"]
        return PlannerConfig(
            eta=float(d["eta"]),
            cloud_spacing=float(t["cloud_spacing"]),
            terrain=TerrainParams(voxel_size=float(t["voxel_size"]), min_support=float(t["min_support"]),
                                  height_tolerance=float(t["height_tolerance"]), support_cell=float(t["support_cell"]),
                                  friction_closing=float(t.get("friction_closing", 0.0)),
                                  sole_friction=str(t.get("sole_friction", "mixture")), eta=float(d["eta"]),
                                  zero_veto=float(t.get("zero_veto", 1.0)),
                                  zero_border=float(t.get("zero_border", 0.0)),
                                  zero_region=float(t.get("zero_region", 0.3)),
                                  zero_speck=float(t.get("zero_speck", 0.06))),
            stance=StanceParams(
                yaw_count=int(s["yaw_count"]),
                reach=ReachRegion(tuple(map(float, s["step_x"])), tuple(map(float, s["step_y"])),
                                  tuple(map(float, s["step_yaw"]))),
                foot_clearance=float(s["foot_clearance"]), swing_height=float(s["swing_height"]),
                trunk_box=tuple(map(float, s["trunk_box"])), obstacle_height=float(s["obstacle_height"]),
                friction_margin=float(s.get("friction_margin", 0.015))),
            goal_position_tolerance=float(g["position_tolerance"]), goal_yaw_tolerance=float(g["yaw_tolerance"]),
            search=AraStarParams(initial_epsilon=float(a["initial_epsilon"]), epsilon_step=float(a["epsilon_step"]),
                                 time_budget=float(a["time_budget"])),
            blind_friction=float(d["blind_friction"]),
            start_radius=float(g.get("start_radius", 0.10)),
            start_margin=float(g.get("start_margin", 0.2)),
            oracle=PhysicalModelParams(timings=tuple(map(float, o["timings"])), rcof_floor=float(o["rcof_floor"])),
            oracle_kind=str(o.get("kind", "tables")),
            oracle_tables=package_path(str(o.get("tables", "models/oracle_tables.npz"))),
            oracle_rcof_margin=float(o.get("rcof_margin", PlannerConfig.oracle_rcof_margin)),
            oracle_grid=(OracleGrid.from_ranges(*(tuple(o["grid"][k]) for k in ("x", "y", "yaw")),
                                                tuple(map(float, o["grid"]["timings"])))
                         if "grid" in o else PlannerConfig.oracle_grid),
        )
    except TerrainError as exc:
        raise ConfigError(f"{path}: {exc}") from exc
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{path}: bad planner configuration ({exc!r})") from exc
