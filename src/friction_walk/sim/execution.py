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
from friction_walk.scenario import FootPose
from friction_walk.sim.bullet import pb
from friction_walk.sim.physics import GRAVITY
from friction_walk.sim.world import SimWorld

FEET = {"l": "l_foot", "r": "r_foot"}
SOLES = {"l": "l_sole", "r": "r_sole"}
#: [s] a sustained friction demand: the ratio of forces averaged over this long, all of it loaded
#: (PyBullet's rigid touch-downs give impulses of one or two 5 ms samples that move no sole)
SUSTAINED_S = 0.02
#: the links a report sample reads (the fall test's pelvis and the soles)
SAMPLED_LINKS = ("base_link", *SOLES.values())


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


def held_ratio(normal: np.ndarray, tangential: np.ndarray, loaded: np.ndarray, window: int) -> float:
    """The largest ratio of the tangential to the normal force, both averaged over ``window``
    consecutive samples that are all loaded; NaN where no such run exists."""
    loaded = np.asarray(loaded, dtype=bool)
    window = max(1, int(window))
    if len(loaded) < window:
        return float("nan")
    kernel = np.ones(window)
    full = np.convolve(loaded.astype(float), kernel, "valid") >= window - 0.5
    if not full.any():
        return float("nan")
    n = np.convolve(np.where(loaded, normal, 0.0), kernel, "valid")
    f = np.convolve(np.where(loaded, tangential, 0.0), kernel, "valid")
    return float(np.max(f[full] / n[full]))


def sustained_ratio(normal: np.ndarray, tangential: np.ndarray, loaded: np.ndarray, window: int) -> float:
    """``held_ratio``, or the largest single-sample ratio where no loaded run of ``window``
    samples exists (a contact loaded for less than the window)."""
    loaded = np.asarray(loaded, dtype=bool)
    if not loaded.any():
        return float("nan")
    held = held_ratio(normal, tangential, loaded, window)
    return held if np.isfinite(held) else float(np.max(tangential[loaded] / normal[loaded]))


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
    friction_limit: np.ndarray | None = None  # the highest physical μ of the floor under the sole polygon
    #                                           (corners and centre; NaN off every patch): a sole across
    #                                           two materials can hold up to the grippier one's
    sole_yaw: np.ndarray | None = None  # [rad] the sole's heading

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
        """The largest ‖f_t‖/f_n of one sample while loaded (touch-down impulses included)."""
        return max(f.max_rcof for f in self.feet.values())

    @property
    def sustained_window(self) -> int:
        """``SUSTAINED_S`` in report samples."""
        dt = float(np.median(np.diff(self.times))) if len(self.times) > 1 else SUSTAINED_S
        return max(1, int(round(SUSTAINED_S / dt)))

    @property
    def max_sustained_rcof(self) -> float:
        """The largest friction demand held for ``SUSTAINED_S`` while loaded (0 when never loaded)."""
        values = [sustained_ratio(f.normal_force, f.tangential_force, f.in_contact, self.sustained_window)
                  for f in self.feet.values() if f.in_contact.any()]
        return max(values) if values else 0.0

    def summary(self) -> dict:
        """Scalars for result files."""
        return {"fell": self.fell, "fall_reason": self.fall_reason, "fall_time_s": self.fall_time,
                "max_slip_m": self.max_slip, "max_measured_rcof": self.max_sustained_rcof,
                "max_peak_rcof": self.max_rcof,
                "duration_s": float(self.times[-1]) if len(self.times) else 0.0}


