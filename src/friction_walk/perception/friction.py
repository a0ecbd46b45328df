"""Friction per pixel (paper eq. 1 and 4): the mixture p(μ) = Σ_i P_i N(μ_i, σ_i²) over the material
probabilities P, its mean, its cdf F, and its exact (1-η)-quantile Q = inf{x : F(x) ≥ 1-η} clipped
at 0 (DESIGN.md section 4). Classes with σ_i = 0 are point masses: F jumps there, so they are
handled as jumps, never smoothed.

Why a table: a root-finder calling erfc for 8 normals per step costs several times the 50 ms
budget of a 640x480 image. The cdf of every class is a fixed function of x, so its values and
densities are tabulated once per (mixture, η) on a grid over [0, max_i q_i] (q_i = each class's
own quantile; the mixture's lies between the smallest and largest). Per pixel, bisection over the
grid nodes (exact values, jumps included) finds the cell, a cubic Hermite solve gives the root,
and a rigorous bound on the Hermite error decides whether that root is within ``QUANTILE_TOL``;
if not, safeguarded Newton on the exact cdf (erfc) polishes it. So the result is exact to
``QUANTILE_TOL`` everywhere (up to double rounding of F where its density is ~0), not only where
the table happens to be good.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numba as nb
import numpy as np
from scipy.special import ndtr, ndtri

from friction_walk.errors import FrictionWalkError
from friction_walk.materials import MaterialTable, load_materials

#: The paper's chance-constraint level: P(RCOF < μ) ≥ η. The node and CLI expose it as a parameter.
DEFAULT_ETA = 0.95
#: Tolerance on a probability row's sum: softmax in float32 sums to 1 within ~1e-6.
DEFAULT_SUM_TOL = 1e-3
#: Guaranteed absolute accuracy of the quantile (friction units).
QUANTILE_TOL = 1e-10
#: Grid spacing of the cdf table: 1/2048 keeps it ~0.3 MB (in L2) and the Hermite bound mostly
#: below QUANTILE_TOL, so the exact polish runs for few pixels.
_GRID_STEP = 1.0 / 2048
_CHUNK = 1024  # pixels per parallel work item
#: Sums of positive terms may be reordered (SIMD); NaN/inf semantics stay strict.
_FAST = {"reassoc", "contract"}

_OK, _NONFINITE, _NEGATIVE, _BAD_SUM = 0, 1, 2, 3
_SQRT1_2 = 1.0 / math.sqrt(2.0)
_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)


class FrictionInputError(FrictionWalkError):
    """Probabilities or parameters given to the friction mixture are unusable."""


@dataclass(frozen=True)
class FrictionMixture:
    """Per-class friction p.d.f. N(means[i], stds[i]²); stds[i] = 0 is a point mass at means[i]."""

    means: np.ndarray  # (K,) float64, dimensionless
    stds: np.ndarray  # (K,) float64, >= 0

    def __post_init__(self) -> None:
        m, s = np.asarray(self.means, np.float64), np.asarray(self.stds, np.float64)
        if m.ndim != 1 or m.shape != s.shape or m.size == 0:
            raise FrictionInputError(f"means and stds must be equal-length 1-D arrays, got {m.shape} and {s.shape}")
        if not (np.isfinite(m).all() and np.isfinite(s).all()) or (m < 0).any() or (s < 0).any():
            raise FrictionInputError("friction means and stds must be finite and >= 0 (check config/materials.yaml)")
        object.__setattr__(self, "means", m)
        object.__setattr__(self, "stds", s)

    @classmethod
    def from_materials(cls, table: MaterialTable | None = None) -> "FrictionMixture":
        """The mixture of the materials table (config/materials.yaml by default)."""
        table = load_materials() if table is None else table
        return cls(table.means, table.stds)

    @property
    def n_classes(self) -> int:
        return int(self.means.size)

    def _key(self) -> tuple:
        return tuple(self.means.tolist()), tuple(self.stds.tolist())


@dataclass(frozen=True)
class PixelFriction:
    """What perception attaches to each pixel: the mixture's mean and its (1-η)-quantile."""

    mean: np.ndarray  # (H, W) or (N,), dtype of the probabilities
    quantile: np.ndarray  # same shape; Q_{1-η} >= 0, the planner's friction bound
    eta: float


