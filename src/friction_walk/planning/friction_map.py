"""A friction map fused from several clouds in one fixed frame (the footstep planner node's memory,
and ``run-scenario --perception segnet``'s: both build it the same way).

One camera view does not show everything the planner needs: a standing head scan looks first at
the feet, then ahead (``head_scan`` in config/world.yaml), and the planner must see both at once.
Where views overlap, a voxel is seen several times, and the map *fuses* what the views say about
it (DESIGN.md section 4, "Fusing views"):

- **Within one cloud** the points of a voxel of ``voxel_size`` (the grid is offset by half a voxel
  in z, so a floor at z = 0 lies in the middle of one voxel layer, not on a boundary) make one
  observation: their class probabilities averaged (each row normalized first), their xyz averaged,
  the rgb of one of them. The pixels of one image that fall in one voxel are not independent
  evidence (SegNet reads them from the same neighbourhood), and averaging them is what the planner
  does under a sole anyway (the sole mixture, planning/terrain.py).
- **Across clouds** (``policy`` ``fuse``, the default) the voxel's class probabilities are the
  weighted average of its observations' (a *linear opinion pool*), with weight
  ``w / max(range, 0.3 m)² · exp(-age / recency)`` per observation: ``w`` the cloud's weight
  (``add(..., weight=)``, 1 by default; the node can down-weight a cloud it trusts less), range
  the distance from the camera to the observation, and age how long before the newest cloud held
  it was taken (``recency`` 2 s by default, 0: off). Why this rule:

  * *Calibration survives it.* The pool's cdf is the weighted mean of the views' cdfs, so its
    (1-η)-quantile lies between the lowest and the highest of the views' own quantiles: fusion
    never claims more friction than the most optimistic view, nor less than the most cautious
    one. A product of the views (a Bayesian update treating them as independent) would not
    stay calibrated: two views of one voxel come from the same network looking at the same
    texture, their errors are strongly correlated, and multiplying 0.9 "paper" by 0.9 "paper"
    gives 0.99, a confidence no single view had. Measured on held-out scenes:
    perception/calibration.py ``fused_map_calibration`` (``evaluate --fused-calibration``).
  * *Nearer views weigh more.* A pixel's footprint on the ground grows with the range squared, so
    a nearer view resolves the texture SegNet reads (a cloth's weave, a tile's grout) that a far
    one blurs. The 0.3 m floor keeps a degenerate near point from owning a voxel (the head camera
    never sees the floor nearer than about 1 m). On the held-out head scans the exponent barely
    matters (0, 1, 2, 4, 8 measured: the fused Q <= true μ on 0.9825-0.9826 of the ground, Q = 0 on
    0.127-0.128 of the traversable ground, the shipped model): the two views of a standing scan
    overlap where their ranges are alike. 2 is kept for the reason above (``RANGE_POWER``).
  * *The world changes.* A towel dropped on tiles that ten earlier views saw would, with every
    view alike, hold a sixth of the pool after two views of it: the plan would still step there.
    Weighing views by their age lets the new ones outweigh the old where they disagree, and
    changes nothing where a voxel has one view. A standing head scan's views are ~2 s apart,
    so its range weighting still counts (the calibration figures above hold).
  * *A change, told from noise (optional).* With ``change_views`` = n > 0 a voxel's pool is
    *replaced* once n consecutive views of it contradict it (class probabilities farther than
    ``change_distance``, 0.5 in total variation, from the pool's) and agree with each other (one
    as far from the run's own mean restarts the run; a view that agrees with the pool ends it).
    Until a run is confirmed its views enter the pool as any other, so a run that was noise costs
    nothing; ``changes`` counts the pools replaced. Off by default, measured: the pool already
    lowers Q at the first view of a lower-friction change (a share of 1-η on a zero-friction
    class is Q = 0, and recency gives the first towel view ~0.2), so what the rule speeds up is
    mostly the other direction, friction coming *back* (a towel picked up: pooled, its voxels stay
    at Q = 0 for ~6 s of views). That is the direction where consecutive views of a live camera,
    taken from nearly the same pose, are weak evidence for each other: two such views of a cloth
    misread as carpet would replace the pool's cautious mixture. On the lab and outdoor scenes,
    16 views of a neck sweep through the shipped model at 160x120 confirmed changes on 0.04-0.6 %
    of the ~60 k voxels (n = 2; n = 3: 0-7 voxels) and moved no material's calibration figure;
    live, the one-hot towel walk pooled with the map check passed 4 of 4 with n = 2 and 3 of 3
    without.
  * *Unknown is no evidence.* A row of zeros (no class probabilities: an obstacle surface of a
    ground-truth cloud) is left out of the pool; a voxel no observation knows stays unknown.

  The fused voxel's xyz is the weighted mean of its observations', its rgb the highest-weighted
  one's; ``friction_mean`` and ``friction_quantile`` are recomputed from the fused probabilities
  (perception/friction.py ``pixel_friction`` at ``eta``), ``material`` is their argmax. Unknown
  voxels get mean and quantile 0 and ``materials.NO_LABEL``.
- **Clouds without probabilities** (an old bag, a cloud from elsewhere) still work: within one
  such cloud the point with the lowest friction quantile represents a voxel (xyz still averaged),
  and across clouds the voxel takes the lowest quantile among its observations (the fused
  probabilities of the clouds that have them count as one more observation). While the map holds
  any such cloud, its fused cloud carries no probabilities (the planner then uses the minimum rule).
- **One observation wins** under the older policies: ``nearest`` (closest to the camera; ties go
  to the newer cloud), ``newest``, ``lowest`` (the lowest friction quantile, unknown lowest of
  all). The winner's class probabilities come with it.
- **What is kept: voxels, not clouds.** Each voxel holds its accumulators (the pool's weighted
  sums, or the winning observation) from every cloud that observed it, and is forgotten as a whole
  once no cloud has observed it for ``max_age`` before the newest one. So the ground a walking
  robot has left, which its body now hides from the camera, keeps its fused reading while the
  robot looks ahead (a halted robot's soles, a replan's start: planning/start_region.py fills in
  only ground the map never saw), and a voxel seen again pools all its views. Memory is bounded
  by ``max_voxels`` (the voxels observed longest ago go first; 10^6 voxels cover 100 m² of floor
  at 1 cm), whatever the robot does, and adding a cloud updates its own voxels only. The recency
  weight needs no clouds kept: a voxel's sums are relative to its newest observation, scaled by
  exp(-Δt / recency) when a newer one arrives (the factor common to all observations cancels in
  the average).
- **Time.** Stamps are the clouds' own (sim time in simulation). A cloud stamped more than
  ``max_age`` before the newest one fused means time went backwards (a bag restarted, the sim
  reset): the map is cleared and starts again with it.

``cloud()`` returns the fused map as an unorganized ``FrictionCloud``, one point per voxel in voxel
key order; it is computed once per change and cached. Everything is vectorized over voxels (a head
scan of 20 clouds of 512x272 fuses in a fraction of a second: bench/bench_friction_map.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from friction_walk.cloud import FrictionCloud
from friction_walk.errors import FrictionWalkError
from friction_walk.materials import NO_LABEL
from friction_walk.perception.friction import DEFAULT_ETA, pixel_friction
from friction_walk.planning.voxel_index import VoxelIndex

POLICIES = ("fuse", "nearest", "newest", "lowest")
#: [m] ranges below this weigh as this one (the weight of an observation is w / max(range, MIN_RANGE)²)
MIN_RANGE = 0.3
RANGE_POWER = 2  # ... ** RANGE_POWER: a pixel's footprint on the ground grows with the range squared
_BITS = 21  # bits per voxel coordinate in a packed key: ±2^20 voxels (±10 km at 1 cm)
_HALF = 1 << (_BITS - 1)


class FrictionMapError(FrictionWalkError):
    """Bad map parameters, or a cloud the map cannot take."""


@dataclass(frozen=True)
class FrictionMapParams:
    """How clouds are fused. Lengths in meters, times in seconds."""

    voxel_size: float = 0.01  # [m] fusion cell (the ground-truth cloud's spacing, config/planner.yaml)
    max_age: float = 60.0  # [s] a voxel no cloud observed for this long before the newest one is forgotten
    max_voxels: int = 1_000_000  # voxels kept; beyond it, those observed longest ago go first
    policy: str = "fuse"  # fuse | nearest | newest | lowest (see the module docstring)
    eta: float = DEFAULT_ETA  # chance-constraint level of the fused voxels' friction quantile
    recency: float = 2.0  # [s] under ``fuse``, a cloud weighs exp(-age / recency), age behind the newest; 0: off
    # under ``fuse``: this many consecutive views that contradict a voxel's pool and agree with each
    # other replace the pool (the world changed there); 0: off (the default: see the module
    # docstring). A contradiction is a total-variation distance above ``change_distance`` between
    # the view's class probabilities and the pool's.
    change_views: int = 0
    change_distance: float = 0.5

    def __post_init__(self) -> None:
        if not self.voxel_size > 0.0:
            msg = f"friction map voxel_size must be > 0 m, got {self.voxel_size}"
            raise FrictionMapError(msg)
        if self.max_voxels < 1:
            msg = f"friction map max_voxels must be >= 1, got {self.max_voxels}"
            raise FrictionMapError(msg)
        if not self.max_age > 0.0:
            msg = f"friction map max_age must be > 0 s, got {self.max_age}"
            raise FrictionMapError(msg)
        if self.policy not in POLICIES:
            msg = f"friction map policy {self.policy!r} is unknown; choose one of {', '.join(POLICIES)}"
            raise FrictionMapError(msg)
        if not 0.0 < self.eta < 1.0:
            msg = f"friction map eta must lie in (0, 1), got {self.eta}"
            raise FrictionMapError(msg)
        if not (np.isfinite(self.recency) and self.recency >= 0.0):
            msg = f"friction map recency must be >= 0 s (0: off), got {self.recency}"
            raise FrictionMapError(msg)
        n = self.change_views
        whole = isinstance(n, (int, np.integer)) or (isinstance(n, float) and n.is_integer())
        if isinstance(n, bool) or not whole or n < 0:
            msg = f"friction map change_views must be a whole number >= 0 (0: off), got {n}"
            raise FrictionMapError(msg)
        object.__setattr__(self, "change_views", int(n))
        if not 0.0 < self.change_distance < 1.0:
            msg = f"friction map change_distance must lie in (0, 1) (a total-variation distance), got {self.change_distance}"
            raise FrictionMapError(msg)


@dataclass
class _Observation:
    """One cloud reduced to one observation per voxel (arrays in ``keys`` order)."""

    stamp: float  # [s]
    keys: np.ndarray  # (M,) int64 packed voxel indices, unique
    xyz: np.ndarray  # (M, 3) float32 mean of the voxel's points
    rgb: np.ndarray  # (M, 3) uint8
    distance: np.ndarray  # (M,) float64 [m] from the sensor
    weight: np.ndarray  # (M,) float64 pooling weight, w / max(distance, MIN_RANGE)²
    probabilities: np.ndarray | None  # (M, K) float32 rows summing to 1, or 0 (unknown); None: the cloud had none
    known: np.ndarray | None = None  # (M,) bool: the row is a distribution
    # the friction of each observation: given for clouds without probabilities (the lowest point's),
    # computed from the probabilities where a one-wins policy needs it
    material: np.ndarray | None = None  # (M,) uint8
    friction_mean: np.ndarray | None = None  # (M,) float32
    friction_quantile: np.ndarray | None = None  # (M,) float32


def voxel_keys(xyz: np.ndarray, voxel_size: float) -> np.ndarray:
    """Packed int64 voxel index of each (N, 3) point (z offset by half a voxel); points too far
    from the origin to pack (beyond about 2^20 voxels) get -1."""
    with np.errstate(invalid="ignore"):  # NaN and inf: no key
        idx = np.floor(xyz / voxel_size + np.array([0.0, 0.0, 0.5])).astype(np.int64) + _HALF
    ok = np.all((idx >= 0) & (idx < (1 << _BITS)), axis=1)
    keys = (idx[:, 0] << (2 * _BITS)) | (idx[:, 1] << _BITS) | idx[:, 2]
    return np.where(ok, keys, -1)


def _quantile_score(q: np.ndarray) -> np.ndarray:
    """Sort key of friction quantiles: lower first, unknown (NaN) lowest of all (unknown is not safe)."""
    return np.where(np.isfinite(q), q, -np.inf)


def _friction(probs: np.ndarray, eta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(material, friction mean, friction quantile) of (N, K) float32 probability rows summing to 1
    or 0: the argmax and pixel_friction's mean and (1-η)-quantile; unknown rows NO_LABEL, 0, 0."""
    material = _argmax_kernel(np.ascontiguousarray(probs, np.float32), NO_LABEL)
    known = material != NO_LABEL
    mean, q = np.zeros(len(probs), np.float32), np.zeros(len(probs), np.float32)
    if known.any():
        fr = pixel_friction(probs if known.all() else probs[known], eta)
        mean[known], q[known] = fr.mean, fr.quantile
    return material, mean, q


