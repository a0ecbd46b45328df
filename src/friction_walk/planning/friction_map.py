"""A friction map fused from several clouds in one fixed frame (the footstep planner node's memory).

One camera view does not show everything the planner needs: a standing head scan looks first at
the feet, then ahead (``head_scan`` in config/world.yaml), and the planner must see both at once.
The map keeps the most recent clouds and fuses them per voxel:

- **What is kept.** Each cloud added (already in the map frame, the robot's own body removed) is
  reduced to one observation per voxel of ``voxel_size`` (the voxel grid is offset by half a voxel
  in z, so a floor at z = 0 lies in the middle of one voxel layer, not on a boundary). Within one
  cloud the point of a voxel with the *lowest* friction quantile represents it: the terrain takes
  the minimum under a sole anyway (planning/terrain.py), so this loses nothing conservative.
  The map holds at most ``max_clouds`` such reduced clouds and none stamped more than ``max_age``
  before the newest one: memory is bounded by ``max_clouds`` × the pixels of one image, whatever
  the robot does.
- **Which observation wins a voxel** seen by several kept clouds (``policy``):
  ``nearest`` (default) the one taken from closest to it (the camera's range to the point): the
  most confident, as a nearer view has the finer pixel footprint and shows the texture the
  segmentation relies on; ties go to the newer cloud. ``newest``: the most recent cloud's.
  ``lowest``: the lowest friction quantile of them all, as concatenating the clouds would give
  (run_scenario.perceived_cloud's offline merge).
- **Time.** Stamps are the clouds' own (sim time in simulation). A cloud stamped more than
  ``max_age`` before the newest held one means time went backwards (a bag restarted, the sim
  reset): the map is cleared and starts again with it.

``cloud()`` returns the fused map as an unorganized ``FrictionCloud``; it is computed once per
change and cached.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from friction_walk.cloud import FrictionCloud
from friction_walk.errors import FrictionWalkError

POLICIES = ("nearest", "newest", "lowest")
_BITS = 21  # bits per voxel coordinate in a packed key: ±2^20 voxels (±10 km at 1 cm)
_HALF = 1 << (_BITS - 1)


class FrictionMapError(FrictionWalkError):
    """Bad map parameters, or a cloud the map cannot take."""


@dataclass(frozen=True)
class FrictionMapParams:
    """How clouds are fused. Lengths in meters, times in seconds."""

    voxel_size: float = 0.01  # [m] fusion cell (the ground-truth cloud's spacing, config/planner.yaml)
    max_clouds: int = 20  # clouds kept; the oldest goes first
    max_age: float = 60.0  # [s] clouds stamped longer than this before the newest are dropped
    policy: str = "nearest"  # nearest | newest | lowest: which observation wins a voxel

    def __post_init__(self) -> None:
        if not self.voxel_size > 0.0:
            msg = f"friction map voxel_size must be > 0 m, got {self.voxel_size}"
            raise FrictionMapError(msg)
        if self.max_clouds < 1:
            msg = f"friction map max_clouds must be >= 1, got {self.max_clouds}"
            raise FrictionMapError(msg)
        if not self.max_age > 0.0:
            msg = f"friction map max_age must be > 0 s, got {self.max_age}"
            raise FrictionMapError(msg)
        if self.policy not in POLICIES:
            msg = f"friction map policy {self.policy!r} is unknown; choose one of {', '.join(POLICIES)}"
            raise FrictionMapError(msg)


@dataclass(frozen=True)
class _Observation:
    """One cloud reduced to one point per voxel (arrays sorted by ``keys``)."""

    seq: int  # order of arrival
    stamp: float  # [s]
    keys: np.ndarray  # (M,) int64 packed voxel indices, unique
    xyz: np.ndarray  # (M, 3) float32
    rgb: np.ndarray  # (M, 3) uint8
    material: np.ndarray  # (M,) uint8
    friction_mean: np.ndarray  # (M,) float32
    friction_quantile: np.ndarray  # (M,) float32
    distance: np.ndarray  # (M,) float32 [m] from the sensor


def voxel_keys(xyz: np.ndarray, voxel_size: float) -> np.ndarray:
    """Packed int64 voxel index of each (N, 3) point (z offset by half a voxel); points too far
    from the origin to pack (beyond about 2^20 voxels) get -1."""
    idx = np.floor(xyz / voxel_size + np.array([0.0, 0.0, 0.5])).astype(np.int64) + _HALF
    ok = np.all((idx >= 0) & (idx < (1 << _BITS)), axis=1)
    keys = (idx[:, 0] << (2 * _BITS)) | (idx[:, 1] << _BITS) | idx[:, 2]
    return np.where(ok, keys, -1)


def _first_per_key(keys: np.ndarray, *scores: np.ndarray) -> np.ndarray:
    """Indices of the best row of each key: the smallest ``scores`` (first one first), in key order."""
    order = np.lexsort((*reversed(scores), keys))
    k = keys[order]
    first = np.ones(len(k), bool)
    first[1:] = k[1:] != k[:-1]
    return order[first]


def _quantile_score(q: np.ndarray) -> np.ndarray:
    """Sort key of friction quantiles: lower first, unknown (NaN) lowest of all (unknown is not safe)."""
    return np.where(np.isfinite(q), q, -np.inf)


class FrictionMap:
    """Clouds fused over time in one frame (see the module docstring for the policy)."""

    def __init__(self, params: FrictionMapParams = FrictionMapParams(), frame_id: str = "map") -> None:
        self.params, self.frame_id = params, frame_id
        self._obs: list[_Observation] = []
        self._seq = 0
        self._fused: FrictionCloud | None = None

    def __len__(self) -> int:
        """Clouds held."""
        return len(self._obs)

    @property
    def stamps(self) -> tuple[float, ...]:
        """Stamps of the clouds held, oldest first [s]."""
        return tuple(o.stamp for o in self._obs)

    @property
    def cells_per_cloud(self) -> tuple[int, ...]:
        """Voxels each cloud held observed, oldest first."""
        return tuple(len(o.keys) for o in self._obs)

    def clear(self) -> None:
        self._obs.clear()
        self._fused = None

    def add(self, cloud: FrictionCloud, sensor_origin: np.ndarray) -> int:
        """Fuse ``cloud`` (in the map's frame; NaN points are ignored) seen from ``sensor_origin``
        ((3,) [m], map frame); returns the voxels it observed."""
        if cloud.frame_id != self.frame_id:
            msg = f"the friction map is in {self.frame_id!r}; a cloud in {cloud.frame_id!r} must be transformed first"
            raise FrictionMapError(msg)
        flat = cloud.flat_valid() if cloud.organized else cloud
        xyz = flat.xyz.reshape(-1, 3)
        ok = np.isfinite(xyz).all(axis=1)
        keys = voxel_keys(xyz.astype(np.float64), self.params.voxel_size)
        ok &= keys >= 0
        idx = np.flatnonzero(ok)
        keys = keys[idx]
        sel = _first_per_key(keys, _quantile_score(flat.friction_quantile.reshape(-1)[idx]))
        best, keys = idx[sel], keys[sel]
        distance = np.linalg.norm(xyz[best].astype(np.float64) - np.asarray(sensor_origin, float), axis=1)
        obs = _Observation(self._seq, float(cloud.stamp), keys, xyz[best].astype(np.float32), flat.rgb[best],
                           flat.material[best], flat.friction_mean.reshape(-1)[best].astype(np.float32),
                           flat.friction_quantile.reshape(-1)[best].astype(np.float32), distance.astype(np.float32))
        self._seq += 1
        if self._obs and obs.stamp < max(self.stamps) - self.params.max_age:
            self._obs.clear()  # time went backwards (see the module docstring)
        self._obs.append(obs)
        self._obs.sort(key=lambda o: (o.stamp, o.seq))
        newest = self._obs[-1].stamp
        self._obs = [o for o in self._obs if o.stamp >= newest - self.params.max_age][-self.params.max_clouds:]
        self._fused = None
        return len(keys)

    def cloud(self) -> FrictionCloud:
        """The fused map: one point per voxel, unorganized, in the map's frame, stamped with the
        newest cloud's stamp (an empty cloud when nothing is held)."""
        if self._fused is not None:
            return self._fused
        obs = self._obs
        if not obs:
            empty = np.zeros((0,), np.float32)
            return FrictionCloud(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8), np.zeros((0,), np.uint8),
                                 empty, empty.copy(), self.frame_id, 0.0)
        keys = np.concatenate([o.keys for o in obs])
        # held in (stamp, arrival) order: the larger the position, the newer the cloud
        newer = -np.concatenate([np.full(len(o.keys), i, np.int64) for i, o in enumerate(obs)])
        policy = self.params.policy
        if policy == "nearest":
            pick = _first_per_key(keys, np.concatenate([o.distance for o in obs]), newer)
        elif policy == "newest":
            pick = _first_per_key(keys, newer)
        else:
            pick = _first_per_key(keys, _quantile_score(np.concatenate([o.friction_quantile for o in obs])), newer)
        self._fused = FrictionCloud(*(np.concatenate([getattr(o, k) for o in obs])[pick] for k in
                                      ("xyz", "rgb", "material", "friction_mean", "friction_quantile")),
                                    frame_id=self.frame_id, stamp=obs[-1].stamp)
        return self._fused
