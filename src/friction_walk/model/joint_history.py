"""The robot's joint angles at a past stamp, from a short history of joint states.

A camera picture shows the robot as it was when the picture was taken, not as it is when the cloud
reaches a consumer: perception takes a while, and the head moves during a head scan. Whatever
judges a cloud against the robot's body (perception/self_filter.py) needs the configuration at the
cloud's stamp. ``JointStateHistory`` keeps ``horizon`` seconds of joint states (a robot's
``/joint_states``) and gives the angles at any stamp they cover, linear between samples.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Sequence

import numpy as np

from friction_walk.errors import FrictionWalkError


class JointHistoryError(FrictionWalkError):
    """A joint state that does not fit, or a stamp the history does not cover."""


class JointStateHistory:
    """Recent joint angles [rad] by stamp [s], in ``joint_names`` order.

    Samples name their joints (any order, any subset: a joint a sample lacks keeps its last known
    angle, ``initial`` before any; joints not in ``joint_names`` are ignored). Samples older than
    ``horizon`` before the newest are dropped. A stamp earlier than the newest held one means time
    went backwards (a bag restarted, the sim reset): the history starts again from it.

    Thread-safe: a ROS node adds joint states in one subscriber's thread while another's asks for
    angles (rospy runs each subscription's callbacks in a thread of its own).
    """

    def __init__(self, joint_names: Sequence[str], initial: np.ndarray | None = None, horizon: float = 10.0,
                 max_gap: float = 0.1) -> None:
        """``max_gap`` [s]: how far past either end of the history a stamp may lie and still get
        that end's angles (joint states come at a finite rate; a cloud may be stamped just after
        the newest one that has arrived)."""
        self.joint_names = tuple(joint_names)
        self._index = {n: i for i, n in enumerate(self.joint_names)}
        self._last = np.zeros(len(self.joint_names)) if initial is None else np.array(initial, dtype=float)
        if self._last.shape != (len(self.joint_names),):
            msg = f"initial angles have shape {self._last.shape}, expected ({len(self.joint_names)},)"
            raise JointHistoryError(msg)
        if not (horizon > 0.0 and max_gap >= 0.0):
            msg = f"horizon must be > 0 s and max_gap >= 0 s, got {horizon} and {max_gap}"
            raise JointHistoryError(msg)
        self.horizon, self.max_gap = horizon, max_gap
        self._samples: deque[tuple[float, np.ndarray]] = deque()
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._samples)

    @property
    def span(self) -> tuple[float, float] | None:
        """(oldest, newest) stamp held [s], or None when empty."""
        with self._lock:
            return (self._samples[0][0], self._samples[-1][0]) if self._samples else None

    def add(self, stamp: float, names: Sequence[str], positions: Sequence[float]) -> None:
        """One joint state: the angles ``positions`` [rad] of the joints ``names`` at ``stamp`` [s]."""
        if len(names) != len(positions):
            msg = f"a joint state names {len(names)} joints but has {len(positions)} positions"
            raise JointHistoryError(msg)
        with self._lock:
            q = self._last.copy()
            for name, value in zip(names, positions):
                i = self._index.get(name)
                if i is not None:
                    q[i] = float(value)
            if not np.all(np.isfinite(q)):
                msg = f"a joint state at {stamp:.3f} s holds NaN or inf"
                raise JointHistoryError(msg)
            if self._samples and stamp < self._samples[-1][0]:
                self._samples.clear()
            self._last = q
            self._samples.append((float(stamp), q))
            while self._samples[0][0] < stamp - self.horizon:
                self._samples.popleft()

    def at(self, stamp: float) -> np.ndarray:
        """The angles at ``stamp`` [s]: linear between the two samples around it, the end sample
        within ``max_gap`` outside the history; ``JointHistoryError`` otherwise."""
        with self._lock:
            return self._at(stamp)

    def _at(self, stamp: float) -> np.ndarray:
        if not self._samples:
            msg = "no joint state received yet"
            raise JointHistoryError(msg)
        t0, t1 = self._samples[0][0], self._samples[-1][0]
        if stamp <= t0 or stamp >= t1:
            end_t, end_q = self._samples[0] if stamp <= t0 else self._samples[-1]
            if abs(stamp - end_t) <= self.max_gap:
                return end_q.copy()
            msg = (f"no joint state near {stamp:.3f} s: the history covers {t0:.3f} to {t1:.3f} s "
                   f"(± {self.max_gap:.2f} s)")
            raise JointHistoryError(msg)
        times = np.fromiter((t for t, _ in self._samples), float, len(self._samples))
        i = int(np.searchsorted(times, stamp, side="right"))
        (ta, qa), (tb, qb) = self._samples[i - 1], self._samples[i]
        a = (stamp - ta) / (tb - ta)
        return (1.0 - a) * qa + a * qb
