"""What the planner reads from a model's probabilities (perception/traversability.py), checked
against the exact quantiles pixel by pixel and against a model evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from friction_walk.materials import NO_LABEL, load_materials
from friction_walk.perception.friction import pixel_friction
from friction_walk.perception.segnet import build_segnet
from friction_walk.perception.training import evaluate_segnet
from friction_walk.perception.traversability import P0_EDGES, TraversabilityTally

MATERIALS = load_materials()
ZERO = np.array([not m.traversable for m in MATERIALS])
WOOD, SNOW, CERAMIC = (MATERIALS.by_name(n).id for n in ("wood", "snow", "ceramic"))


def one_hot_mix(main: int, other: int, weight: float) -> np.ndarray:
    p = np.zeros(len(MATERIALS))
    p[main], p[other] = 1.0 - weight, weight
    return p


def test_a_traversable_pixel_is_read_as_zero_once_the_zero_friction_mass_reaches_one_minus_eta():
    probs = np.stack([one_hot_mix(WOOD, SNOW, 0.04), one_hot_mix(WOOD, SNOW, 0.06),
                      one_hot_mix(SNOW, WOOD, 0.04), one_hot_mix(SNOW, WOOD, 0.97), one_hot_mix(WOOD, CERAMIC, 0.5)])
    labels = np.array([WOOD, WOOD, SNOW, SNOW, NO_LABEL])
    at_95 = TraversabilityTally(0.95)
    at_95.add(probs, labels)
    r = at_95.report()
    assert (r.n_traversable, r.n_untraversable) == (2, 2)  # the unlabelled pixel is left out
    assert r.traversable_read_zero == 0.5  # 6 % snow on wood: Q = 0 at η = 0.95
    assert r.untraversable_read_positive == 0.5  # snow with 97 % wood: Q > 0, a pixel it could step on
    at_90 = TraversabilityTally(0.90)
    at_90.add(probs, labels)
    assert at_90.report().traversable_read_zero == 0.0  # 6 % < 1 - 0.90
    counts = {lo: n for lo, _, n, _, _ in r.bins}
    assert (counts[0.02], counts[0.05], counts[0.9]) == (2, 1, 1)  # P0 = 0.04 and 0.03, 0.06, 0.96
    assert "traversable pixels read as friction 0: 0.5000" in r.table()


def test_the_tally_equals_the_exact_quantiles_pixel_by_pixel_over_batches():
    rng = np.random.default_rng(0)
    logits = rng.normal(0.0, 3.0, (3, 20, 30, len(MATERIALS)))
    probs = np.exp(logits) / np.exp(logits).sum(-1, keepdims=True)
    labels = rng.integers(0, len(MATERIALS), (3, 20, 30)).astype(np.uint8)
    labels[:, :2] = NO_LABEL
    tally = TraversabilityTally(0.95)
    for k in range(3):  # batches add up to the whole
        tally.add(probs[k], labels[k])
    r = tally.report()
    keep = labels != NO_LABEL
    q = pixel_friction(probs[keep], 0.95).quantile
    truth_zero = ZERO[labels[keep]]
    assert r.n_traversable == (~truth_zero).sum() and r.n_untraversable == truth_zero.sum()
    assert r.traversable_read_zero == pytest.approx(np.mean(q[~truth_zero] <= 0.0), abs=1e-12)
    assert r.untraversable_read_positive == pytest.approx(np.mean(q[truth_zero] > 0.0), abs=1e-12)
    p0 = probs[keep][:, ZERO].sum(-1)
    for lo, hi, n, mean_p0, observed in r.bins:
        inside = (p0 >= lo) & ((p0 < hi) if hi < 1.0 else (p0 <= hi))
        assert n == inside.sum()
        if n:
            assert mean_p0 == pytest.approx(p0[inside].mean()) and observed == pytest.approx(truth_zero[inside].mean())
    assert len(r.bins) == len(P0_EDGES) - 1 and sum(b[2] for b in r.bins) == keep.sum()


def test_mismatched_shapes_are_refused_and_an_empty_tally_is_nan():
    tally = TraversabilityTally()
    with pytest.raises(ValueError, match="do not fit"):
        tally.add(np.zeros((4, 5, 14)), np.zeros((4, 6), np.uint8))
    tally.add(np.zeros((2, 14)), np.full(2, NO_LABEL, np.uint8))
    r = tally.report()
    assert r.n_traversable == 0 and np.isnan(r.traversable_read_zero) and np.isnan(r.untraversable_read_positive)


def test_a_model_evaluation_reports_what_the_planner_reads():
    rng = np.random.default_rng(1)
    images = rng.integers(0, 255, (3, 32, 48, 3), dtype=np.uint8)
    labels = rng.integers(0, 14, (3, 32, 48)).astype(np.uint8)
    labels[0] = NO_LABEL
    model = build_segnet(14, 0.25, seed=0)
    m = evaluate_segnet(model, images, labels, batch_size=2, traversability_eta=0.95)
    assert m.traversability is not None
    assert m.traversability.n_traversable + m.traversability.n_untraversable == m.n_pixels == 2 * 32 * 48
    assert m.to_dict()["traversability"]["eta"] == 0.95
    assert evaluate_segnet(model, images, labels, batch_size=2).traversability is None
