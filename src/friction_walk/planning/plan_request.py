"""A footstep plan request as a file: the map, the stances and the node's planner settings.

A live robot's plan that fails depends on the fused map at that instant, which no log can show
and which no later run reproduces (camera timing, the order views arrived in). The footstep
planner node writes each failed request to a file (``~failed_plan_dir``) and
``python -m friction_walk replan FILE`` plans it again offline, with a picture, so the failure can
be taken apart on a desk. The file is a plain ``.npz`` (no pickles): the map's arrays, and the
request and settings as one JSON string.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from friction_walk.cloud import POINT_FIELDS, FrictionCloud
from friction_walk.errors import FrictionWalkError
from friction_walk.scenario import FootPose, Stance

#: the file's layout version; ``load_plan_request`` refuses others
VERSION = 1


class PlanRequestError(FrictionWalkError):
    """A plan request file that cannot be read."""


@dataclass(frozen=True)
class PlanRequest:
    cloud: FrictionCloud  # the map the plan was asked on (corrections applied)
    start: Stance
    goal: Stance
    lift_first: str | None = None  # "l", "r" or None (the robot stands)
    stood_friction: tuple[float, float] = (math.nan, math.nan)  # what the running plan read under each start sole
    #: the planner settings the node overrode (``planner``, ``time_budget``, ``sole_friction``,
    #: ``zero_veto``, ``zero_border``, ``friction_closing``, ``assume_ground_under_feet``), by those parameter names
    settings: dict = field(default_factory=dict)
    reason: str = ""  # the live plan's failure, for the record


def _stance_list(stance: Stance) -> list[list[float]]:
    return [[f.x, f.y, f.yaw] for f in (stance.left, stance.right)]


def save_plan_request(path: Path, request: PlanRequest) -> Path:
    """Write ``request`` to ``path`` (.npz); returns the path."""
    flat = request.cloud.flat_valid()
    header = {"version": VERSION, "frame_id": flat.frame_id, "stamp": flat.stamp,
              "start": _stance_list(request.start), "goal": _stance_list(request.goal),
              "lift_first": request.lift_first or "", "stood_friction": [float(v) for v in request.stood_friction],
              "settings": request.settings, "reason": request.reason}
    arrays = {k: getattr(flat, k) for k in POINT_FIELDS}
    if flat.probabilities is not None:
        arrays["probabilities"] = flat.probabilities
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:  # a file object: savez would append .npz to a name without it
        np.savez_compressed(f, header=np.array(json.dumps(header)), **arrays)
    return path


def _stance(value) -> Stance:
    (lx, ly, lyaw), (rx, ry, ryaw) = value
    return Stance(FootPose(float(lx), float(ly), float(lyaw)), FootPose(float(rx), float(ry), float(ryaw)))


def load_plan_request(path: Path) -> PlanRequest:
    """The request saved by ``save_plan_request``; a one-line ``PlanRequestError`` for anything else."""
    try:
        with np.load(path, allow_pickle=False) as data:
            header = json.loads(str(data["header"]))
            if not isinstance(header, dict) or header.get("version") != VERSION:
                version = header.get("version") if isinstance(header, dict) else None
                raise PlanRequestError(f"{path} is a plan request of version {version}, this code reads "
                                       f"version {VERSION}")
            arrays = {k: data[k] for k in POINT_FIELDS}
            probabilities = data["probabilities"] if "probabilities" in data.files else None
    except (OSError, ValueError, KeyError) as exc:
        raise PlanRequestError(f"{path} is not a plan request file: {exc}") from None
    try:
        cloud = FrictionCloud(*(arrays[k] for k in POINT_FIELDS), str(header["frame_id"]), float(header["stamp"]),
                              probabilities)
        stood = tuple(float(v) for v in header["stood_friction"])
        return PlanRequest(cloud, _stance(header["start"]), _stance(header["goal"]), header["lift_first"] or None,
                           (stood[0], stood[1]), dict(header["settings"]), str(header["reason"]))
    except (KeyError, TypeError, ValueError, FrictionWalkError) as exc:
        raise PlanRequestError(f"{path}: a malformed plan request: {exc}") from None


def configured(settings: dict, config=None):
    """``config`` (default config/planner.yaml) with the node's ``settings`` applied, as the
    footstep planner node applies its parameters: one place, so a replayed request plans as the
    live one did. Unknown keys are refused."""
    from dataclasses import replace

    from friction_walk.planning.config import load_planner_config, package_path

    config = config or load_planner_config()
    known = {"planner", "time_budget", "sole_friction", "zero_veto", "zero_border", "friction_closing", "oracle",
             "oracle_tables", "assume_ground_under_feet"}
    if set(settings) - known:
        raise PlanRequestError(f"unknown planner settings {sorted(set(settings) - known)}; known: {sorted(known)}")
    t = config.terrain
    return replace(
        config, search=replace(config.search, time_budget=float(settings.get("time_budget", config.search.time_budget))),
        terrain=replace(t, friction_closing=float(settings.get("friction_closing", t.friction_closing)),
                        sole_friction=str(settings.get("sole_friction", t.sole_friction)),
                        zero_veto=float(settings.get("zero_veto", t.zero_veto)),
                        zero_border=float(settings.get("zero_border", t.zero_border))),
        oracle_kind=str(settings.get("oracle", config.oracle_kind)),
        oracle_tables=package_path(str(settings.get("oracle_tables", config.oracle_tables))))


def replan(request: PlanRequest):
    """Plan ``request`` again as the node planned it: its settings (``configured``), the blind or
    friction planner, the ground under the feet assumed or not; returns the FootstepPlan."""
    from friction_walk.model.dimensions import sole_size
    from friction_walk.planning.planner import FootstepPlanner
    from friction_walk.planning.scenario_planning import default_oracle

    config = configured(request.settings)
    planner = FootstepPlanner(request.cloud, default_oracle(config=config), config, sole_size(),
                              blind=request.settings.get("planner") == "blind",
                              fill_start=bool(request.settings.get("assume_ground_under_feet", True)))
    return planner.plan(request.start, request.goal, lift_first=request.lift_first,
                        stood_friction=request.stood_friction)