# ---------------------------------------------------------------------------------------------
# validation


@nb.njit(parallel=True, cache=True)
def _row_status(p, sum_tol):
    n, k = p.shape
    status = np.zeros(n, np.int8)
    for r in nb.prange(n):
        s = 0.0
        code = _OK
        for i in range(k):
            v = np.float64(p[r, i])
            if not np.isfinite(v):
                code = _NONFINITE
                break
            if v < 0.0:
                code = _NEGATIVE
                break
            s += v
        if code == _OK and abs(s - 1.0) > sum_tol:
            code = _BAD_SUM
        status[r] = code
    return status


def _as_rows(probs: np.ndarray, n_classes: int, sum_tol: float) -> tuple[np.ndarray, tuple[int, ...]]:
    """(N, K) C-contiguous float rows and the leading shape; FrictionInputError if unusable."""
    p = np.asarray(probs)
    if p.ndim not in (2, 3) or p.shape[-1] != n_classes:
        raise FrictionInputError(
            f"probabilities must have shape (H, W, {n_classes}) or (N, {n_classes}), got {p.shape}; "
            f"the model's classes must match config/materials.yaml")
    if p.dtype not in (np.float32, np.float64):
        raise FrictionInputError(f"probabilities must be float32 or float64, got {p.dtype}")
    lead = p.shape[:-1]
    rows = np.ascontiguousarray(p.reshape(-1, n_classes))
    status = _row_status(rows, float(sum_tol))
    bad = np.flatnonzero(status)
    if bad.size:
        first = int(bad[0])
        where = np.unravel_index(first, lead) if lead else ()
        why = {_NONFINITE: "holds NaN or inf", _NEGATIVE: "holds a negative probability",
               _BAD_SUM: f"sums to {rows[first].sum(dtype=np.float64):.6g}, not 1 (±{sum_tol:g})"}
        raise FrictionInputError(
            f"probabilities of pixel {tuple(int(i) for i in where)} {why[int(status[first])]} "
            f"({bad.size} bad pixel(s)); pass the softmax output of the network")
    return rows, lead


def _check_eta(eta: float) -> float:
    eta = float(eta)
    if not 0.0 < eta < 1.0:
        raise FrictionInputError(f"eta must lie in (0, 1) (the probability that friction holds), got {eta}")
    return eta


# ---------------------------------------------------------------------------------------------
# mean and cdf


def friction_mean(probs: np.ndarray, mixture: FrictionMixture | None = None, *,
                  sum_tol: float = DEFAULT_SUM_TOL) -> np.ndarray:
    """Mean friction Σ_i P_i μ_i per pixel (rows renormalized to sum 1), shape of probs[..., 0]."""
    mixture = FrictionMixture.from_materials() if mixture is None else mixture
    rows, lead = _as_rows(probs, mixture.n_classes, sum_tol)
    w = rows.astype(np.float64, copy=False)
    mean = (w @ mixture.means) / w.sum(axis=1)
    return mean.astype(rows.dtype).reshape(lead)


def friction_cdf(probs: np.ndarray, x: np.ndarray | float, mixture: FrictionMixture | None = None, *,
                 sum_tol: float = DEFAULT_SUM_TOL) -> np.ndarray:
    """F(x) = P(μ ≤ x) per pixel, x broadcast against probs[..., 0]; point masses count at x ≥ μ_i
    (the cdf is right-continuous). The planner's chance constraint is F(RCOF) ≤ 1-η."""
    mixture = FrictionMixture.from_materials() if mixture is None else mixture
    rows, lead = _as_rows(probs, mixture.n_classes, sum_tol)
    try:
        xs = np.broadcast_to(np.asarray(x, np.float64), lead).reshape(-1, 1)
    except ValueError as exc:
        raise FrictionInputError(f"x of shape {np.shape(x)} does not broadcast to the pixels' shape {lead}") from exc
    if not np.isfinite(xs).all():
        raise FrictionInputError("x must be finite friction values")
    w = rows.astype(np.float64, copy=False)
    w = w / w.sum(axis=1, keepdims=True)
    cont = mixture.stds > 0
    comp = np.empty_like(w)
    comp[:, cont] = ndtr((xs - mixture.means[cont]) / mixture.stds[cont])
    comp[:, ~cont] = xs >= mixture.means[~cont]
    return np.minimum((w * comp).sum(axis=1), 1.0).astype(rows.dtype).reshape(lead)


