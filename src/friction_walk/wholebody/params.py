"""Typed parameters of whole-body planning, from config/wholebody.yaml (safe loading only).

Every field documents its unit; the defaults are the values of config/wholebody.yaml, so code that
builds ``WholeBodyParams()`` and code that loads the file agree.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from friction_walk.config import ConfigError, load_yaml
from friction_walk.model.dimensions import SOLE_PRESSURES
from friction_walk.paths import CONFIG_DIR

WHOLEBODY_YAML = CONFIG_DIR / "wholebody.yaml"


@dataclass(frozen=True)
class CostParams:
    torque_weight: float = 1e-4  # [1/(N²·m²·s)] scale of f_cost in the objective
    velocity_weight: float = 0.1  # [1/rad²] joint-step smoothing between consecutive waypoints
    moment_length: float = 1.0  # [m] ℓ of the double-support wrench norm ‖f‖² + ‖m‖²/ℓ²
    pelvis_height: float = 0.76  # [m] highest base_link height without cost (knees bent)
    pelvis_height_weight: float = 1e4  # [1/m²] weight of max(0, z_base - pelvis_height)²
    base_orientation_weight: float = 10.0  # [1/rad²] weight of base pitch² + (base yaw - feet yaw)²
    sole_pressure: str = "corners"  # how a sole holds spin in f_RCOF: corners | uniform (model.dimensions)

    def __post_init__(self) -> None:
        if self.sole_pressure not in SOLE_PRESSURES:
            raise ConfigError(f"cost.sole_pressure = {self.sole_pressure!r}: one of {', '.join(SOLE_PRESSURES)}")


@dataclass(frozen=True)
class CollisionParams:
    alpha: float = 50.0  # [1/m] weight of the collision hinge
    d_safe: float = 0.025  # [m] safety distance
    check_distance: float = 0.03  # [m] linearize pairs closer than d_safe + this
    swept: bool = True  # continuous (swept-volume) term between consecutive waypoints
    cylinder_sides: int = 12  # sides of the prisms that stand for link cylinders
    floor_thickness: float = 0.1  # [m] floor box below z = 0
    mesh_ground_tolerance: float = 0.01  # [m] mesh points at most this high are the ground (the floor box)
    mesh_resolution: float = 0.01  # [m] height-column size a mesh is downsampled to
    mesh_cell_size: float = 0.05  # [m] xy cell of one convex piece of a mesh (a multiple of mesh_resolution)
    mesh_margin: float = 0.5  # [m] a mesh is cropped to the stances' bounding box grown by this
    mesh_max_height: float = 2.0  # [m] mesh points higher than this are left out


@dataclass(frozen=True)
class ConstraintParams:
    com_margin: float = 0.03  # [m] COM xy inside the support polygon by this much
    velocity_limit_scale: float = 1.0  # fraction of the URDF velocity limits
    fixed_joints: tuple[str, ...] = ("neck_yaw", "neck_pitch")  # held at the start posture
    vertical_swing: bool = True  # a foot in the air is level, over its old / new placement


#: the QP solvers the SQP can use (wholebody/sqp.py)
QP_SOLVERS = ("piqp", "osqp")


@dataclass(frozen=True)
class SQPParams:
    initial_trust: float = 0.1  # [m or rad]
    max_trust: float = 0.3  # [m or rad]
    min_trust: float = 1e-4
    trust_shrink: float = 0.1
    trust_expand: float = 1.5
    improve_ratio: float = 0.25
    initial_penalty: float = 10.0
    penalty_scale: float = 10.0
    max_penalty: float = 1e5
    multiplier_margin: float = 1.5  # μ ≥ this × the largest multiplier of a hard-constraint QP
    max_iterations: int = 80  # QP solves in all
    constraint_tolerance: float = 1e-4  # [m or rad]
    min_model_improve: float = 1e-4
    min_model_improve_frac: float = 1e-3
    proximal_weight: float = 1e-2
    second_order_correction: bool = True  # project each step onto the stance constraints by leg IK
    qp_solver: str = "piqp"  # piqp (interior point: ~15 iterations a QP at any length) or osqp (ADMM)
    piqp_eps: float = 1e-6  # PIQP's absolute tolerance (relative: a tenth of it)
    osqp_eps: float = 1e-3
    osqp_max_iter: int = 20000

    def __post_init__(self) -> None:
        if self.qp_solver not in QP_SOLVERS:
            raise ConfigError(f"sqp.qp_solver = {self.qp_solver!r}: one of {', '.join(QP_SOLVERS)}")


@dataclass(frozen=True)
class InitialGuessParams:
    lift_height: float = 0.035  # [m] swing sole height at the start of single support
    swing_height: float = 0.05  # [m] swing sole above its new placement at midstance
    com_iterations: int = 4
    height_drops: tuple[float, ...] = (0.0, 0.02, 0.04, 0.06, 0.08)  # [m] pelvis lowerings tried when IK fails


@dataclass(frozen=True)
class StabilizationParams:
    sample_rate: float = 200.0  # [Hz]
    pad_start: float = 1.0  # [s]
    pad_end: float = 1.5  # [s]
    zmp_tolerance: float = 0.005  # [m]
    max_iterations: int = 20
    gain: float = 1.1  # waist shift / cart-table ΔX: the COM moves ~10 % less than the waist


@dataclass(frozen=True)
class GazeParams:
    """Where the head looks while walking (wholebody/gaze.py): on for walks that replan, which use
    what the camera sees while walking; a one-shot walk keeps the head still."""

    enabled: bool = False
    lookahead_m: float = 0.8  # [m] look at the first stance to come whose centre is this far from the pelvis
    time_constant_s: float = 0.4  # [s] of the critically damped neck filter
    max_rate: float = 0.15  # [rad/s] neck speed cap (the live head-speed check drops views above 0.2)
    iterations: int = 6  # pointing corrections per sample

    def __post_init__(self) -> None:
        if self.time_constant_s <= 0 or self.max_rate <= 0 or self.iterations < 1:
            raise ConfigError("gaze: iterations must be >= 1, time_constant_s and max_rate > 0")


@dataclass(frozen=True)
class WholeBodyParams:
    cost: CostParams = field(default_factory=CostParams)
    collision: CollisionParams = field(default_factory=CollisionParams)
    constraints: ConstraintParams = field(default_factory=ConstraintParams)
    sqp: SQPParams = field(default_factory=SQPParams)
    initial_guess: InitialGuessParams = field(default_factory=InitialGuessParams)
    stabilization: StabilizationParams = field(default_factory=StabilizationParams)
    gaze: GazeParams = field(default_factory=GazeParams)

    def replace(self, **sections: object) -> "WholeBodyParams":
        """A copy with some sections replaced, e.g. ``params.replace(sqp=SQPParams(max_iterations=5))``."""
        return dataclasses.replace(self, **sections)

    def looking_ahead(self, on: bool = True) -> "WholeBodyParams":
        """A copy with the gaze on (a walk that replans) or off."""
        return self.replace(gaze=dataclasses.replace(self.gaze, enabled=on))


def _build(cls, raw: object, name: str, path: Path):
    if raw is None:
        return cls()
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: '{name}' must be a mapping")
    known = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(raw) - set(known))
    if unknown:
        raise ConfigError(f"{path}: unknown keys {unknown} in '{name}'; known: {sorted(known)}")
    values = {}
    for key, value in raw.items():
        default = getattr(cls(), key)
        try:
            if isinstance(default, bool):
                if not isinstance(value, bool):
                    raise ValueError("expected true or false")
                values[key] = value
            elif isinstance(default, str):
                values[key] = str(value)
            elif isinstance(default, tuple):
                kind = type(default[0]) if default else str
                values[key] = tuple(kind(v) for v in value)
            else:
                values[key] = type(default)(value)
                if values[key] < 0:
                    raise ValueError("must be >= 0")
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{path}: {name}.{key} = {value!r}: {exc}") from None
    return cls(**values)


def load_wholebody_params(path: Path | str = WHOLEBODY_YAML) -> WholeBodyParams:
    """Parameters from a YAML file; missing sections or keys keep their defaults."""
    path = Path(path)
    data = load_yaml(path)
    sections = {f.name: f.type for f in dataclasses.fields(WholeBodyParams)}
    unknown = sorted(set(data) - set(sections))
    if unknown:
        raise ConfigError(f"{path}: unknown sections {unknown}; known: {sorted(sections)}")
    classes = {"cost": CostParams, "collision": CollisionParams, "constraints": ConstraintParams,
               "sqp": SQPParams, "initial_guess": InitialGuessParams, "stabilization": StabilizationParams,
               "gaze": GazeParams}
    return WholeBodyParams(**{k: _build(cls, data.get(k), k, path) for k, cls in classes.items()})
