"""Friction per pixel (paper eq. 1 and 4): the mixture p(μ) = Σ_i P_i N(μ_i, σ_i²) over the material
probabilities P, its mean, its cdf F, and its exact (1-η)-quantile Q = inf{x : F(x) ≥ 1-η} clipped
at 0 (DESIGN.md section 4). Classes with σ_i = 0 are point masses: F jumps there, so they are
handled as jumps, never smoothed.

Why a table: a root-finder calling erfc for 8 normals per step costs ~5x the 50 ms budget of a
640x480 image. The cdf of every class is a fixed function of x, so its values and densities are
tabulated once on a grid over [0, max_i q_i] (q_i = each class's own quantile, which brackets the
mixture's). Per pixel, bisection over the grid nodes (exact values, jumps included) finds the
cell, a cubic Hermite solve gives the root, and a rigorous bound on the Hermite error decides
whether that root is within ``QUANTILE_TOL``; if not, safeguarded Newton on the exact cdf polishes
it. So the result is exact to ``QUANTILE_TOL`` everywhere, not only where the table happens to be
good.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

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
            f"probabilities at {tuple(int(i) for i in where)} {why[int(status[first])]} "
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
    xs = np.broadcast_to(np.asarray(x, np.float64), lead).reshape(-1, 1)
    if not np.isfinite(xs).all():
        raise FrictionInputError("friction_cdf: x must be finite")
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
    """Everything per (mixture, η) that does not depend on the pixel."""

    t: float  # 1-η
    cont: np.ndarray  # (Kc,) int64 indices of the normal classes
    mu: np.ndarray  # (Kc,) their means
    sd: np.ndarray  # (Kc,) their stds
    atom_idx: np.ndarray  # (Ka,) int64 indices of the point masses
    atom_loc: np.ndarray  # (Ka,) int64: which distinct location each point mass sits at
    x: np.ndarray  # (M,) grid nodes, from 0 up, point-mass locations included
    cdf: np.ndarray  # (M, Kc) Φ_i(x_j)
    pdf: np.ndarray  # (M, Kc) φ_i(x_j)
    err: np.ndarray  # (M-1, Kc) bound on the cubic Hermite error of Φ_i over cell j
    n_le: np.ndarray  # (M,) int64 number of distinct point-mass locations <= x_j
    n_lt: np.ndarray  # (M,) int64 number of distinct point-mass locations < x_j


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
    cont = np.flatnonzero(stds > 0)
    atoms = np.flatnonzero(stds == 0)
    # the mixture quantile lies between the smallest and largest class quantile q_i
    q_top = float(np.max(np.where(stds > 0, means + stds * ndtri(t), means)))
    top = max(q_top, 0.0) + 8 * _GRID_STEP
    locs = np.unique(means[atoms]) if atoms.size else np.zeros(0)
    x = np.unique(np.concatenate([np.arange(0.0, top + _GRID_STEP, _GRID_STEP), locs[locs <= top]]))
    mu, sd = means[cont], stds[cont]
    z = (x[:, None] - mu) / sd
    cdf, pdf = ndtr(z), np.exp(-0.5 * z * z) * _INV_SQRT_2PI / sd
    h = np.diff(x)[:, None]
    # cubic Hermite: |Φ_i - H| <= h⁴/384 max|Φ_i''''|, Φ_i'''' = φ'''(z)/σ⁴; margin for rounding
    err = h**4 / 384.0 * _max_abs_phi3(z[:-1], z[1:]) / sd**4 * 1.01 + 4e-16
    return _QuantileTable(
        t=t, cont=cont, mu=mu, sd=sd, atom_idx=atoms,
        atom_loc=np.searchsorted(locs, means[atoms]).astype(np.int64),
        x=x, cdf=np.ascontiguousarray(cdf), pdf=np.ascontiguousarray(pdf), err=np.ascontiguousarray(err),
        n_le=np.searchsorted(locs, x, side="right").astype(np.int64),
        n_lt=np.searchsorted(locs, x, side="left").astype(np.int64))


@nb.njit(cache=True)
def _exact_cdf_pdf(x, wc, mu, sd):
    """Σ wc_i Φ_i(x) and Σ wc_i φ_i(x) of the normal classes, evaluated exactly."""
    big_f = 0.0
    small_f = 0.0
    for i in range(wc.size):
        if wc[i] == 0.0:
            continue
        z = (x - mu[i]) / sd[i]
        if z > 8.5:  # 1 - Φ(8.5) < 1e-17: below double resolution of F
            big_f += wc[i]
            continue
        if z < -38.5:  # Φ underflows
            continue
        big_f += wc[i] * 0.5 * math.erfc(-z * _SQRT1_2)
        small_f += wc[i] * math.exp(-0.5 * z * z) * _INV_SQRT_2PI / sd[i]
    return big_f, small_f


@nb.njit(cache=True)
def _one_pixel(r, p, means, t, cont, mu, sd, atom_idx, atom_loc, xg, cdf, pdf, err, n_le, n_lt, tol,
               out_q, out_mean, out_polished, wc, cum):
    """Mean and quantile of row r into out_*[r]; wc, cum are scratch."""
    k = p.shape[1]
    kc = cont.size
    ka = atom_idx.size
    m = xg.size
    n_locs = cum.size - 1
    cum[:] = 0.0
    s = 0.0
    mean = 0.0
    for i in range(k):
        v = np.float64(p[r, i])
        s += v
        mean += v * means[i]
    inv = 1.0 / s
    out_mean[r] = mean * inv
    for i in range(kc):
        wc[i] = np.float64(p[r, cont[i]]) * inv
    for a in range(ka):
        cum[atom_loc[a] + 1] += np.float64(p[r, atom_idx[a]]) * inv
    for j in range(n_locs):
        cum[j + 1] += cum[j]
    # F at the first node (x = 0): if it already reaches t, Q <= 0 and the clip gives 0
    f_lo = cum[n_le[0]]
    for i in range(kc):
        f_lo += wc[i] * cdf[0, i]
    if f_lo >= t:
        out_q[r] = 0.0
        return
    lo, hi = 0, m - 1
    f_hi = cum[n_le[hi]]
    for i in range(kc):
        f_hi += wc[i] * cdf[hi, i]
    if f_hi < t:  # only by rounding: the last node is past every class quantile
        out_q[r] = xg[hi]
        return
    while hi - lo > 1:  # invariant F(x_lo) < t <= F(x_hi)
        mid = (lo + hi) >> 1
        fm = cum[n_le[mid]]
        for i in range(kc):
            fm += wc[i] * cdf[mid, i]
        if fm >= t:
            hi = mid
        else:
            lo = mid
    f_lo = cum[n_le[lo]]
    f_left = cum[n_lt[hi]]  # F(x_hi⁻): without a point mass sitting at x_hi
    d_lo = 0.0
    d_hi = 0.0
    bound = 0.0
    slope = 0.0
    for i in range(kc):
        f_lo += wc[i] * cdf[lo, i]
        f_left += wc[i] * cdf[hi, i]
        d_lo += wc[i] * pdf[lo, i]
        d_hi += wc[i] * pdf[hi, i]
        bound += wc[i] * err[lo, i]
        slope += wc[i] * min(pdf[lo, i], pdf[hi, i])  # each φ_i is unimodal: min at an end
    if f_left < t:  # F jumps over t at x_hi: a point mass decides
        out_q[r] = xg[hi]
        return
    # continuous on (x_lo, x_hi): solve the cubic Hermite F~(u) = t, u in [0, 1]
    h = xg[hi] - xg[lo]
    c0 = f_lo
    c1 = h * d_lo
    c2 = 3.0 * (f_left - f_lo) - h * (2.0 * d_lo + d_hi)
    c3 = 2.0 * (f_lo - f_left) + h * (d_lo + d_hi)
    ua, ub = 0.0, 1.0
    u = (t - f_lo) / (f_left - f_lo) if f_left > f_lo else 1.0
    for _ in range(60):
        g = c0 + u * (c1 + u * (c2 + u * c3)) - t
        if g < 0.0:
            ua = u
        else:
            ub = u
        dg = c1 + u * (2.0 * c2 + 3.0 * u * c3)
        un = u - g / dg if dg > 0.0 else 0.5 * (ua + ub)
        if not (ua < un < ub):
            un = 0.5 * (ua + ub)
        if abs(un - u) < 1e-15 or ub - ua < 1e-15:
            u = un
            break
        u = un
    x = xg[lo] + u * h
    # |x - x*| <= |F - F~| / min slope on the cell; polish exactly when that is not small
    if slope > 0.0 and bound < tol * slope:
        out_q[r] = x
        return
    out_polished[r] = True
    base = cum[n_le[lo]]
    xa, xb = xg[lo], xg[hi]
    for _ in range(200):
        fc, dc = _exact_cdf_pdf(x, wc, mu, sd)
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


@nb.njit(parallel=True, cache=True)
def _quantile_kernel(p, means, t, cont, mu, sd, atom_idx, atom_loc, xg, cdf, pdf, err, n_le, n_lt, tol,
                     out_q, out_mean, out_polished):
    n = p.shape[0]
    n_locs = 0
    for a in range(atom_idx.size):
        n_locs = max(n_locs, atom_loc[a] + 1)
    n_chunks = (n + _CHUNK - 1) // _CHUNK
    for c in nb.prange(n_chunks):  # scratch arrays per chunk, not per pixel
        wc = np.empty(cont.size)
        cum = np.empty(n_locs + 1)  # cum[j]: weight of the point masses at the j lowest locations
        for r in range(c * _CHUNK, min(n, (c + 1) * _CHUNK)):
            _one_pixel(r, p, means, t, cont, mu, sd, atom_idx, atom_loc, xg, cdf, pdf, err, n_le, n_lt, tol,
                       out_q, out_mean, out_polished, wc, cum)


def pixel_friction(probs: np.ndarray, eta: float = DEFAULT_ETA, mixture: FrictionMixture | None = None, *,
                   sum_tol: float = DEFAULT_SUM_TOL) -> PixelFriction:
    """Mean and exact (1-η)-quantile of each pixel's friction mixture (rows renormalized to sum 1).

    ``probs``: (H, W, K) or (N, K) float32/float64 class probabilities, K = mixture.n_classes.
    The results have the shape of probs[..., 0] and its dtype.
    """
    mixture = FrictionMixture.from_materials() if mixture is None else mixture
    eta = _check_eta(eta)
    rows, lead = _as_rows(probs, mixture.n_classes, sum_tol)
    tab = _quantile_table(mixture._key(), eta)
    q = np.empty(rows.shape[0], rows.dtype)
    mean = np.empty(rows.shape[0], rows.dtype)
    polished = np.zeros(rows.shape[0], np.bool_)
    _quantile_kernel(rows, mixture.means, tab.t, tab.cont, tab.mu, tab.sd, tab.atom_idx, tab.atom_loc, tab.x,
                     tab.cdf, tab.pdf, tab.err, tab.n_le, tab.n_lt, QUANTILE_TOL, q, mean, polished)
    return PixelFriction(mean=mean.reshape(lead), quantile=q.reshape(lead), eta=eta)


def friction_quantile(probs: np.ndarray, eta: float = DEFAULT_ETA, mixture: FrictionMixture | None = None, *,
                      sum_tol: float = DEFAULT_SUM_TOL) -> np.ndarray:
    """Q_{1-η} = inf{x : F(x) ≥ 1-η} clipped at 0, per pixel (see pixel_friction)."""
    return pixel_friction(probs, eta, mixture, sum_tol=sum_tol).quantile