# ---------------------------------------------------------------------------------------------
# quantile


@dataclass(frozen=True)
class _QuantileTable:
    """Everything per (mixture, η) that does not depend on the pixel.

    Table columns: the normal classes, then the point masses at μ > 0 as step functions [x >= μ].
    Point masses at μ <= 0 are a constant (the grid starts at 0), so they cost nothing per node.
    """

    t: float  # 1-η
    cols: np.ndarray  # (Kt,) int64 class index of each table column
    n_normal: int  # the first n_normal columns are normals
    mu: np.ndarray  # (n_normal,) their means
    sd: np.ndarray  # (n_normal,) their stds
    at_zero: np.ndarray  # (Ka0,) int64 classes that are point masses at μ <= 0
    x: np.ndarray  # (M,) grid nodes from 0, point-mass locations included
    cdf: np.ndarray  # (M, Kt) column cdfs at the nodes
    pdf: np.ndarray  # (M, Kt) column densities (0 for point masses)
    err: np.ndarray  # (M-1, Kt) bound on each column's cubic Hermite error over cell j
    atom_node: np.ndarray  # (Kt - n_normal,) node index of each positive point mass


def _max_abs_phi3(za: np.ndarray, zb: np.ndarray) -> np.ndarray:
    """max |φ'''(z)| over [za, zb]: at the ends or where φ'''' = 0 (z² = 3 ± √6)."""
    def phi3(z):
        return np.abs((3 * z - z**3) * np.exp(-0.5 * z * z)) * _INV_SQRT_2PI
    out = np.maximum(phi3(za), phi3(zb))
    for c in (-math.sqrt(3 + math.sqrt(6)), -math.sqrt(3 - math.sqrt(6)),
              math.sqrt(3 - math.sqrt(6)), math.sqrt(3 + math.sqrt(6))):
        inside = (za < c) & (c < zb)
        out = np.where(inside, np.maximum(out, phi3(np.float64(c))), out)
    return out


@lru_cache(maxsize=16)
def _quantile_table(key: tuple, eta: float) -> _QuantileTable:
    means, stds = np.array(key[0]), np.array(key[1])
    t = 1.0 - eta
    normal = np.flatnonzero(stds > 0)
    positive_atoms = np.flatnonzero((stds == 0) & (means > 0))
    # the mixture quantile lies between the smallest and largest class quantile q_i
    q_top = float(np.max(np.where(stds > 0, means + stds * ndtri(t), means)))
    top = max(q_top, 0.0) + 8 * _GRID_STEP
    x = np.unique(np.concatenate([np.arange(0.0, top + _GRID_STEP, _GRID_STEP), means[positive_atoms]]))
    mu, sd = means[normal], stds[normal]
    z = (x[:, None] - mu) / sd
    steps = (x[:, None] >= means[positive_atoms]).astype(np.float64)
    cdf = np.hstack([ndtr(z), steps])
    pdf = np.hstack([np.exp(-0.5 * z * z) * _INV_SQRT_2PI / sd, np.zeros_like(steps)])
    h = np.diff(x)[:, None]
    # cubic Hermite: |Φ_i - H| <= h⁴/384 max|Φ_i''''|, Φ_i'''' = φ'''(z)/σ⁴; margin for rounding
    err = h**4 / 384.0 * _max_abs_phi3(z[:-1], z[1:]) / sd**4 * 1.01 + 4e-16
    err = np.hstack([err, np.zeros((x.size - 1, positive_atoms.size))])
    return _QuantileTable(
        t=t, cols=np.concatenate([normal, positive_atoms]).astype(np.int64), n_normal=int(normal.size),
        mu=mu, sd=sd, at_zero=np.flatnonzero((stds == 0) & (means <= 0)).astype(np.int64), x=x,
        cdf=np.ascontiguousarray(cdf), pdf=np.ascontiguousarray(pdf), err=np.ascontiguousarray(err),
        atom_node=np.searchsorted(x, means[positive_atoms]).astype(np.int64))