def _empty_cloud(frame_id: str) -> FrictionCloud:
    empty = np.zeros((0,), np.float32)
    return FrictionCloud(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8), np.zeros((0,), np.uint8),
                         empty, empty.copy(), frame_id, 0.0)


# per-voxel arrays: (trailing shape, dtype, value of a fresh voxel); "K" is the class count
_WINNER_FIELDS = {"has_win": ((), np.bool_, False), "win_score": ((), np.float64, 0.0),
                  "win_stamp": ((), np.float64, 0.0), "win_seq": ((), np.int64, 0),
                  "win_xyz": ((3,), np.float32, 0.0), "win_rgb": ((3,), np.uint8, 0),
                  "win_material": ((), np.uint8, NO_LABEL), "win_mean": ((), np.float32, 0.0),
                  "win_q": ((), np.float32, 0.0)}
_POOL_FIELDS = {"w_all": ((), np.float64, 0.0), "w_known": ((), np.float64, 0.0),
                "xyz_sum": ((3,), np.float64, 0.0), "p_sum": (("K",), np.float64, 0.0),
                "best": ((), np.float64, -1.0), "rgb": ((3,), np.uint8, 0), "dirty": ((), np.bool_, True),
                "c_material": ((), np.uint8, NO_LABEL), "c_mean": ((), np.float32, 0.0),
                "c_q": ((), np.float32, 0.0)}