class Executor:
    """Runs trajectories in a ``SimWorld`` and records contact figures.

    ``run`` executes a whole trajectory; ``begin`` + ``advance`` do the same a few steps at a time
    (the sim node interleaves them with publishing), and ``report`` summarizes what was recorded.
    """

    def __init__(self, world: SimWorld) -> None:
        self.world = world
        self._foot_links = {s: world.body.link_index[n] for s, n in FEET.items()}
        self._cfg = world.config.execution
        self._dt = world.robot_config.simulation.time_step
        self._every = max(1, int(round(1.0 / (self._cfg.sample_rate * self._dt))))
        self._traj: JointTrajectory | None = None
        self._slip_now = {s: 0.0 for s in FEET}
        self._touchdowns = {s: 0 for s in FEET}
        self._touched_at = {s: 0 for s in FEET}  # report sample of each foot's last touch-down
        self._anchor: dict[str, np.ndarray | None] = {s: None for s in FEET}  # sole position at touch-down
        self._target = world.body.joint_positions()
        self.weight = float(world.body.mass_and_com()[0]) * GRAVITY  # [N]

    def _joint_indices(self, traj: JointTrajectory) -> np.ndarray:
        """Indices of the trajectory's joints in the robot's joint order."""
        names = self.world.robot.joint_names
        unknown = [n for n in traj.joint_names if n not in names]
        if unknown:
            raise ExecutionError(f"trajectory names joints the robot lacks: {unknown}")
        return np.array([names.index(n) for n in traj.joint_names], dtype=int)

    def _foot_wrench(self, side: str) -> tuple[float, float]:
        """Normal and tangential force [N] between a foot and the ground (all contact points summed)."""
        body = self.world.body.body
        normal, tangential = 0.0, np.zeros(3)
        for g in self.world.ground_bodies:
            for cp in pb.getContactPoints(body, g, self._foot_links[side], -1, physicsClientId=self.world.client):
                # cp[9]: normal force; cp[10], cp[12]: friction forces along the directions cp[11], cp[13]
                normal += cp[9]
                tangential += cp[10] * np.array(cp[11]) + cp[12] * np.array(cp[13])
        return normal, float(np.linalg.norm(tangential))

    def _other_link_on_ground(self) -> str:
        body, feet = self.world.body.body, set(self._foot_links.values())
        for g in self.world.ground_bodies:
            for cp in pb.getContactPoints(body, g, physicsClientId=self.world.client):
                if cp[3] not in feet:
                    names = {i: n for n, i in self.world.body.link_index.items()}
                    return names.get(cp[3], str(cp[3]))
        return ""

    # -- stepping ---------------------------------------------------------------------------
    def begin(self, traj: JointTrajectory, settle: float = 0.0, stop_on_fall: bool = True,
              on_step: Callable[[float], None] | None = None, keep_targets: bool = False) -> None:
        """Start tracking ``traj`` (then hold its last posture for ``settle`` [s]). The joints it
        does not name hold the measured posture, or with ``keep_targets`` their current targets
        (a head motion while standing: the legs' targets stay those that hold the robot up, instead
        of the positions they sag to under load)."""
        self._idx = self._joint_indices(traj)
        self._traj, self._stop_on_fall, self._on_step = traj, stop_on_fall, on_step
        self._settle = settle
        self._steps = int(np.ceil((traj.duration + settle) / self._dt))
        self._k = 0
        if not keep_targets:
            self._target = self.world.body.joint_positions()
        self._rec = {k: [] for k in ("t", "h", "tilt")}
        self._feet = {s: {k: [] for k in ("n", "f", "xy", "yaw", "mat", "mu")} for s in FEET}
        self._fall: tuple[str, float] | None = None
        self._anchor: dict[str, np.ndarray | None] = {s: None for s in FEET}
        self._slip_now = {s: 0.0 for s in FEET}
        self._touchdowns = {s: 0 for s in FEET}
        self._touched_at = {s: 0 for s in FEET}

    @property
    def time(self) -> float:
        """[s] on the running trajectory's clock: where the next physics step starts."""
        return self._k * self._dt

    def loaded_slip(self) -> dict[str, tuple[int, float]]:
        """Per foot, (which touch-down, counted from 1 since ``begin``; how far its sole has drifted
        since then [m]) while it stays loaded ((n, 0) in the air), as of the last sample: what an
        execution monitor watches."""
        return {s: (self._touchdowns[s], self._slip_now[s]) for s in FEET}

    def loaded(self, foot: str) -> bool:
        """Does ``foot`` carry more than the contact force, as of the last sample?"""
        return self._anchor[foot] is not None

    def loaded_ratio(self, load_share: float, window_s: float) -> dict[str, tuple[int, float]]:
        """Per foot, (which touch-down, the largest ‖f_t‖/f_n since then on forces averaged over
        ``window_s`` while the foot carried at least ``load_share`` of the robot's weight); the
        ratio is NaN in the air or before such a window: the friction demand a monitor compares
        with the plan's quantile. Held forces, not the impulses of a touch-down."""
        window = max(1, int(round(window_s * self._cfg.sample_rate)))
        out = {}
        for s in FEET:
            if self._anchor[s] is None:
                out[s] = (self._touchdowns[s], float("nan"))
                continue
            d, i = self._feet[s], self._touched_at[s]
            n, f = np.asarray(d["n"][i:]), np.asarray(d["f"][i:])
            out[s] = (self._touchdowns[s], held_ratio(n, f, n >= load_share * self.weight, window))
        return out

    def splice(self, traj: JointTrajectory, tolerance: float = 1e-6) -> None:
        """Go on with ``traj`` instead of the running trajectory (a replanned walk): it must name the
        same joints and agree with the running one up to now (wholebody/stitching.stitch joins them
        so), so the joints see no jump; the settle time after it stays the one ``begin`` was given."""
        if self._traj is None:
            raise ExecutionError("no trajectory is running to splice onto")
        if tuple(traj.joint_names) != tuple(self._traj.joint_names):
            raise ExecutionError("the spliced trajectory moves other joints than the running one")
        t = self.time
        jump = float(np.max(np.abs(traj.sample(t) - self._traj.sample(t))))
        if jump > tolerance:
            raise ExecutionError(f"the spliced trajectory is {jump:.2e} rad off the running one at {t:.3f} s")
        self._traj = traj
        self._steps = int(np.ceil((traj.duration + self._settle) / self._dt))

    @property
    def finished(self) -> bool:
        """No trajectory running, or it ended (or the robot fell and ``stop_on_fall``)."""
        return self._traj is None or self._k > self._steps or (self._fall is not None and self._stop_on_fall)

    def advance(self, n: int) -> None:
        """Up to ``n`` physics steps of the running trajectory; with none running, hold the posture."""
        w = self.world
        for _ in range(n):
            if self.finished:
                w.body.command_positions(self._target, w.gains)
                w.step()
                continue
            t = self._k * self._dt
            self._target[self._idx] = self._traj.sample(t)
            w.body.command_positions(self._target, w.gains)
            if self._k % self._every == 0:
                self._sample(t)
            if self._k < self._steps and not (self._fall and self._stop_on_fall):
                if self._on_step is not None:
                    self._on_step(t)
                w.step()
            self._k += 1

    def _sample(self, t: float) -> None:
        poses = self.world.body.link_poses(SAMPLED_LINKS)
        base = poses["base_link"]
        tilt = float(np.arccos(np.clip(base[2, 2], -1.0, 1.0)))
        self._rec["t"].append(t)
        self._rec["h"].append(base[2, 3])
        self._rec["tilt"].append(tilt)
        for s in FEET:
            n, f = self._foot_wrench(s)
            sole = poses[SOLES[s]]
            d = self._feet[s]
            d["n"].append(n)
            d["f"].append(f)
            d["xy"].append(sole[:2, 3])
            d["yaw"].append(float(np.arctan2(sole[1, 0], sole[0, 0])))
            mat, mu = self._materials_under(sole)
            d["mat"].append(mat)
            d["mu"].append(mu)
            if n > self._cfg.contact_normal_force:  # the drift of a loaded sole since it touched down
                if self._anchor[s] is None:
                    self._anchor[s] = sole[:2, 3].copy()
                    self._touchdowns[s] += 1
                    self._touched_at[s] = len(d["n"]) - 1
                self._slip_now[s] = float(np.linalg.norm(sole[:2, 3] - self._anchor[s]))
            else:
                self._anchor[s], self._slip_now[s] = None, 0.0
        if self._fall is None:
            why = ""
            if base[2, 3] < self._cfg.fall_pelvis_height:
                why = f"pelvis height {base[2, 3]:.2f} m below {self._cfg.fall_pelvis_height} m"
            elif tilt > self._cfg.fall_tilt:
                why = f"pelvis tilted {tilt:.2f} rad"
            else:
                link = self._other_link_on_ground()
                if link:
                    why = f"{link} touched the ground"
            if why:
                self._fall = (why, t)

    def report(self) -> ExecutionReport:
        """What was recorded since ``begin``."""
        if self._traj is None:
            raise ExecutionError("no trajectory was executed")
        traces = {s: self._trace(self._feet[s]) for s in FEET}
        why, when = self._fall if self._fall else ("", None)
        return ExecutionReport(np.array(self._rec["t"]), traces, np.array(self._rec["h"]), np.array(self._rec["tilt"]),
                               self._fall is not None, why, when, self.world.body.configuration())

    def run(self, traj: JointTrajectory, settle: float = 0.0, stop_on_fall: bool = True,
            on_step: Callable[[float], None] | None = None) -> ExecutionReport:
        """Track ``traj`` then hold its last posture for ``settle`` [s].

        ``on_step(t)`` is called before every physics step (e.g. to apply a disturbance force).
        """
        self.begin(traj, settle, stop_on_fall, on_step)
        while not self.finished:
            self.advance(min(1000, self._steps + 1 - self._k))
        return self.report()

    def _materials_under(self, sole: np.ndarray) -> tuple[int, float]:
        """The material id under the sole's centre (-1: none) and the highest physical μ of the floor
        patches under its rectangle (corners and centre; NaN off every patch), one lookup."""
        yaw = float(np.arctan2(sole[1, 0], sole[0, 0]))
        pts = np.vstack([FootPose(float(sole[0, 3]), float(sole[1, 3]), yaw).corners(), sole[:2, 3]])
        m = np.asarray(self.world.scenario.material_at(pts[:, 0], pts[:, 1]), dtype=int)
        mu = self.world.scenario.friction_at(pts[:, 0], pts[:, 1])
        return int(m[-1]), float(np.nanmax(mu)) if np.isfinite(mu).any() else float("nan")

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
        return FootTrace(n, f, contact, rcof, slip, xy, np.array(d["mat"], dtype=int), np.array(d["mu"], dtype=float),
                         np.array(d["yaw"], dtype=float))
