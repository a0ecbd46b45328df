"""Cubic Hermite interpolation of waypoints with zero derivatives at the waypoints (paper IV-C).

With zero end derivatives a cubic Hermite segment is q_a + h(s)(q_b − q_a), h(s) = 3s² − 2s³, so
the robot arrives at and leaves every waypoint at rest: contacts start and end smoothly. Joints,
the base position and the base's yaw, pitch and roll follow h (so a zero waist roll at the waypoints
stays zero in between; ``slerp`` is for the feet, whose orientation has no such constraint). The times come from the plan's (Δt, Δt'); the motion is padded by holding the first and
last waypoint, which the FFT-based stabilization needs (its solution anticipates the motion).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from friction_walk.errors import FrictionWalkError
from friction_walk.wholebody.schedule import Schedule


class InterpolationError(FrictionWalkError):
    """Waypoints and times that do not describe a trajectory."""


def hermite(s: np.ndarray) -> np.ndarray:
    """h(s) = 3s² − 2s³: the cubic from 0 to 1 with zero slope at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def slerp(qa: np.ndarray, qb: np.ndarray, h: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions (x, y, z, w) between rows of ``qa`` and ``qb`` at fractions ``h``."""
    dot = np.einsum("na,na->n", qa, qb)
    qb = np.where(dot[:, None] < 0.0, -qb, qb)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    small = theta < 1e-8
    sin = np.where(small, 1.0, np.sin(theta))
    wa = np.where(small, 1.0 - h, np.sin((1.0 - h) * theta) / sin)
    wb = np.where(small, h, np.sin(h * theta) / sin)
    out = wa[:, None] * qa + wb[:, None] * qb
    return out / np.linalg.norm(out, axis=1, keepdims=True)


@dataclass(frozen=True)
class Samples:
    """A densely sampled motion: times, and where each sample lies among the waypoints."""

    times: np.ndarray  # (N,) [s], from 0 (the start of the padding)
    segment: np.ndarray  # (N,) int: sample lies between waypoints segment and segment + 1; -1 / T-1 in pads
    h: np.ndarray  # (N,) Hermite fraction within the segment
    waypoint_times: np.ndarray  # (T,) [s] on the same clock
    dt: float  # [s]

    def __len__(self) -> int:
        return len(self.times)


def nearest_sample(times: np.ndarray, t: float) -> int:
    """The index of the sample of ``times`` [s] nearest to ``t``: where a seam, a replan's start or
    a stabilizer's continuation lands on a sampled trajectory."""
    return int(np.argmin(np.abs(np.asarray(times) - t)))


def sample_times(schedule: Schedule, rate: float, pad_start: float, pad_end: float) -> Samples:
    """Samples at ``rate`` [Hz] over pad + motion + the last stance's Δt' + pad."""
    if rate <= 0:
        raise InterpolationError(f"sample rate must be positive, got {rate}")
    dt = 1.0 / rate
    wt = schedule.times + pad_start
    total = wt[-1] + schedule.end_hold + pad_end
    times = np.arange(int(np.floor(total / dt + 1e-9)) + 1) * dt
    seg = np.searchsorted(wt, times, side="right") - 1  # -1 before the first waypoint
    seg = np.minimum(seg, len(wt) - 1)
    inside = (seg >= 0) & (seg < len(wt) - 1)
    h = np.zeros(len(times))
    si = seg[inside]
    h[inside] = hermite((times[inside] - wt[si]) / (wt[si + 1] - wt[si]))
    h[seg >= len(wt) - 1] = 0.0
    return Samples(times, seg, h, wt, dt)


def interpolate(Q: np.ndarray, samples: Samples) -> np.ndarray:
    """(N, nq) configurations at the samples from the (T, nq) waypoints ``Q``."""
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2 or len(Q) != len(samples.waypoint_times):
        raise InterpolationError(f"expected {len(samples.waypoint_times)} waypoints, got array {Q.shape}")
    a = np.clip(samples.segment, 0, len(Q) - 1)
    b = np.clip(samples.segment + 1, 0, len(Q) - 1)
    b = np.where(samples.segment < 0, 0, b)
    h = samples.h
    out = Q[a] + h[:, None] * (Q[b] - Q[a])
    # the base orientation by its yaw, pitch and roll (ZYX), each along h: a zero waist roll at the
    # waypoints (eq. 6) stays zero in between, as the stabilization's leg IK assumes (slerp would not)
    ypr = _yaw_pitch_roll(Q[:, 3:7])
    d = ypr[b] - ypr[a]
    d = (d + np.pi) % (2.0 * np.pi) - np.pi
    out[:, 3:7] = _quaternion_from_ypr(ypr[a] + h[:, None] * d)
    return out


def _yaw_pitch_roll(quat: np.ndarray) -> np.ndarray:
    """(N, 3) ZYX Euler angles of (x, y, z, w) quaternions."""
    x, y, z, w = quat.T
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    return np.stack([yaw, pitch, roll], axis=1)


def _quaternion_from_ypr(ypr: np.ndarray) -> np.ndarray:
    cy, sy = np.cos(ypr[:, 0] / 2), np.sin(ypr[:, 0] / 2)
    cp, sp = np.cos(ypr[:, 1] / 2), np.sin(ypr[:, 1] / 2)
    cr, sr = np.cos(ypr[:, 2] / 2), np.sin(ypr[:, 2] / 2)
    return np.stack([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy], axis=1)


def interpolate_values(values: np.ndarray, samples: Samples) -> np.ndarray:
    """Per-waypoint values (T, k) interpolated the same way (e.g. the COM xy reference ZMP)."""
    values = np.asarray(values, dtype=float)
    a = np.clip(samples.segment, 0, len(values) - 1)
    b = np.where(samples.segment < 0, 0, np.clip(samples.segment + 1, 0, len(values) - 1))
    return values[a] + samples.h[:, None] * (values[b] - values[a])


def contact_sides(schedule: Schedule, samples: Samples) -> list[tuple[str, ...]]:
    """Feet down at each sample: a segment's common contacts; the first/last stance in the pads."""
    first, last = tuple(schedule.waypoints[0].contacts), tuple(schedule.waypoints[-1].contacts)
    out = []
    for s in samples.segment:
        if s < 0:
            out.append(first)
        elif s >= len(schedule) - 1:
            out.append(last)
        else:
            out.append(schedule.segment_contacts[s])
    return out