# the views that contradict the pool, summed as the pool is (a change not yet confirmed)
_CHANGE_FIELDS = {"chg_n": ((), np.int32, 0), "chg_w_all": ((), np.float64, 0.0), "chg_w_known": ((), np.float64, 0.0),
                  "chg_xyz_sum": ((3,), np.float64, 0.0), "chg_p_sum": (("K",), np.float64, 0.0),
                  "chg_best": ((), np.float64, -1.0), "chg_rgb": ((3,), np.uint8, 0)}
_COMMON_FIELDS = {"last": ((), np.float64, -np.inf), "plain": ((), np.bool_, False)}


class FrictionMap:
    """Clouds fused over time in one frame, one accumulator per voxel (see the module docstring)."""

    def __init__(self, params: FrictionMapParams = FrictionMapParams(), frame_id: str = "map") -> None:
        self.params, self.frame_id = params, frame_id
        fields = dict(_COMMON_FIELDS, **_WINNER_FIELDS)
        if params.policy == "fuse":
            fields.update(_POOL_FIELDS)
            if params.change_views:
                fields.update(_CHANGE_FIELDS)
        else:
            fields["win_probs"] = (("K",), np.float32, 0.0)
        self._fields = fields
        self.clear()

    def __len__(self) -> int:
        """Clouds fused within ``max_age`` of the newest."""
        return len(self._records)

    @property
    def stamps(self) -> tuple[float, ...]:
        """Stamps of the clouds fused within ``max_age`` of the newest, oldest first [s]."""
        return tuple(r[0] for r in self._records)

    @property
    def cells_per_cloud(self) -> tuple[int, ...]:
        """Voxels each of those clouds observed, oldest first."""
        return tuple(r[2] for r in self._records)

    @property
    def changes(self) -> int:
        """Voxel pools replaced by a confirmed change (``change_views``) since the map was cleared."""
        return self._changed

    @property
    def voxels(self) -> int:
        """Voxels the map remembers."""
        return int(np.count_nonzero(self._live()))

    def clear(self) -> None:
        self._index = VoxelIndex()
        self._k: int | None = None
        self._a = {name: np.full((self._index.capacity, *(0 if d == "K" else d for d in shape)), fresh, dtype)
                   for name, (shape, dtype, fresh) in self._fields.items()}
        self._records: list[tuple[float, int, int]] = []  # (stamp, arrival, voxels observed)
        self._seq = 0
        self._newest = -np.inf
        self._changed = 0
        self._fused: FrictionCloud | None = None

    # -- adding a cloud ---------------------------------------------------------------------------

    def add(self, cloud: FrictionCloud, sensor_origin: np.ndarray, weight: float = 1.0) -> int:
        """Fuse ``cloud`` (in the map's frame; NaN points are ignored) seen from ``sensor_origin``
        ((3,) [m], map frame), its observations weighted by ``weight`` (> 0) on top of their range
        weight; returns the voxels it observed."""
        if cloud.frame_id != self.frame_id:
            msg = f"the friction map is in {self.frame_id!r}; a cloud in {cloud.frame_id!r} must be transformed first"
            raise FrictionMapError(msg)
        origin = np.asarray(sensor_origin, np.float64).reshape(-1)
        if origin.shape != (3,) or not np.isfinite(origin).all():
            msg = f"the sensor origin must be 3 finite coordinates [m], got {np.asarray(sensor_origin).tolist()}"
            raise FrictionMapError(msg)
        weight = float(weight)
        if not (np.isfinite(weight) and weight > 0.0):
            msg = f"a cloud's weight must be finite and > 0, got {weight}"
            raise FrictionMapError(msg)
        if cloud.probabilities is not None and self._k is not None and cloud.probabilities.shape[-1] != self._k:
            msg = (f"a cloud with {cloud.probabilities.shape[-1]} class probabilities; the map holds "
                   f"{self._k} per voxel")
            raise FrictionMapError(msg)
        obs = self._reduce(cloud, origin, weight)
        if self._records and obs.stamp < self._newest - self.params.max_age:
            self.clear()  # time went backwards (see the module docstring)
        if obs.probabilities is not None and self._k is None:
            self._set_classes(obs.probabilities.shape[1])
        self._seq += 1
        self._newest = max(self._newest, obs.stamp)
        forget = self._newest - self.params.max_age
        slots = self._slots(obs.keys, forget)
        a = self._a
        if obs.probabilities is None:
            a["plain"][slots] = True
        if self.params.policy == "fuse" and obs.probabilities is not None:
            change = tuple(a[name] if name in a else np.zeros((0, *(self._k if d == "K" else d for d in shape)), dtype)
                           for name, (shape, dtype, _) in _CHANGE_FIELDS.items())
            self._changed += _fuse_kernel(
                slots, obs.stamp, float(self.params.recency), obs.weight, obs.known, obs.xyz, obs.probabilities,
                obs.rgb, a["last"], a["w_all"], a["w_known"], a["xyz_sum"], a["p_sum"], a["best"], a["rgb"],
                a["dirty"], int(self.params.change_views), float(self.params.change_distance), *change)
        else:  # one observation wins: every one under nearest / newest / lowest, the plain ones under fuse
            self._compete(slots, obs)
        self._records.append((obs.stamp, self._seq, len(obs.keys)))
        self._records = sorted(r for r in self._records if r[0] >= forget)
        self._forget_old(forget)
        self._fused = None
        return len(obs.keys)

    def _set_classes(self, k: int) -> None:
        self._k = k
        for name, (shape, dtype, fresh) in self._fields.items():
            if shape == ("K",):
                self._a[name] = np.full((len(self._a[name]), k), fresh, dtype)

    def _slots(self, keys: np.ndarray, forget: float) -> np.ndarray:
        """The slots of a cloud's voxels: new ones added, ones forgotten but not yet dropped reset."""
        slots, before = self._index.insert(keys)
        if self._index.capacity > len(self._a["last"]):
            self._resize(self._index.capacity)
        old = slots[slots < before]
        self._reset(np.concatenate([np.arange(before, len(self._index)), old[self._a["last"][old] < forget]]))
        return slots

    def _reset(self, slots: np.ndarray) -> None:
        for name, (_, _, fresh) in self._fields.items():
            self._a[name][slots] = fresh

    def _resize(self, capacity: int) -> None:
        for name, (shape, dtype, fresh) in self._fields.items():
            old = self._a[name]
            grown = np.full((capacity, *old.shape[1:]), fresh, dtype)
            grown[:len(old)] = old
            self._a[name] = grown

    def _compete(self, slots: np.ndarray, obs: _Observation) -> None:
        """One observation per voxel wins: the smallest score, then the newest (stamp, arrival)."""
        policy = self.params.policy
        if obs.probabilities is not None and obs.friction_quantile is None:
            obs.material, obs.friction_mean, obs.friction_quantile = _friction(obs.probabilities, self.params.eta)
        if policy == "nearest":
            score = obs.distance
        elif policy == "newest":
            score = np.zeros(len(slots))
        else:  # lowest, and plain clouds under fuse
            score = _quantile_score(obs.friction_quantile).astype(np.float64)
        a = self._a
        no_rows = np.zeros((len(slots), 0), np.float32)
        win_probs = a.get("win_probs", np.zeros((len(a["last"]), 0), np.float32))
        rows = obs.probabilities if obs.probabilities is not None and win_probs.shape[1] else no_rows
        _compete_kernel(slots, score, obs.stamp, self._seq, obs.xyz, obs.rgb, obs.material, obs.friction_mean,
                        obs.friction_quantile, rows, a["last"], a["has_win"], a["win_score"], a["win_stamp"],
                        a["win_seq"], a["win_xyz"], a["win_rgb"], a["win_material"], a["win_mean"], a["win_q"],
                        win_probs)

    def _live(self) -> np.ndarray:
        return self._a["last"][:len(self._index)] >= self._newest - self.params.max_age

    def _forget_old(self, forget: float) -> None:
        """Drop the voxels not observed since ``forget``, and the oldest beyond ``max_voxels``; the
        slots are compacted once a quarter of them are forgotten (until then they are skipped)."""
        last = self._a["last"][:len(self._index)]
        live = last >= forget
        n_live = int(np.count_nonzero(live))
        if n_live > self.params.max_voxels:
            order = np.argsort(-np.where(live, last, -np.inf), kind="stable")
            live = np.zeros(len(last), bool)
            live[order[:self.params.max_voxels]] = True
        elif len(last) - n_live <= len(last) // 4:
            return
        old = self._index.keep(live)
        for name, arr in self._a.items():
            arr[:len(old)] = arr[old]
        self._reset(np.arange(len(old), len(self._a["last"])))

    def _reduce(self, cloud: FrictionCloud, origin: np.ndarray, weight: float) -> _Observation:
        """The cloud as one observation per voxel (see the module docstring)."""
        xyz = np.ascontiguousarray(cloud.xyz.reshape(-1, 3), np.float32)
        probs = cloud.probabilities
        rows = (np.zeros((0, 1), np.float32) if probs is None else
                np.ascontiguousarray(probs.reshape(-1, probs.shape[-1]), np.float32))
        q = np.ascontiguousarray(cloud.friction_quantile.reshape(-1), np.float32)
        keys, mean_xyz, avg, known, rep = _voxelize_kernel(xyz, rows, q, float(self.params.voxel_size), _BITS,
                                                           probs is not None)
        distance = np.linalg.norm(mean_xyz - origin, axis=1)
        w = weight / np.maximum(distance, MIN_RANGE) ** RANGE_POWER
        obs = _Observation(float(cloud.stamp), keys, mean_xyz.astype(np.float32), cloud.rgb.reshape(-1, 3)[rep],
                           distance, w, None)
        if probs is None:
            obs.material = cloud.material.reshape(-1)[rep]
            obs.friction_mean = cloud.friction_mean.reshape(-1)[rep].astype(np.float32)
            obs.friction_quantile = q[rep]
        else:
            obs.probabilities, obs.known = avg, known
        return obs

    # -- the fused map ----------------------------------------------------------------------------

    def cloud(self) -> FrictionCloud:
        """The fused map: one point per voxel remembered, in voxel key order, unorganized, in the
        map's frame, stamped with the newest cloud's stamp (an empty cloud when nothing is held)."""
        if self._fused is not None:
            return self._fused
        live = np.flatnonzero(self._live())
        if not len(live):
            return _empty_cloud(self.frame_id)
        idx = live[np.argsort(self._index.keys[live], kind="stable")]
        a = self._a
        plain_map = bool(a["plain"][idx].any())  # a cloud without probabilities observed one: none then
        if self.params.policy == "fuse":
            self._fused = self._pooled(idx, plain_map)
        else:
            probs = None if plain_map or self._k is None else a["win_probs"][idx]
            self._fused = FrictionCloud(a["win_xyz"][idx], a["win_rgb"][idx], a["win_material"][idx],
                                        a["win_mean"][idx], a["win_q"][idx], self.frame_id, self._newest, probs)
        return self._fused

    def _pooled(self, idx: np.ndarray, plain_map: bool) -> FrictionCloud:
        """Policy ``fuse``: the linear opinion pool where clouds with probabilities observed the
        voxel, and the lowest quantile among that and the observations of clouds without them."""
        a = self._a
        pooled = a["w_all"][idx] > 0.0
        pidx = idx[pooled]
        xyz, probs = _pool_finish(a["w_all"][pidx], a["w_known"][pidx], a["xyz_sum"][pidx], a["p_sum"][pidx])
        dirty = a["dirty"][pidx]
        if dirty.any():  # the friction of the voxels observed since the last call
            d = pidx[dirty]
            a["c_material"][d], a["c_mean"][d], a["c_q"][d] = _friction(probs[dirty], self.params.eta)
            a["dirty"][d] = False
        material, mean, q = a["c_material"][pidx], a["c_mean"][pidx], a["c_q"][pidx]
        rgb = a["rgb"][pidx]
        if not plain_map:
            return FrictionCloud(xyz, rgb, material, mean, q, self.frame_id, self._newest, probs)
        # the lower quantile wins where a plain cloud observed the voxel (the pool wins ties)
        pool_score = np.full(len(idx), np.inf)
        pool_score[pooled] = _quantile_score(q)
        take = pooled & ~(a["has_win"][idx] & (a["win_score"][idx] < pool_score))
        out = {"xyz": a["win_xyz"][idx], "rgb": a["win_rgb"][idx], "material": a["win_material"][idx],
               "mean": a["win_mean"][idx], "q": a["win_q"][idx]}  # fancy indexing: copies
        sel = take[pooled]
        for name, arr in (("xyz", xyz), ("rgb", rgb), ("material", material), ("mean", mean), ("q", q)):
            out[name][take] = arr[sel]
        return FrictionCloud(out["xyz"], out["rgb"], out["material"], out["mean"], out["q"], self.frame_id,
                             self._newest)


