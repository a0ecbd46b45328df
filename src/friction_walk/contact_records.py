"""What each planned contact met when it was executed: the measured friction demand against the
friction the plan counted on (Q) and the floor's true μ.

The suite's calibration (issue 20) and the friction memory's evidence (issue 21) are built from
these. A contact is one foot of one planned stance, over the time that stance stands for (from its
first waypoint to the next stance's, ``WholeBodyResult.waypoint_times``). Its measured RCOF is the
largest ‖f_t‖/f_n while the foot carries at least the execution's contact force (config/world.yaml
``contact_normal_force``, ~10 % of the weight): at touch-down and lift-off the ratio of two near-zero
forces says nothing about friction. It is taken on forces averaged over ``SUSTAINED_S`` (20 ms):
PyBullet's rigid touch-downs give impulses of one or two 5 ms samples with ratios up to the floor's
μ that move no sole and that no planner models; the raw peak is kept as ``peak_rcof``. The planned
side's f_RCOF also counts the sole's spin moment; the measured one is the linear ratio that
PyBullet's Coulomb contact bounds by μ.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from friction_walk.planning.footsteps import FootstepPlan
from friction_walk.scenario import FootPose
from friction_walk.sim.execution import SUSTAINED_S, ExecutionReport, sustained_ratio

#: [m] a sole that moves this far while loaded within one stance slipped (issue 21's line)
CONTACT_SLIP = 0.005
#: a measured ratio at or above this share of the true μ is at the friction cone's edge: sliding
AT_LIMIT = 0.95


@dataclass(frozen=True)
class ExecutedContact:
    stance: int  # index in the plan
    foot: str  # 'l' | 'r'
    x: float  # planned sole pose [m], [rad]
    y: float
    yaw: float
    material: str  # true material under the sole centre most of the time ("none" off every patch)
    quantile: float | None  # Q the plan counted on (None: not evaluated)
    planned_rcof: float  # the whole-body plan's f_RCOF over the stance
    measured_rcof: float  # largest ‖f_t‖/f_n while loaded, forces averaged over SUSTAINED_S
    peak_rcof: float  # largest ‖f_t‖/f_n of one sample while loaded (impacts included)
    true_friction: float | None  # highest true μ under the sole (None off every patch)
    slip_m: float  # largest horizontal sole drift since touch-down within the stance
    slipped: bool  # slip_m > CONTACT_SLIP
    probabilities: list[float] | None = None  # class mixture under the sole in the plan's map (None: unknown)

    def as_dict(self) -> dict:
        return asdict(self)


def stance_windows(waypoint_times: np.ndarray, n_stances: int, end: float) -> list[tuple[float, float]]:
    """The time each stance stands for: waypoint 2k to waypoint 2k+2 (the last to ``end``)."""
    wt = np.asarray(waypoint_times, dtype=float)
    return [(float(wt[2 * k]), float(wt[2 * k + 2]) if 2 * k + 2 < len(wt) else float(end)) for k in range(n_stances)]


def executed_contacts(report: ExecutionReport, plan: FootstepPlan, windows: list[tuple[float, float]],
                      planned_rcof: list[float], material_names: tuple[str, ...]) -> list[ExecutedContact]:
    """Per planned stance and foot, what the foot met while loaded in that stance's window. Feet
    never loaded there (the robot fell before, or a swing foot grazing) are left out."""
    window = report.sustained_window
    out = []
    for k, (stance, (t0, t1)) in enumerate(zip(plan.stances, windows)):
        inside = (report.times >= t0) & (report.times < t1)
        for side, placement in stance.contacts().items():
            trace = report.feet[side]
            loaded = inside & trace.in_contact
            if not loaded.any():
                continue
            mats = trace.material[loaded]
            known = mats[mats >= 0]
            material = material_names[int(np.bincount(known).argmax())] if known.size else "none"
            limits = trace.friction_limit[loaded] if trace.friction_limit is not None else np.array([np.nan])
            true_mu = float(np.nanmax(limits)) if np.isfinite(limits).any() else None
            slip = float(trace.slip[loaded].max())
            out.append(ExecutedContact(
                stance=k, foot=side, x=placement.x, y=placement.y, yaw=placement.yaw, material=material,
                quantile=float(placement.friction) if math.isfinite(placement.friction) else None,
                planned_rcof=float(planned_rcof[k]),
                measured_rcof=sustained_ratio(trace.normal_force[inside], trace.tangential_force[inside],
                                              trace.in_contact[inside], window),
                peak_rcof=float(np.nanmax(trace.rcof[loaded])),
                true_friction=true_mu, slip_m=slip, slipped=slip > CONTACT_SLIP))
    return out


#: [s] loaded intervals of one foot closer than this are one footstep (touch-down chatter)
FOOTSTEP_GAP_S = 0.05
#: [s] a loaded interval shorter than this is a graze, not a footstep
MIN_FOOTSTEP_S = 0.1


@dataclass(frozen=True)
class ExecutedFootstep:
    """One footstep as the robot measured it, whatever plan put the foot there: what a real robot's
    contact estimator reports, and what ``/friction/contact_observations`` carries."""

    foot: str  # 'l' | 'r'
    x: float  # sole pose at touch-down [m], [rad]
    y: float
    yaw: float
    touchdown: float  # [s]
    liftoff: float  # [s] (the end of the record if it never lifted)
    measured_rcof: float  # largest ‖f_t‖/f_n on forces averaged over SUSTAINED_S while loaded
    slip_m: float  # largest horizontal sole drift since touch-down while loaded
    slipped: bool  # slip_m > CONTACT_SLIP
    probabilities: list[float] | None = None  # class mixture under the sole in a map (None: unknown)

    def as_dict(self) -> dict:
        return asdict(self)


def executed_footsteps(report: ExecutionReport) -> list[ExecutedFootstep]:
    """Per foot, each loaded interval of at least ``MIN_FOOTSTEP_S`` (gaps under ``FOOTSTEP_GAP_S``
    bridged), in time order. The pose is the touch-down one: where the foot was put is the place
    the evidence is about, and a slip drifts from it."""
    window = report.sustained_window
    dt = float(np.median(np.diff(report.times))) if len(report.times) > 1 else SUSTAINED_S
    out = []
    for side, trace in report.feet.items():
        loaded = np.asarray(trace.in_contact, bool)
        idx = np.flatnonzero(loaded)
        if not len(idx):
            continue
        breaks = np.flatnonzero(np.diff(idx) * dt > FOOTSTEP_GAP_S)
        for a, b in zip(np.r_[0, breaks + 1], np.r_[breaks, len(idx) - 1]):
            i0, i1 = int(idx[a]), int(idx[b])
            if (i1 - i0 + 1) * dt < MIN_FOOTSTEP_S:
                continue
            span = slice(i0, i1 + 1)
            # slip since touch-down across the bridged gaps: drift from the first loaded pose
            drift = np.linalg.norm(trace.sole_xy[span][loaded[span]] - trace.sole_xy[i0], axis=1)
            slip = float(max(drift.max(initial=0.0), trace.slip[span].max(initial=0.0)))
            yaw = float(trace.sole_yaw[i0]) if trace.sole_yaw is not None else 0.0
            out.append(ExecutedFootstep(
                side, float(trace.sole_xy[i0, 0]), float(trace.sole_xy[i0, 1]), yaw, float(report.times[i0]),
                float(report.times[i1]),
                sustained_ratio(trace.normal_force[span], trace.tangential_force[span], loaded[span], window),
                slip, slip > CONTACT_SLIP))
    return sorted(out, key=lambda f: f.touchdown)


def sole_mixture(cloud, x: float, y: float, yaw: float, sole: tuple[float, float],
                 floor_band: float = 0.03) -> list[float] | None:
    """The mean class probabilities of the map's floor points under a sole rectangle (the sole
    mixture of DESIGN.md section 4; points of unknown class left out); None where the map has no
    such point or carries no probabilities."""
    if cloud.probabilities is None:
        return None
    c = cloud.flat_valid() if cloud.organized else cloud
    under = FootPose(x, y, yaw).covers(c.xyz[:, :2], sole)
    p = c.probabilities[under].astype(np.float64)
    z = c.xyz[under, 2]
    known = (p.sum(axis=1) > 0) & (np.abs(z - np.median(z)) < floor_band) if len(z) else np.zeros(0, bool)
    if not known.any():
        return None
    mean = p[known].mean(axis=0)
    return (mean / mean.sum()).tolist()


def with_mixtures(contacts: list, cloud, sole: tuple[float, float]) -> list:
    """The contacts (ExecutedContact or ExecutedFootstep) with the class mixture under each sole from
    ``cloud`` (the plan's map)."""
    from dataclasses import replace

    cache: dict[tuple, list[float] | None] = {}
    out = []
    for c in contacts:
        key = (round(c.x, 4), round(c.y, 4), round(c.yaw, 4))
        if key not in cache:
            cache[key] = sole_mixture(cloud, c.x, c.y, c.yaw, sole)
        out.append(replace(c, probabilities=cache[key]))
    return out


def calibration(contacts: list[ExecutedContact] | list[dict]) -> dict:
    """How the executed contacts sat against what the plan assumed and what the floor held: how
    many there were, how many had a measured RCOF ≤ their Q, and how many stayed inside the true
    friction cone (measured RCOF < AT_LIMIT·μ; at the edge a contact slides), and how many slipped."""
    rows = [c.as_dict() if isinstance(c, ExecutedContact) else c for c in contacts]
    with_q = [r for r in rows if r["quantile"] is not None]
    with_mu = [r for r in rows if r["true_friction"] is not None]
    return {"contacts": len(rows),
            "with_quantile": len(with_q),
            "rcof_within_quantile": sum(r["measured_rcof"] <= r["quantile"] for r in with_q),
            "with_true_friction": len(with_mu),
            "rcof_within_true_friction": sum(r["measured_rcof"] < AT_LIMIT * r["true_friction"] for r in with_mu),
            "slipped": sum(bool(r["slipped"]) for r in rows)}