@nb.njit(cache=True, fastmath=_FAST)
def _exact_normal_cdf_pdf(x, w, mu, sd):
    """Σ w_i Φ_i(x) and Σ w_i φ_i(x) over the normal classes, from erfc and exp."""
    big_f = 0.0
    small_f = 0.0
    for i in range(mu.size):
        if w[i] == 0.0:
            continue
        z = (x - mu[i]) / sd[i]
        if z > 8.5:  # 1 - Φ(8.5) < 1e-17: below double resolution of F
            big_f += w[i]
            continue
        if z < -38.5:  # Φ underflows
            continue
        big_f += w[i] * 0.5 * math.erfc(-z * _SQRT1_2)
        small_f += w[i] * math.exp(-0.5 * z * z) * _INV_SQRT_2PI / sd[i]
    return big_f, small_f


@nb.njit(cache=True, inline="always", fastmath=_FAST)  # a call per pixel would refcount a dozen arrays
def _start(r, j, p, means, cols, at_zero, cdf, t, out_q, out_mean, w, a0, lo, hi):
    """Row r's mean; its normalized weights into w[j], a0[j]; Q = 0 (and hi = 0) if F(0) >= t."""
    s = 0.0
    mean = 0.0
    for i in range(p.shape[1]):
        v = np.float64(p[r, i])
        s += v
        mean += v * means[i]
    inv = 1.0 / s
    out_mean[r] = mean * inv
    for i in range(cols.size):
        w[j, i] = np.float64(p[r, cols[i]]) * inv
    z = 0.0  # weight of the point masses at μ <= 0: part of F everywhere on the grid
    for a in range(at_zero.size):
        z += np.float64(p[r, at_zero[a]]) * inv
    a0[j] = z
    f0 = z
    for i in range(cols.size):
        f0 += w[j, i] * cdf[0, i]
    lo[j] = 0
    hi[j] = cdf.shape[0] - 1
    if f0 >= t:  # Q <= 0, and the clip gives 0
        out_q[r] = 0.0
        hi[j] = 0