# -- compiled loops (no fastmath: the voxel keys must be exactly voxel_keys') -------------------------


@nb.njit(cache=True)
def _normalize_into(row, out):
    """``out`` = ``row`` / its sum (a row of positive sums of probabilities, renormalized)."""
    total = 0.0
    for c in range(len(row)):
        total += row[c]
    for c in range(len(row)):
        out[c] = row[c] / total


@nb.njit(cache=True)
def _voxelize_kernel(xyz, probs, q, voxel, bits, has_probs):
    """One cloud's points grouped by voxel (voxel_keys; points not finite or too far are left out),
    in order of first appearance: (keys, mean xyz, mean of the probability rows each normalized
    to sum 1 (rows that are no distribution left out; none: 0), whether a row was, the index of
    the point with the lowest quantile q (NaN lowest; ties: the first))."""
    n = xyz.shape[0]
    k = probs.shape[1] if has_probs else 0
    half = np.float64(1 << (bits - 1))
    group = np.full(n, -1, np.int64)
    n_valid = 0
    for r in range(n):  # pass 1: the voxel key of each point (in ``group`` for now)
        fx = np.floor(np.float64(xyz[r, 0]) / voxel + 0.0)
        fy = np.floor(np.float64(xyz[r, 1]) / voxel + 0.0)
        fz = np.floor(np.float64(xyz[r, 2]) / voxel + 0.5)
        if -half <= fx < half and -half <= fy < half and -half <= fz < half:  # NaN fails every comparison
            group[r] = (np.int64(fx + half) << (2 * bits)) | (np.int64(fy + half) << bits) | np.int64(fz + half)
            n_valid += 1
    log_cap = 4
    while (1 << log_cap) < 2 * n_valid:
        log_cap += 1
    mask = (1 << log_cap) - 1
    shift = np.uint64(64 - log_cap)
    slot_key = np.full(1 << log_cap, -1, np.int64)
    slot_group = np.empty(1 << log_cap, np.int64)
    keys = np.empty(n_valid, np.int64)
    g = 0
    last_key, last_group = np.int64(-1), np.int64(-1)
    for r in range(n):  # pass 2: keys to voxel numbers, by open addressing (neighbour pixels: often the same)
        key = group[r]
        if key < 0:
            continue
        if key == last_key:
            group[r] = last_group
            continue
        h = np.int64((np.uint64(key) * np.uint64(11400714819323198485)) >> shift)
        while slot_key[h] != -1 and slot_key[h] != key:
            h = (h + 1) & mask
        if slot_key[h] == -1:
            slot_key[h] = key
            slot_group[h] = g
            keys[g] = key
            g += 1
        last_key, last_group = key, slot_group[h]
        group[r] = last_group
    count = np.zeros(g, np.int64)  # pass 3: the sums per voxel
    xyz_sum = np.zeros((g, 3))
    acc = np.zeros((g, k))
    n_known = np.zeros(g, np.int64)
    rep = np.full(g, -1, np.int64)
    rep_q = np.full(g, np.inf)
    for r in range(n):
        gi = group[r]
        if gi < 0:
            continue
        count[gi] += 1
        xyz_sum[gi, 0] += xyz[r, 0]
        xyz_sum[gi, 1] += xyz[r, 1]
        xyz_sum[gi, 2] += xyz[r, 2]
        qr = np.float64(q[r])
        score = qr if qr == qr else -np.inf
        if score < rep_q[gi] or rep[gi] < 0:
            rep_q[gi] = score
            rep[gi] = r
        if has_probs:
            s = 0.0
            ok = True
            for c in range(k):
                v = np.float64(probs[r, c])
                if not (0.0 <= v < np.inf):
                    ok = False
                    break
                s += v
            if ok and s > 0.0:
                inv = 1.0 / s
                for c in range(k):
                    acc[gi, c] += np.float64(probs[r, c]) * inv
                n_known[gi] += 1
    mean = np.empty((g, 3))
    avg = np.zeros((g, k), np.float32)
    known = np.zeros(g, np.bool_)
    for gi in range(g):
        for c in range(3):
            mean[gi, c] = xyz_sum[gi, c] / count[gi]
        if n_known[gi] > 0:
            _normalize_into(acc[gi], avg[gi])
            known[gi] = True
    return keys[:g].copy(), mean, avg, known, rep


