"""Execute a joint-position trajectory on the simulated robot and measure what the feet feel.

The robot tracks the trajectory with PyBullet's position motors (gains in config/robot.yaml,
physics at the configured step, 1 kHz by default); the floating base is free, as on the real robot.
While it runs, each foot's contact wrench with the ground is summed from the contact points: the
normal force, the tangential force, their ratio (the *measured* RCOF), and the horizontal drift of
the sole since it touched down (slip). A fall is a pelvis too low or too tilted, or any link other
than a foot touching the ground.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from friction_walk.errors import FrictionWalkError
from friction_walk.sim.bullet import pb
from friction_walk.sim.world import SimWorld

FEET = {"l": "l_foot", "r": "r_foot"}
SOLES = {"l": "l_sole", "r": "r_sole"}


class ExecutionError(FrictionWalkError):
    """A trajectory that cannot be executed (wrong joints, non-increasing times, NaN)."""


@dataclass(frozen=True)
class JointTrajectory:
    """Joint positions [rad] over time [s], joints named (any order, any subset of the robot's)."""

    times: np.ndarray  # (T,) strictly increasing, starting at >= 0
    joint_names: tuple[str, ...]
    positions: np.ndarray  # (T, n)

    def __post_init__(self) -> None:
        if self.positions.shape != (len(self.times), len(self.joint_names)):
            raise ExecutionError(f"positions have shape {self.positions.shape}, expected "
                                 f"({len(self.times)}, {len(self.joint_names)})")
        if len(self.times) < 1 or not np.all(np.isfinite(self.positions)) or not np.all(np.isfinite(self.times)):
            raise ExecutionError("trajectory is empty or holds NaN/inf")
        if np.any(np.diff(self.times) <= 0):
            raise ExecutionError("trajectory times must increase strictly")

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def sample(self, t: float) -> np.ndarray:
        """Positions at time ``t`` (linear between samples, held outside)."""
        i = int(np.searchsorted(self.times, t, side="right"))
        if i <= 0:
            return self.positions[0]
        if i >= len(self.times):
            return self.positions[-1]
        t0, t1 = self.times[i - 1], self.times[i]
        a = (t - t0) / (t1 - t0)
        return (1 - a) * self.positions[i - 1] + a * self.positions[i]


@dataclass(frozen=True)
class FootTrace:
    """One foot's contact over time (samples at ``ExecutionReport.times``)."""

    normal_force: np.ndarray  # [N]
    tangential_force: np.ndarray  # [N]
    in_contact: np.ndarray  # bool: normal force above the contact threshold
    rcof: np.ndarray  # tangential / normal where in contact, else NaN
    slip: np.ndarray  # [m] horizontal sole displacement since touchdown, 0 when not in contact
    sole_xy: np.ndarray  # (n, 2) [m]
    material: np.ndarray  # material id under the foot (-1 = none / background)

    @property
    def max_rcof(self) -> float:
        return float(np.nanmax(self.rcof)) if np.any(self.in_contact) else 0.0

    @property
    def max_slip(self) -> float:
        return float(self.slip.max()) if len(self.slip) else 0.0


@dataclass(frozen=True)
class ExecutionReport:
    times: np.ndarray  # [s]
    feet: dict[str, FootTrace]  # 'l', 'r'
    pelvis_height: np.ndarray  # [m]
    pelvis_tilt: np.ndarray  # [rad] angle between the pelvis z axis and the world z axis
    fell: bool
    fall_reason: str  # "" when the robot did not fall
    fall_time: float | None
    final_configuration: np.ndarray

    @property
    def max_slip(self) -> float:
        return max(f.max_slip for f in self.feet.values())

    @property
    def max_rcof(self) -> float:
        return max(f.max_rcof for f in self.feet.values())

    def summary(self) -> dict:
        """Scalars for result files."""
        return {"fell": self.fell, "fall_reason": self.fall_reason, "fall_time_s": self.fall_time,
                "max_slip_m": self.max_slip, "max_measured_rcof": self.max_rcof,
                "duration_s": float(self.times[-1]) if len(self.times) else 0.0}


class Executor:
    """Runs trajectories in a ``SimWorld`` and records contact figures."""

    def __init__(self, world: SimWorld) -> None:
        self.world = world
        self._foot_links = {s: world.body.link_index[n] for s, n in FEET.items()}
        self._ground = set(world.ground_bodies)
        self._cfg = world.config.execution

    def _joint_targets(self, traj: JointTrajectory) -> tuple[np.ndarray, np.ndarray]:
        """Indices of the trajectory's joints in the robot's joint order, and the hold posture."""
        names = self.world.robot.joint_names
        unknown = [n for n in traj.joint_names if n not in names]
        if unknown:
            raise ExecutionError(f"trajectory names joints the robot lacks: {unknown}")
        return np.array([names.index(n) for n in traj.joint_names]), self.world.body.joint_positions()

    def _foot_wrench(self, side: str) -> tuple[float, float]:
        """Normal and tangential force [N] between a foot and the ground (all contact points summed)."""
        body = self.world.body.body
        normal, tangential = 0.0, np.zeros(3)
        for g in self._ground:
            for cp in pb.getContactPoints(body, g, self._foot_links[side], -1, physicsClientId=self.world.client):
                # cp[9]: normal force; cp[10], cp[12]: friction forces along the directions cp[11], cp[13]
                normal += cp[9]
                tangential += cp[10] * np.array(cp[11]) + cp[12] * np.array(cp[13])
        return normal, float(np.linalg.norm(tangential))

    def _other_link_on_ground(self) -> str:
        body, feet = self.world.body.body, set(self._foot_links.values())
        for g in self._ground:
            for cp in pb.getContactPoints(body, g, physicsClientId=self.world.client):
                if cp[3] not in feet:
                    names = {i: n for n, i in self.world.body.link_index.items()}
                    return names.get(cp[3], str(cp[3]))
        return ""

    def run(self, traj: JointTrajectory, settle: float = 0.0, stop_on_fall: bool = True,
            on_step: Callable[[float], None] | None = None) -> ExecutionReport:
        """Track ``traj`` then hold its last posture for ``settle`` [s].

        ``on_step(t)`` is called before every physics step (e.g. to apply a disturbance force).
        """
        w = self.world
        dt = w.robot_config.simulation.time_step
        idx, hold = self._joint_targets(traj)
        every = max(1, int(round(1.0 / (self._cfg.sample_rate * dt))))
        steps = int(np.ceil((traj.duration + settle) / dt))
        rec = {k: [] for k in ("t", "h", "tilt")}
        feet = {s: {k: [] for k in ("n", "f", "xy", "mat")} for s in FEET}
        fell, reason, fall_time = False, "", None
        target = hold.copy()
        for k in range(steps + 1):
            t = k * dt
            target[idx] = traj.sample(t)
            w.body.command_positions(target, w.gains)
            if k % every == 0:
                poses = w.body.link_poses()
                base = poses["base_link"]
                rec["t"].append(t)
                rec["h"].append(base[2, 3])
                rec["tilt"].append(float(np.arccos(np.clip(base[2, 2], -1.0, 1.0))))
                for s in FEET:
                    n, f = self._foot_wrench(s)
                    xy = poses[SOLES[s]][:2, 3]
                    feet[s]["n"].append(n)
                    feet[s]["f"].append(f)
                    feet[s]["xy"].append(xy)
                    feet[s]["mat"].append(int(w.scenario.material_at(xy[0], xy[1])))
                if not fell:
                    why = ""
                    if base[2, 3] < self._cfg.fall_pelvis_height:
                        why = f"pelvis height {base[2, 3]:.2f} m below {self._cfg.fall_pelvis_height} m"
                    elif rec["tilt"][-1] > self._cfg.fall_tilt:
                        why = f"pelvis tilted {rec['tilt'][-1]:.2f} rad"
                    else:
                        link = self._other_link_on_ground()
                        if link:
                            why = f"{link} touched the ground"
                    if why:
                        fell, reason, fall_time = True, why, t
                        if stop_on_fall:
                            break
            if k < steps:
                if on_step is not None:
                    on_step(t)
                pb.stepSimulation(physicsClientId=w.client)
        traces = {s: self._trace(feet[s]) for s in FEET}
        return ExecutionReport(np.array(rec["t"]), traces, np.array(rec["h"]), np.array(rec["tilt"]), fell, reason,
                               fall_time, w.body.configuration())

    def _trace(self, d: dict) -> FootTrace:
        n, f, xy = np.array(d["n"]), np.array(d["f"]), np.array(d["xy"]).reshape(-1, 2)
        contact = n > self._cfg.contact_normal_force
        rcof = np.where(contact, f / np.maximum(n, 1e-9), np.nan)
        slip = np.zeros(len(n))
        anchor = None
        for i in range(len(n)):
            if contact[i]:
                anchor = xy[i] if anchor is None else anchor
                slip[i] = float(np.linalg.norm(xy[i] - anchor))
            else:
                anchor = None
        return FootTrace(n, f, contact, rcof, slip, xy, np.array(d["mat"], dtype=int))
