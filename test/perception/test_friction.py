"""Friction mixture per pixel: exact quantiles against scipy root-finding, cdf and mean against
scipy.stats.norm, point masses (jumps) and the clip at 0, input errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import brentq
from scipy.stats import norm

from friction_walk.materials import load_materials
from friction_walk.perception.friction import (DEFAULT_ETA, FrictionInputError, FrictionMixture, PixelFriction,
                                               friction_cdf, friction_mean, friction_quantile, pixel_friction)

MIX = FrictionMixture.from_materials()
K = MIX.n_classes
ATOMS = np.flatnonzero(MIX.stds == 0)  # sand, sky, snow, water, cloth, paper: point masses at 0
NORMALS = np.flatnonzero(MIX.stds > 0)
#: A mixture with point masses away from 0 too, so that jumps inside the search range are covered.
JUMPY = FrictionMixture(np.array([0.0, 0.4, 0.6, 0.5, 0.9, 0.6]), np.array([0.0, 0.0, 0.0, 0.1, 0.05, 0.0]))
TOL = 1e-6  # the acceptance bar; the implementation promises 1e-10


def ref_cdf(w: np.ndarray, x: float, mix: FrictionMixture, left: bool = False) -> float:
    """Σ w_i P(μ_i ≤ x) with scipy.stats.norm (or P(μ_i < x) for left=True, the left limit)."""
    normal = mix.stds > 0
    f = float(np.sum(w[normal] * norm.cdf(x, mix.means[normal], mix.stds[normal])))
    at = mix.means[~normal]
    return f + float(np.sum(w[~normal] * ((at < x) if left else (at <= x))))


def ref_quantile(w: np.ndarray, eta: float, mix: FrictionMixture) -> float:
    """inf{x : F(x) ≥ 1-η} clipped at 0, by brentq between the jumps of F."""
    w = np.asarray(w, np.float64) / np.sum(w)
    t = 1.0 - eta
    if ref_cdf(w, 0.0, mix) >= t:
        return 0.0
    lo = 0.0
    atoms = np.unique(mix.means[(mix.stds == 0) & (w > 0) & (mix.means > 0)])
    for a in atoms:  # F is continuous and increasing between jumps
        if ref_cdf(w, a, mix, left=True) >= t:
            return brentq(lambda x: ref_cdf(w, x, mix) - t, lo, a, xtol=1e-14, rtol=1e-15)
        if ref_cdf(w, a, mix) >= t:
            return float(a)  # the jump at a crosses t
        lo = float(a)
    hi = float(np.max(mix.means + 12 * mix.stds)) + 1.0
    return brentq(lambda x: ref_cdf(w, x, mix) - t, lo, hi, xtol=1e-14, rtol=1e-15)


def normalized(raw: np.ndarray) -> np.ndarray:
    raw = np.asarray(raw, np.float64)
    s = raw.sum(axis=-1, keepdims=True)
    return np.where(s > 0, raw / np.where(s > 0, s, 1.0), 1.0 / raw.shape[-1])


def assert_quantiles_match(probs: np.ndarray, eta: float, mix: FrictionMixture = MIX) -> np.ndarray:
    q = friction_quantile(probs, eta, mix)
    ref = np.array([ref_quantile(w, eta, mix) for w in probs.reshape(-1, mix.n_classes)]).reshape(q.shape)
    np.testing.assert_allclose(q, ref, rtol=0, atol=TOL)
    assert (q >= 0).all()
    return q


# ------------------------------------------------------------------------------------------------
# quantile vs scipy


# sparse rows: many exact zeros, so single classes, pairs and pure point masses all show up
_weights = st.one_of(st.just(0.0), st.floats(0.0, 1.0), st.floats(1e-6, 1e-2))
_etas = st.one_of(st.just(DEFAULT_ETA), st.floats(0.01, 0.999))


@settings(max_examples=60)
@given(arrays(np.float64, (6, K), elements=_weights), _etas)
def test_quantile_equals_scipy_root_finding_on_random_rows(raw, eta):
    assert_quantiles_match(normalized(raw), eta)


@settings(max_examples=25)
@given(arrays(np.float64, (3, 4, K), elements=st.floats(0.0, 1.0)))
def test_quantile_image_equals_scipy_and_keeps_the_image_shape(raw):
    probs = normalized(raw)
    q = assert_quantiles_match(probs, DEFAULT_ETA)
    assert q.shape == (3, 4)


@settings(max_examples=40)
@given(arrays(np.float64, (5, JUMPY.n_classes), elements=_weights), _etas)
def test_quantile_handles_jumps_inside_the_range(raw, eta):
    assert_quantiles_match(normalized(raw), eta, JUMPY)


@settings(max_examples=30)
@given(st.integers(0, len(NORMALS) - 1), st.sampled_from([-1.0, 1.0]), st.sampled_from([1e-3, 1e-6, 1e-9, 1e-12]),
       arrays(np.float64, (len(NORMALS),), elements=st.floats(0.0, 1.0)))
def test_point_mass_at_zero_just_above_and_just_below_one_minus_eta(main, side, delta, rest):
    t = 1.0 - DEFAULT_ETA
    zero_weight = t + side * delta
    rest[main] += 1.0
    w = np.zeros(K)
    w[NORMALS] = rest / rest.sum() * (1.0 - zero_weight)
    w[ATOMS[0]] = zero_weight
    q = assert_quantiles_match(w[None], DEFAULT_ETA)[0]
    if side > 0:
        assert q == 0.0  # the mass at zero alone reaches 1-η
    # below: Q is where the normals add the missing delta; it may still be 0 if their tails at 0 do


def test_pure_point_masses_give_zero():
    probs = np.zeros((len(ATOMS) + 1, K))
    probs[np.arange(len(ATOMS)), ATOMS] = 1.0
    probs[-1, ATOMS] = 1.0 / len(ATOMS)
    for eta in (0.01, 0.5, DEFAULT_ETA, 0.999):
        assert (friction_quantile(probs, eta) == 0.0).all()


def test_one_class_gives_its_own_normal_quantile():
    probs = np.eye(K)[NORMALS]
    for eta in (0.5, DEFAULT_ETA, 0.99):
        expected = np.maximum(MIX.means[NORMALS] + MIX.stds[NORMALS] * norm.ppf(1 - eta), 0.0)
        np.testing.assert_allclose(friction_quantile(probs, eta), expected, rtol=0, atol=1e-9)


def test_ties_equal_weights_and_weight_exactly_one_minus_eta():
    t = 1.0 - DEFAULT_ETA
    rows = [np.full(K, 1.0 / K)]  # every class tied
    for a, b in [(0, 13), (2, 11), (10, 11), (7, 8)]:  # pairs, among them rock/metal: equal means
        w = np.zeros(K)
        w[[a, b]] = 0.5
        rows.append(w)
    w = np.zeros(K)  # point mass at zero of exactly 1-η (in floating point), the rest on ceramic
    w[ATOMS[1]], w[8] = t, 1.0 - t
    assert w.sum() == 1.0
    rows.append(w)
    probs = np.array(rows)
    q = assert_quantiles_match(probs, DEFAULT_ETA)
    assert q[-1] == 0.0  # F(0) >= 1-η: the infimum is at (or below) 0


def test_jump_lands_exactly_on_a_point_mass():
    # JUMPY: F jumps from 0.02 to 0.52 at 0.4, so for 1-η in between Q = 0.4 exactly
    w = np.array([0.0, 0.5, 0.0, 0.5, 0.0, 0.0])
    for eta in (0.9, 0.7, 0.5):
        assert friction_quantile(w[None], eta, JUMPY)[0] == pytest.approx(0.4, abs=0)
    assert_quantiles_match(w[None], 0.9, JUMPY)


def test_quantile_satisfies_its_definition(rng):
    probs = rng.dirichlet(np.full(K, 0.2), size=400)
    for eta in (0.5, DEFAULT_ETA):
        q = friction_quantile(probs, eta)
        f_at = friction_cdf(probs, q + 1e-9)
        f_below = friction_cdf(probs, q - 1e-7)
        assert (f_at >= 1 - eta - 1e-12).all()
        assert (f_below[q > 1e-7] < 1 - eta).all()


def test_float32_network_output_within_tolerance(rng):
    logits = rng.normal(size=(20, 30, K)) * 3
    probs = np.exp(logits) / np.exp(logits).sum(-1, keepdims=True)
    p32 = probs.astype(np.float32)
    res = pixel_friction(p32)
    assert isinstance(res, PixelFriction) and res.eta == DEFAULT_ETA
    assert res.quantile.dtype == np.float32 and res.mean.dtype == np.float32 and res.quantile.shape == (20, 30)
    ref = np.array([ref_quantile(w, DEFAULT_ETA, MIX) for w in p32.reshape(-1, K).astype(np.float64)])
    np.testing.assert_allclose(res.quantile.ravel(), ref, rtol=0, atol=TOL)


# ------------------------------------------------------------------------------------------------
# cdf and mean


@settings(max_examples=40)
@given(arrays(np.float64, (8, K), elements=_weights),
       arrays(np.float64, (8,), elements=st.one_of(st.floats(-0.5, 1.5), st.just(0.0), st.sampled_from([0.4, 0.8]))))
def test_cdf_matches_scipy_norm_mixture(raw, x):
    probs = normalized(raw)
    f = friction_cdf(probs, x)
    expected = [ref_cdf(w, xi, MIX) for w, xi in zip(probs, x)]
    np.testing.assert_allclose(f, expected, rtol=0, atol=1e-12)


def test_cdf_is_right_continuous_at_point_masses():
    w = np.zeros(K)
    w[ATOMS[0]], w[13] = 0.3, 0.7
    assert friction_cdf(w[None], 0.0)[0] == pytest.approx(0.3 + 0.7 * norm.cdf(0, 0.88, 0.12), abs=1e-15)
    assert friction_cdf(w[None], -1e-12)[0] == pytest.approx(0.7 * norm.cdf(-1e-12, 0.88, 0.12), abs=1e-15)
    assert friction_cdf(np.tile(w, (3, 1)), 5.0) == pytest.approx(1.0)


def test_mean_matches_weighted_class_means(rng):
    probs = rng.dirichlet(np.ones(K), size=(7, 9))
    expected = probs @ load_materials().means
    np.testing.assert_allclose(friction_mean(probs), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pixel_friction(probs).mean, expected, rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------------------------
# errors


def _bad(probs, match, **kw):
    with pytest.raises(FrictionInputError, match=match) as info:
        pixel_friction(probs, **kw)
    assert "\n" not in str(info.value)


def test_bad_inputs_give_one_line_errors():
    good = np.full((4, 5, K), 1.0 / K)
    _bad(good[..., :13], r"shape \(H, W, 14\)")
    _bad(good[0, 0], "shape")
    _bad(good.astype(np.float16), "float32 or float64")
    nan = good.copy()
    nan[2, 3, 0] = np.nan
    _bad(nan, r"pixel \(2, 3\) holds NaN")
    neg = good.copy()
    neg[1, 1, 0], neg[1, 1, 1] = -0.1, neg[1, 1, 1] + 0.1
    _bad(neg, r"pixel \(1, 1\) holds a negative")
    off = good * 1.5
    _bad(off, r"sums to 1\.5, not 1 .*20 bad pixel")
    _bad(good, r"eta must lie in \(0, 1\)", eta=1.0)
    with pytest.raises(FrictionInputError, match="broadcast"):
        friction_cdf(good, np.zeros(3))
    with pytest.raises(FrictionInputError, match="finite and >= 0"):
        FrictionMixture(np.array([0.5, -0.1]), np.array([0.1, 0.0]))


def test_rows_summing_to_nearly_one_are_renormalized():
    w = np.zeros((1, K))
    w[0, 13] = 0.9995  # within the default tolerance of 1e-3
    np.testing.assert_allclose(friction_quantile(w), 0.88 + 0.12 * norm.ppf(0.05), atol=1e-9)


def test_table_and_exact_polish_both_meet_the_promised_accuracy(rng):
    from friction_walk.perception.friction import QUANTILE_TOL, _quantile_rows

    probs = rng.dirichlet(np.full(K, 0.3), size=300)
    probs[:, ATOMS] *= 0.01  # mostly normals, so most quantiles are positive
    probs[:100, 7] += 5.0  # carpet (σ = 0.02): the table's hardest class, polished more often
    t = 1.0 - DEFAULT_ETA
    probs[-20:] = 0.0  # a mass at zero just below 1-η: Q deep in the normals' tails, flat cdf
    probs[-20:, ATOMS[0]] = t - np.logspace(-4, -12, 20)
    probs[-20:, 13] = 1.0 - probs[-20:, ATOMS[0]]
    probs /= probs.sum(1, keepdims=True)
    q, _, polished = _quantile_rows(probs, DEFAULT_ETA, MIX)
    ref = np.array([ref_quantile(w, DEFAULT_ETA, MIX) for w in probs])
    assert polished.any() and (~polished & (q > 0)).any()
    # where the density f at Q is tiny, F's rounding (~1e-17 near 1-η) moves any root by ~1e-17 / f
    normal = MIX.stds > 0
    density = (probs[:, normal] * norm.pdf(ref[:, None], MIX.means[normal], MIX.stds[normal])).sum(1)
    assert (np.abs(q - ref) <= 10 * QUANTILE_TOL + 1e-16 / density).all()
    assert np.abs(q - ref)[density > 1e-3].max() <= 10 * QUANTILE_TOL