@nb.njit(cache=True)
def _distance_to_mean(row, sums, total):
    """Total-variation distance between a probability row and the mean ``sums`` / ``total``."""
    d = 0.0
    for c in range(len(row)):
        d += abs(row[c] - sums[c] / total)
    return 0.5 * d


@nb.njit(cache=True)
def _scale_sums(v, f, w_all, w_known, best, xyz_sum, p_sum):
    """Voxel ``v``'s sums (one pool: the voxel's, or its run of contradicting views) times ``f``."""
    w_all[v] *= f
    w_known[v] *= f
    best[v] *= f
    for c in range(3):
        xyz_sum[v, c] *= f
    for c in range(p_sum.shape[1]):
        p_sum[v, c] *= f


@nb.njit(cache=True)
def _add_to_sums(v, wr, known, xyz, probs, rgb, w_all, w_known, xyz_sum, p_sum, best, rgb_out):
    """One observation (weight ``wr``; its row counted only when ``known``) into voxel ``v``'s sums."""
    w_all[v] += wr
    for c in range(3):
        xyz_sum[v, c] += wr * xyz[c]
    if known:
        w_known[v] += wr
        for c in range(p_sum.shape[1]):
            p_sum[v, c] += wr * probs[c]
    if wr > best[v]:
        best[v] = wr
        for c in range(3):
            rgb_out[v, c] = rgb[c]