@nb.njit(cache=True, inline="always", fastmath=_FAST)
def _finish(r, j, w, a0, lo, hi, t, n_normal, mu, sd, xg, cdf, pdf, err, atom_node, tol, out_q, out_polished):
    """Row r's quantile (weights w[j]) from its cell [x_lo, x_hi], where F(x_lo) < t <= F(x_hi)."""
    kt = w.shape[1]
    f_lo = a0
    f_hi = a0
    d_lo = 0.0
    d_hi = 0.0
    bound = 0.0
    slope = 0.0
    for i in range(kt):
        f_lo += w[j, i] * cdf[lo, i]
        f_hi += w[j, i] * cdf[hi, i]
        d_lo += w[j, i] * pdf[lo, i]
        d_hi += w[j, i] * pdf[hi, i]
        bound += w[j, i] * err[lo, i]
        slope += w[j, i] * min(pdf[lo, i], pdf[hi, i])  # each φ_i is unimodal: min at an end
    if f_hi < t:  # only by rounding: the last node is past every class quantile
        out_q[r] = xg[hi]
        return
    f_left = f_hi  # F(x_hi⁻): without a point mass sitting at x_hi
    for a in range(atom_node.size):
        if atom_node[a] == hi:
            f_left -= w[j, n_normal + a]
    if f_left < t:  # F jumps over t at x_hi: a point mass decides
        out_q[r] = xg[hi]
        return
    # continuous on (x_lo, x_hi): solve the cubic Hermite F~(u) = t, u in [0, 1]
    h = xg[hi] - xg[lo]
    c0 = f_lo - t
    c1 = h * d_lo
    c2 = 3.0 * (f_left - f_lo) - h * (2.0 * d_lo + d_hi)
    c3 = 2.0 * (f_lo - f_left) + h * (d_lo + d_hi)
    ua, ub = 0.0, 1.0
    u = (t - f_lo) / (f_left - f_lo) if f_left > f_lo else 1.0
    for _ in range(60):
        g = c0 + u * (c1 + u * (c2 + u * c3))
        if g < 0.0:
            ua = u
        else:
            ub = u
        dg = c1 + u * (2.0 * c2 + 3.0 * u * c3)
        un = u - g / dg if dg > 0.0 else 0.5 * (ua + ub)
        if not (ua <= un <= ub):
            un = 0.5 * (ua + ub)
        # a Newton step of 1e-11 leaves an error ~1e-22 (x: ~1e-25); rounding noise is ~1e-14
        if abs(un - u) < 1e-11 or ub - ua < 1e-11:
            u = un
            break
        u = un
    x = xg[lo] + u * h
    # |x - x*| <= |F - F~| / min slope on the cell; polish exactly when that is not small
    if slope > 0.0 and bound < tol * slope:
        out_q[r] = x
        return
    out_polished[r] = True
    base = a0  # the point masses at or below x_lo
    for a in range(atom_node.size):
        base += w[j, n_normal + a] * cdf[lo, n_normal + a]
    xa, xb = xg[lo], xg[hi]
    for _ in range(200):
        fc, dc = _exact_normal_cdf_pdf(x, w[j], mu, sd)
        g = base + fc - t
        if g < 0.0:
            xa = x
        else:
            xb = x
        xn = x - g / dc if dc > 0.0 else 0.5 * (xa + xb)
        if not (xa < xn < xb):
            xn = 0.5 * (xa + xb)
        if abs(xn - x) <= 0.01 * tol or xb - xa <= 0.01 * tol:
            x = xn
            break
        x = xn
    out_q[r] = x


@nb.njit(cache=True, fastmath=_FAST)
def _quantile_chunk(p, r0, nr, means, t, cols, n_normal, mu, sd, at_zero, xg, cdf, pdf, err, atom_node, tol,
                    out_q, out_mean, out_polished):
    """Rows r0 … r0 + nr - 1 of ``p``: their means and quantiles."""
    kt = cols.size
    w = np.empty((nr, kt))
    a0 = np.empty(nr)
    lo = np.empty(nr, np.int64)
    hi = np.empty(nr, np.int64)
    for j in range(nr):
        _start(r0 + j, j, p, means, cols, at_zero, cdf, t, out_q, out_mean, w, a0, lo, hi)
    # bisection level by level across the chunk: the pixels' searches are independent, so the
    # CPU overlaps them instead of waiting on each one's chain of dependent loads
    for _ in range(64):
        active = False
        for j in range(nr):
            if hi[j] - lo[j] > 1:  # invariant F(x_lo) < t <= F(x_hi)
                active = True
                mid = (lo[j] + hi[j]) >> 1
                fm = a0[j]
                for i in range(kt):
                    fm += w[j, i] * cdf[mid, i]
                up = fm >= t
                hi[j] = mid if up else hi[j]
                lo[j] = lo[j] if up else mid
        if not active:
            break
    for j in range(nr):
        if hi[j] > 0:
            _finish(r0 + j, j, w, a0[j], lo[j], hi[j], t, n_normal, mu, sd, xg, cdf, pdf, err, atom_node,
                    tol, out_q, out_polished)


@nb.njit(parallel=True, cache=True, fastmath=_FAST)
def _quantile_kernel(p, means, t, cols, n_normal, mu, sd, at_zero, xg, cdf, pdf, err, atom_node, tol,
                     out_q, out_mean, out_polished):
    n = p.shape[0]
    n_chunks = (n + _CHUNK - 1) // _CHUNK
    for c in nb.prange(n_chunks):
        r0 = c * _CHUNK
        _quantile_chunk(p, r0, min(n, r0 + _CHUNK) - r0, means, t, cols, n_normal, mu, sd, at_zero, xg, cdf, pdf,
                        err, atom_node, tol, out_q, out_mean, out_polished)


