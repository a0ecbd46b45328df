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
- **What is kept.** The map holds at most ``max_clouds`` reduced clouds and none stamped more than
  ``max_age`` before the newest one: memory is bounded by ``max_clouds`` × the pixels of one
  image, whatever the robot does.
- **Time.** Stamps are the clouds' own (sim time in simulation). A cloud stamped more than
  ``max_age`` before the newest held one means time went backwards (a bag restarted, the sim
  reset): the map is cleared and starts again with it.

``cloud()`` returns the fused map as an unorganized ``FrictionCloud``, one point per voxel in voxel
key order; it is computed once per change and cached. Everything is vectorized over voxels (a head
scan of 20 clouds of 512x272 fuses in a fraction of a second: bench/bench_friction_map.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba as nb
import numpy as np

from friction_walk.cloud import FrictionCloud
from friction_walk.errors import FrictionWalkError
from friction_walk.materials import NO_LABEL
from friction_walk.perception.friction import DEFAULT_ETA, pixel_friction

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
    max_clouds: int = 20  # clouds kept; the oldest goes first
    max_age: float = 60.0  # [s] clouds stamped longer than this before the newest are dropped
    policy: str = "fuse"  # fuse | nearest | newest | lowest (see the module docstring)
    eta: float = DEFAULT_ETA  # chance-constraint level of the fused voxels' friction quantile
    recency: float = 2.0  # [s] under ``fuse``, a cloud weighs exp(-age / recency), age behind the newest; 0: off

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
        if not 0.0 < self.eta < 1.0:
            msg = f"friction map eta must lie in (0, 1), got {self.eta}"
            raise FrictionMapError(msg)
        if not (np.isfinite(self.recency) and self.recency >= 0.0):
            msg = f"friction map recency must be >= 0 s (0: off), got {self.recency}"
            raise FrictionMapError(msg)


@dataclass
class _Observation:
    """One cloud reduced to one observation per voxel (arrays in ``keys`` order)."""

    seq: int  # order of arrival
    stamp: float  # [s]
    keys: np.ndarray  # (M,) int64 packed voxel indices, sorted, unique
    xyz: np.ndarray  # (M, 3) float32 mean of the voxel's points
    rgb: np.ndarray  # (M, 3) uint8
    distance: np.ndarray  # (M,) float32 [m] from the sensor
    weight: np.ndarray  # (M,) float64 pooling weight, w / max(distance, MIN_RANGE)²
    probabilities: np.ndarray | None  # (M, K) float32 rows summing to 1, or 0 (unknown); None: the cloud had none
    # the friction of each observation: given for clouds without probabilities (the lowest point's),
    # computed from the probabilities when a policy needs it (then cached)
    material: np.ndarray | None = None  # (M,) uint8
    friction_mean: np.ndarray | None = None  # (M,) float32
    friction_quantile: np.ndarray | None = None  # (M,) float32
    known: np.ndarray | None = field(default=None, repr=False)  # (M,) bool: the row is a distribution


def voxel_keys(xyz: np.ndarray, voxel_size: float) -> np.ndarray:
    """Packed int64 voxel index of each (N, 3) point (z offset by half a voxel); points too far
    from the origin to pack (beyond about 2^20 voxels) get -1."""
    with np.errstate(invalid="ignore"):  # NaN and inf: no key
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


def _group_starts(sorted_keys: np.ndarray) -> np.ndarray:
    """Index of the first row of each run of equal keys."""
    first = np.ones(len(sorted_keys), bool)
    first[1:] = sorted_keys[1:] != sorted_keys[:-1]
    return np.flatnonzero(first)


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


class FrictionMap:
    """Clouds fused over time in one frame (see the module docstring for the rule)."""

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
        obs = self._reduce(cloud, origin, weight)
        self._seq += 1
        if self._obs and obs.stamp < max(self.stamps) - self.params.max_age:
            self._obs.clear()  # time went backwards (see the module docstring)
        self._obs.append(obs)
        self._obs.sort(key=lambda o: (o.stamp, o.seq))
        newest = self._obs[-1].stamp
        self._obs = [o for o in self._obs if o.stamp >= newest - self.params.max_age][-self.params.max_clouds:]
        self._fused = None
        return len(obs.keys)

    def _reduce(self, cloud: FrictionCloud, origin: np.ndarray, weight: float) -> _Observation:
        """The cloud as one observation per voxel (see the module docstring)."""
        xyz = np.ascontiguousarray(cloud.xyz.reshape(-1, 3), np.float32)
        probs = cloud.probabilities
        rows = (np.zeros((0, 1), np.float32) if probs is None else
                np.ascontiguousarray(probs.reshape(-1, probs.shape[-1]), np.float32))
        q = np.ascontiguousarray(cloud.friction_quantile.reshape(-1), np.float32)
        keys, mean_xyz, avg, known, rep = _voxelize_kernel(xyz, rows, q, float(self.params.voxel_size), _BITS,
                                                           probs is not None)
        order = np.argsort(keys)  # unique: any sort is stable
        keys, mean_xyz, rep = keys[order], mean_xyz[order], rep[order]
        distance = np.linalg.norm(mean_xyz - origin, axis=1)
        w = weight / np.maximum(distance, MIN_RANGE) ** RANGE_POWER
        obs = _Observation(self._seq, float(cloud.stamp), keys, mean_xyz.astype(np.float32),
                           cloud.rgb.reshape(-1, 3)[rep], distance.astype(np.float32), w, None)
        if probs is None:
            obs.material = cloud.material.reshape(-1)[rep]
            obs.friction_mean = cloud.friction_mean.reshape(-1)[rep].astype(np.float32)
            obs.friction_quantile = q[rep]
        else:
            obs.probabilities, obs.known = avg[order], known[order]
        return obs

    # -- the fused map ----------------------------------------------------------------------------

    def _observation_friction(self, o: _Observation) -> None:
        """Fill in an observation's material, mean and quantile from its probabilities (cached)."""
        if o.friction_quantile is None:
            o.material, o.friction_mean, o.friction_quantile = _friction(o.probabilities, self.params.eta)

    def cloud(self) -> FrictionCloud:
        """The fused map: one point per voxel, unorganized, in the map's frame, stamped with the
        newest cloud's stamp (an empty cloud when nothing is held)."""
        if self._fused is not None:
            return self._fused
        obs = self._obs
        if not obs:
            return _empty_cloud(self.frame_id)
        if self.params.policy == "fuse":
            self._fused = self._pooled(obs)
        else:
            self._fused = self._one_wins(obs, self.params.policy)
        return self._fused

    def _pooled(self, obs: list[_Observation]) -> FrictionCloud:
        """Policy ``fuse``: the linear opinion pool of the clouds with probabilities, and the lowest
        quantile among that and the observations of clouds without them."""
        with_p = [o for o in obs if o.probabilities is not None]
        without = [o for o in obs if o.probabilities is None]
        stamp = obs[-1].stamp
        if not with_p:
            return self._one_wins(obs, "lowest")
        keys, xyz, rgb, probs = _pool(with_p, self._recency_factors(with_p))
        material, mean, q = _friction(probs, self.params.eta)
        if not without:
            return FrictionCloud(xyz, rgb, material, mean, q, self.frame_id, stamp, probs)
        all_keys = np.concatenate([keys, *(o.keys for o in without)])
        parts = [(xyz, rgb, material, mean, q)] + [(o.xyz, o.rgb, o.material, o.friction_mean, o.friction_quantile)
                                                   for o in without]
        pick = _first_per_key(all_keys, _quantile_score(np.concatenate([p[4] for p in parts])))
        return FrictionCloud(*(np.concatenate([p[k] for p in parts])[pick] for k in range(5)),
                             frame_id=self.frame_id, stamp=stamp)

    def _recency_factors(self, obs: list[_Observation]) -> np.ndarray:
        """Per observation exp(-age / recency), age [s] behind the newest cloud held (1 when off)."""
        tau = self.params.recency
        if tau == 0.0:
            return np.ones(len(obs))
        newest = self._obs[-1].stamp  # held in (stamp, arrival) order
        return np.exp(-np.array([newest - o.stamp for o in obs]) / tau)

    def _one_wins(self, obs: list[_Observation], policy: str) -> FrictionCloud:
        """Policies ``nearest``, ``newest``, ``lowest``: one observation per voxel, with its probabilities."""
        keys = np.concatenate([o.keys for o in obs])
        # held in (stamp, arrival) order: the larger the position, the newer the cloud
        newer = -np.concatenate([np.full(len(o.keys), i, np.int64) for i, o in enumerate(obs)])
        if policy == "nearest":
            pick = _first_per_key(keys, np.concatenate([o.distance for o in obs]), newer)
        elif policy == "newest":
            pick = _first_per_key(keys, newer)
        else:
            for o in obs:
                if o.probabilities is not None:
                    self._observation_friction(o)
            pick = _first_per_key(keys, _quantile_score(np.concatenate([o.friction_quantile for o in obs])), newer)
        probs = None
        if all(o.probabilities is not None for o in obs):
            probs = np.concatenate([o.probabilities for o in obs])[pick]
        if probs is not None and policy != "lowest":  # the winners' friction, from their probabilities
            material, mean, q = _friction(probs, self.params.eta)
        else:
            for o in obs:
                if o.probabilities is not None:
                    self._observation_friction(o)
            material, mean, q = (np.concatenate([getattr(o, k) for o in obs])[pick]
                                 for k in ("material", "friction_mean", "friction_quantile"))
        xyz = np.concatenate([o.xyz for o in obs])[pick]
        rgb = np.concatenate([o.rgb for o in obs])[pick]
        return FrictionCloud(xyz, rgb, material, mean, q, self.frame_id, obs[-1].stamp, probs)


def _pool(obs: list[_Observation], factors: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(keys, xyz, rgb, probabilities) of the weighted average of the observations per voxel, each
    observation's weights scaled by its ``factors`` entry."""
    merged = np.sort(np.concatenate([o.keys for o in obs]), kind="stable")  # merges the sorted runs
    keys = merged[_group_starts(merged)]
    n, k = len(keys), obs[0].probabilities.shape[1]
    w_all, w_known = np.zeros(n), np.zeros(n)
    xyz_sum, p_sum = np.zeros((n, 3)), np.zeros((n, k))
    best, rgb = np.full(n, -1.0), np.zeros((n, 3), np.uint8)
    for o, f in zip(obs, factors):
        _pool_kernel(np.searchsorted(keys, o.keys), o.weight * f, o.known, o.xyz, o.probabilities, o.rgb,
                     w_all, w_known, xyz_sum, p_sum, best, rgb)
    xyz, probs = _pool_finish(w_all, w_known, xyz_sum, p_sum)
    return keys, xyz, rgb, probs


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
def _pool_kernel(i, w, known, xyz, probs, rgb, w_all, w_known, xyz_sum, p_sum, best, rgb_out):
    """Add one observation (voxel indices ``i``, unique) to the pool's sums."""
    k = probs.shape[1]
    for r in range(i.size):
        v = i[r]
        wr = w[r]
        w_all[v] += wr
        for c in range(3):
            xyz_sum[v, c] += wr * xyz[r, c]
        if known[r]:
            w_known[v] += wr
            for c in range(k):
                p_sum[v, c] += wr * probs[r, c]
        if wr > best[v]:
            best[v] = wr
            for c in range(3):
                rgb_out[v, c] = rgb[r, c]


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