@nb.njit(cache=True)
def _fuse_kernel(slots, stamp, tau, w, known, xyz, probs, rgb, last, w_all, w_known, xyz_sum, p_sum, best, rgb_out,
                 dirty, change_views, change_distance, chg_n, chg_w_all, chg_w_known, chg_xyz_sum, chg_p_sum, chg_best,
                 chg_rgb):
    """Add one observation (voxel slots ``slots``, unique) to the pool's sums; returns how many
    voxels' pools a confirmed change replaced.

    Each voxel's sums are kept relative to its newest observation (``last``): a newer one first
    scales them by exp(-Δt / tau), an older one comes in at that factor; so every observation
    weighs exp(-age / tau) behind the voxel's newest, the factor common to all cancels in the
    average, and no weight ever exceeds 1 (tau 0: no decay).

    The change test (``change_views`` > 0): a known row farther than ``change_distance`` (total
    variation) from the pool's mean contradicts it. Contradicting rows are also summed apart
    (``chg_*``), and the run restarts with a row that disagrees with that run's own mean as much;
    a row that agrees with the pool ends the run. The ``change_views``-th row of a run replaces
    the pool's sums by the run's. Every row still enters the pool until then, so a run that is
    noise costs nothing."""
    changed = 0
    for r in range(slots.size):
        v = slots[r]
        wr = w[r]
        lv = last[v]
        if lv == -np.inf:
            last[v] = stamp
        elif stamp > lv:
            if tau > 0.0:
                f = math.exp(-(stamp - lv) / tau)
                _scale_sums(v, f, w_all, w_known, best, xyz_sum, p_sum)
                if change_views > 0 and chg_n[v] > 0:
                    _scale_sums(v, f, chg_w_all, chg_w_known, chg_best, chg_xyz_sum, chg_p_sum)
            last[v] = stamp
        elif stamp < lv and tau > 0.0:
            wr *= math.exp(-(lv - stamp) / tau)
        dirty[v] = True
        if change_views > 0 and known[r] and w_known[v] > 0.0:
            if _distance_to_mean(probs[r], p_sum[v], w_known[v]) > change_distance:
                if chg_n[v] > 0 and _distance_to_mean(probs[r], chg_p_sum[v], chg_w_known[v]) > change_distance:
                    chg_n[v] = 0  # a contradiction unlike the run's: noise, the run restarts with it
                if chg_n[v] == 0:
                    _scale_sums(v, 0.0, chg_w_all, chg_w_known, chg_best, chg_xyz_sum, chg_p_sum)
                    chg_best[v] = -1.0
                chg_n[v] += 1
                _add_to_sums(v, wr, True, xyz[r], probs[r], rgb[r], chg_w_all, chg_w_known, chg_xyz_sum, chg_p_sum,
                             chg_best, chg_rgb)
                if chg_n[v] >= change_views:  # confirmed: the run's views are the voxel's pool now
                    w_all[v], w_known[v], best[v] = chg_w_all[v], chg_w_known[v], chg_best[v]
                    xyz_sum[v] = chg_xyz_sum[v]
                    rgb_out[v] = chg_rgb[v]
                    p_sum[v] = chg_p_sum[v]
                    chg_n[v] = 0
                    changed += 1
                    continue
            else:
                chg_n[v] = 0  # a view that agrees with the pool ends a run of contradictions
        _add_to_sums(v, wr, known[r], xyz[r], probs[r], rgb[r], w_all, w_known, xyz_sum, p_sum, best, rgb_out)
    return changed