class QuantileKernel(NamedTuple):
    """One (mixture, η)'s quantile table as a value compiled code can take: ``rows_quantile`` runs
    the same exact quantile as ``pixel_friction`` from inside another compiled loop (the planner's
    sole evaluation, on the class probabilities averaged over a sole)."""

    means: np.ndarray
    t: float
    cols: np.ndarray
    n_normal: int
    mu: np.ndarray
    sd: np.ndarray
    at_zero: np.ndarray
    x: np.ndarray
    cdf: np.ndarray
    pdf: np.ndarray
    err: np.ndarray
    atom_node: np.ndarray


def quantile_kernel(eta: float = DEFAULT_ETA, mixture: FrictionMixture | None = None) -> QuantileKernel:
    """The ``QuantileKernel`` of ``mixture`` (config/materials.yaml's by default) at level η."""
    mixture = FrictionMixture.from_materials() if mixture is None else mixture
    tab = _quantile_table(mixture._key(), _check_eta(eta))
    return QuantileKernel(mixture.means, tab.t, tab.cols, tab.n_normal, tab.mu, tab.sd, tab.at_zero, tab.x,
                          tab.cdf, tab.pdf, tab.err, tab.atom_node)


@nb.njit(cache=True)
def rows_quantile(p, k):
    """Exact (1-η)-quantile of each row of ``p`` ((N, K) float64 weights, each row summing to > 0;
    rows are normalized) under the ``QuantileKernel`` ``k``; serial, for callers that are compiled
    loops themselves. Rows are not validated: the caller builds them from validated probabilities."""
    n = p.shape[0]
    q, mean, polished = np.empty(n), np.empty(n), np.zeros(n, np.bool_)
    for r0 in range(0, n, _CHUNK):
        _quantile_chunk(p, r0, min(n, r0 + _CHUNK) - r0, k.means, k.t, k.cols, k.n_normal, k.mu, k.sd, k.at_zero,
                        k.x, k.cdf, k.pdf, k.err, k.atom_node, QUANTILE_TOL, q, mean, polished)
    return q


def _quantile_rows(rows: np.ndarray, eta: float, mixture: FrictionMixture):
    """(quantile, mean, polished) of validated (N, K) rows; polished: where the exact cdf was used."""
    tab = _quantile_table(mixture._key(), eta)
    n = rows.shape[0]
    q, mean, polished = np.empty(n, rows.dtype), np.empty(n, rows.dtype), np.zeros(n, np.bool_)
    _quantile_kernel(rows, mixture.means, tab.t, tab.cols, tab.n_normal, tab.mu, tab.sd, tab.at_zero, tab.x,
                     tab.cdf, tab.pdf, tab.err, tab.atom_node, QUANTILE_TOL, q, mean, polished)
    return q, mean, polished


def pixel_friction(probs: np.ndarray, eta: float = DEFAULT_ETA, mixture: FrictionMixture | None = None, *,
                   sum_tol: float = DEFAULT_SUM_TOL) -> PixelFriction:
    """Mean and exact (1-η)-quantile of each pixel's friction mixture (rows renormalized to sum 1).

    ``probs``: (H, W, K) or (N, K) float32/float64 class probabilities, K = mixture.n_classes.
    The results have the shape of probs[..., 0] and its dtype.
    """
    mixture = FrictionMixture.from_materials() if mixture is None else mixture
    eta = _check_eta(eta)
    rows, lead = _as_rows(probs, mixture.n_classes, sum_tol)
    q, mean, _ = _quantile_rows(rows, eta, mixture)
    return PixelFriction(mean=mean.reshape(lead), quantile=q.reshape(lead), eta=eta)


def friction_quantile(probs: np.ndarray, eta: float = DEFAULT_ETA, mixture: FrictionMixture | None = None, *,
                      sum_tol: float = DEFAULT_SUM_TOL) -> np.ndarray:
    """Q_{1-η} = inf{x : F(x) ≥ 1-η} clipped at 0, per pixel (see pixel_friction)."""
    return pixel_friction(probs, eta, mixture, sum_tol=sum_tol).quantile