@nb.njit(cache=True)
def _compete_kernel(slots, score, stamp, seq, xyz, rgb, material, mean, q, probs, last, has_win, win_score, win_stamp,
                    win_seq, win_xyz, win_rgb, win_material, win_mean, win_q, win_probs):
    """One observation per voxel wins: the smallest ``score``, then the newer (stamp, then arrival
    ``seq``). ``probs``: the observation's rows where the winners keep theirs (else 0 columns)."""
    k = win_probs.shape[1]
    for r in range(slots.size):
        v = slots[r]
        s = score[r]
        if (not has_win[v] or s < win_score[v]
                or (s == win_score[v] and (stamp > win_stamp[v] or (stamp == win_stamp[v] and seq > win_seq[v])))):
            has_win[v] = True
            win_score[v], win_stamp[v], win_seq[v] = s, stamp, seq
            for c in range(3):
                win_xyz[v, c] = xyz[r, c]
                win_rgb[v, c] = rgb[r, c]
            win_material[v], win_mean[v], win_q[v] = material[r], mean[r], q[r]
            for c in range(k):
                win_probs[v, c] = probs[r, c] if probs.shape[1] == k else 0.0
        if stamp > last[v]:
            last[v] = stamp


@nb.njit(cache=True)
def _pool_finish(w_all, w_known, xyz_sum, p_sum):
    """The pool's xyz (weighted mean) and probability rows (weighted mean of the known rows,
    renormalized; none known: 0), float32."""
    n, k = p_sum.shape
    xyz = np.empty((n, 3), np.float32)
    probs = np.zeros((n, k), np.float32)
    for v in range(n):
        for c in range(3):
            xyz[v, c] = xyz_sum[v, c] / w_all[v]
        if w_known[v] > 0.0:
            _normalize_into(p_sum[v], probs[v])
    return xyz, probs


@nb.njit(cache=True)
def _argmax_kernel(probs, none):
    """Index of each row's largest probability (the first of equals); ``none`` for rows of 0."""
    n, k = probs.shape
    out = np.empty(n, np.uint8)
    for r in range(n):
        best, arg = 0.0, -1
        for c in range(k):
            if probs[r, c] > best:
                best, arg = probs[r, c], c
        out[r] = none if arg < 0 else arg
    return out
